# Bad robot: a spatial base point with only two coordinates.
mrpgen: 1
name: tripod
space: spatial
dof: 6
parameters:
  r: {nominal: 0.5, unit: m}
base:
  A1: [r, 0]
platform:
  B1: [0, 0, 0]
legs:
  - {name: leg1, base: A1, platform: B1, joints: [U, P, S], actuated: 2, actuator: theta1,
     offset: 0}
home:
  pose: [0.0, 0.0, 0.5, 0.0, 0.0, 0.0]
