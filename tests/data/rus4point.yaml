# Spatial point platform (3 DOF) driven by four R-U-S legs: actuated base revolutes with
# horizontal axes tangent to a circle of radius 0.3 m, cranks of 0.15 m pointing outwards at
# joint angle 0, distal links of 0.4 m. Illustrative (test robot).
mrpgen: 1
name: rus4point
title: Spatial point platform with four R-U-S legs (3 DOF, 4 revolute actuators)
space: spatial
dof: 3
platform_type: point

parameters:
  R:  {nominal: 0.3, unit: m, doc: radius of the base circle}
  a1: {nominal: 0.15, unit: m}
  a2: {nominal: 0.15, unit: m}
  a3: {nominal: 0.15, unit: m}
  a4: {nominal: 0.15, unit: m}
  d1: {nominal: 0.4, unit: m}
  d2: {nominal: 0.4, unit: m}
  d3: {nominal: 0.4, unit: m}
  d4: {nominal: 0.4, unit: m}
  o2: {nominal: 0.0, unit: rad}
  o3: {nominal: 0.0, unit: rad}
  o4: {nominal: 0.0, unit: rad}

base:
  A1: [R, 0, 0]
  A2: [0, R, 0]
  A3: [-R, 0, 0]
  A4: [0, -R, 0.02]

platform:
  P: [0, 0, 0]

legs:
  - {name: leg1, base: A1, platform: P, joints: [R, U, S], actuated: 1, actuator: theta1,
     offset: 0, axis: [0, 1, 0], crank: [a1, 0, 0], length: d1, stroke: [-3, 0.2]}
  - {name: leg2, base: A2, platform: P, joints: [R, U, S], actuated: 1, actuator: theta2,
     offset: o2, axis: [-1, 0, 0], crank: [0, a2, 0], length: d2, stroke: [-3, 0.2]}
  - {name: leg3, base: A3, platform: P, joints: [R, U, S], actuated: 1, actuator: theta3,
     offset: o3, axis: [0, -1, 0], crank: [-a3, 0, 0], length: d3, stroke: [-3, 0.2]}
  - {name: leg4, base: A4, platform: P, joints: [R, U, S], actuated: 1, actuator: theta4,
     offset: o4, axis: [1, 0, 0], crank: [0, -a4, 0], length: d4, stroke: [-3, 0.2]}

home:
  pose: [0.02, -0.01, 0.3]
  theta: {theta1: -1.0054769866117503, theta2: -1.1900931755117123, theta3: -1.248848086442464,
          theta4: -1.0145480671640907}
