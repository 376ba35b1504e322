# Planar point platform (2 DOF) driven by three P-R-R legs: two sliders along the x axis at
# y = 0 and y = H, one along the y axis at x = -0.1, links of 0.3 m. Illustrative (test robot).
mrpgen: 1
name: prr3point
title: Planar point platform with three P-R-R legs (2 DOF, 3 prismatic base actuators)
space: planar
dof: 2
platform_type: point

parameters:
  H:  {nominal: 0.4, unit: m}
  d1: {nominal: 0.3, unit: m}
  d2: {nominal: 0.3, unit: m}
  d3: {nominal: 0.3, unit: m}
  s2: {nominal: 0.0, unit: m}
  s3: {nominal: 0.0, unit: m}
  tilt: {nominal: 0.05, unit: rad, doc: direction of slider 3 off the y axis}

base:
  A1: [0, 0]
  A2: [0, H]
  A3: [-0.1, 0]

platform:
  P: [0, 0]

legs:
  - {name: leg1, base: A1, platform: P, joints: [P, R, R], actuated: 1, actuator: theta1,
     offset: 0, direction: [1, 0], length: d1, stroke: [-0.2, 0.3]}
  - {name: leg2, base: A2, platform: P, joints: [P, R, R], actuated: 1, actuator: theta2,
     offset: s2, direction: [1, 0], length: d2, stroke: [-0.2, 0.3]}
  - {name: leg3, base: A3, platform: P, joints: [P, R, R], actuated: 1, actuator: theta3,
     offset: s3, direction: [sin(tilt), cos(tilt)], length: d3, stroke: [-0.1, 0.4]}

home:
  pose: [0.15, 0.2]
  theta: {theta1: -0.07360679774997897, theta2: -0.07360679774997897, theta3: 0.031834550973688716}
