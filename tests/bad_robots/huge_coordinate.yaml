# defect: a base point 1e200 m away (lengths overflow)
mrpgen: 1
name: fourrpr
space: planar
dof: 3
parameters:
  k: {nominal: 0.15}
base:
  A1: [1e200, 0]
  A2: [0.5, 0]
  A3: [0.5, 0.5]
  A4: [0, 0.5]
platform:
  C: [0, 0]
  B: [k, 0]
  D: [k/2, sqrt(3)/2*k]
legs:
  - {name: leg1, base: A1, platform: C, joints: [R, P, R], actuated: 2, actuator: theta1, offset: 0}
  - {name: leg2, base: A2, platform: B, joints: [R, P, R], actuated: 2, actuator: theta2, offset: 0}
  - {name: leg3, base: A3, platform: D, joints: [R, P, R], actuated: 2, actuator: theta3, offset: 0}
  - {name: leg4, base: A4, platform: C, joints: [R, P, R], actuated: 2, actuator: theta4, offset: 0}
home:
  pose: [0.2, 0.2, 0.0]
