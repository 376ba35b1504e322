# Bad robot: leg 3 attaches to platform point E, which is not defined.
mrpgen: 1
name: fourrpr
space: planar
dof: 3
parameters:
  L1: {nominal: 0.0, unit: m}
  L4: {nominal: 0.0, unit: m}
  LH: {nominal: 0.5, unit: m}
  LV: {nominal: 0.5, unit: m}
  k: {nominal: 0.15, unit: m}
base:
  A1: [0, 0]
  A2: [LH, 0]
  A3: [LH, LV]
  A4: [0, LV]
platform:
  C: [0, 0]
  B: [k, 0]
  D: [k/2, sqrt(3)/2*k]
legs:
  - {name: leg1, base: A1, platform: C, joints: [R, P, R], actuated: 2, actuator: theta1,
     offset: L1, stroke: [0.02, 0.75]}
  - {name: leg2, base: A2, platform: B, joints: [R, P, R], actuated: 2, actuator: theta2,
     offset: 0, stroke: [0.02, 0.75]}
  - {name: leg3, base: A3, platform: E, joints: [R, P, R], actuated: 2, actuator: theta3,
     offset: 0, stroke: [0.02, 0.75]}
  - {name: leg4, base: A4, platform: C, joints: [R, P, R], actuated: 2, actuator: theta4,
     offset: L4, stroke: [0.02, 0.75]}
home:
  pose: [0.2, 0.2, 0.0]
