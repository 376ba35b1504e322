# Bad robot: a spatial leg with an R joint (S-P-R is not a supported chain).
mrpgen: 1
name: tripod
space: spatial
dof: 6
parameters:
  r: {nominal: 0.5, unit: m}
base:
  A1: [r, 0, 0]
platform:
  B1: [0, 0, 0]
legs:
  - {name: leg1, base: A1, platform: B1, joints: [S, P, R], actuated: 2, actuator: theta1,
     offset: 0}
home:
  pose: [0.0, 0.0, 0.5, 0.0, 0.0, 0.0]
