# Spatial point platform (3 DOF) driven by four P-U-S legs: vertical actuated sliders at the
# corners of a 0.5 m x 0.4 m rectangle, distal links of 0.45 m (a linear-delta-like layout with
# a redundant fourth leg). Illustrative (test robot).
mrpgen: 1
name: pus4point
title: Spatial point platform with four P-U-S legs (3 DOF, 4 prismatic base actuators)
space: spatial
dof: 3
platform_type: point

parameters:
  W:  {nominal: 0.5, unit: m}
  H:  {nominal: 0.4, unit: m}
  d1: {nominal: 0.45, unit: m}
  d2: {nominal: 0.45, unit: m}
  d3: {nominal: 0.45, unit: m}
  d4: {nominal: 0.45, unit: m}
  s2: {nominal: 0.0, unit: m, doc: zero offset of slider 2}
  s3: {nominal: 0.0, unit: m}
  s4: {nominal: 0.0, unit: m}

base:
  A1: [0, 0, 0]
  A2: [W, 0, 0]
  A3: [W, H, 0]
  A4: [0, H, 0]

platform:
  P: [0, 0, 0]

legs:
  - {name: leg1, base: A1, platform: P, joints: [P, U, S], actuated: 1, actuator: theta1,
     offset: 0, direction: [0, 0, 1], length: d1, stroke: [0, 0.55]}
  - {name: leg2, base: A2, platform: P, joints: [P, U, S], actuated: 1, actuator: theta2,
     offset: s2, direction: [0, 0, 1], length: d2, stroke: [0, 0.55]}
  - {name: leg3, base: A3, platform: P, joints: [P, U, S], actuated: 1, actuator: theta3,
     offset: s3, direction: [0, 0, 1], length: d3, stroke: [0, 0.55]}
  - {name: leg4, base: A4, platform: P, joints: [P, U, S], actuated: 1, actuator: theta4,
     offset: s4, direction: [0, 0, 1], length: d4, stroke: [0, 0.55]}

home:                 # sliders below the point
  pose: [0.27, 0.19, 0.6]
  theta: {theta1: 0.2942223029715868, theta2: 0.26310238944153963, theta3: 0.27519236462176566,
          theta4: 0.307596169655731}
