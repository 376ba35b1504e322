# Spatial 6-DOF RA-PKM with 8 U-P-S legs (two redundant actuators: rho = 2, 168 schemes).
# Every attachment coordinate and every actuator offset is a parameter (8*3 + 8*3 + 8 = 56).
# Geometry (illustrative): base points near a circle of radius 0.5 m at heights 0..5 cm,
# platform points at radii 0.1..0.3 m, level; found by a random search and a hill climb
# maximising the worst normalised singular value of the 28 six-leg subsets at home (twist rows,
# angular columns scaled by 0.2 m): 0.082, so every subset is well conditioned there.
# Home: platform 0.55 m above the base, level.
# Source: illustrative.
mrpgen: 1
name: octapod8
title: Spatial 8-UPS RA-PKM (6 DOF, 8 prismatic actuators)
space: spatial
dof: 6

parameters:
  a1x: {nominal: 0.713218, unit: m}
  a1y: {nominal: 0.092995, unit: m}
  a1z: {nominal: 0.042326, unit: m}
  a2x: {nominal: 0.297631, unit: m}
  a2y: {nominal: 0.359520, unit: m}
  a2z: {nominal: 0.048710, unit: m}
  a3x: {nominal: -0.034697, unit: m}
  a3y: {nominal: 0.476876, unit: m}
  a3z: {nominal: 0.012774, unit: m}
  a4x: {nominal: -0.606578, unit: m}
  a4y: {nominal: 0.299013, unit: m}
  a4z: {nominal: 0.010730, unit: m}
  a5x: {nominal: -0.593253, unit: m}
  a5y: {nominal: 0.092628, unit: m}
  a5z: {nominal: 0.039175, unit: m}
  a6x: {nominal: -0.388056, unit: m}
  a6y: {nominal: -0.343322, unit: m}
  a6z: {nominal: 0.019826, unit: m}
  a7x: {nominal: -0.069733, unit: m}
  a7y: {nominal: -0.602571, unit: m}
  a7z: {nominal: 0.003371, unit: m}
  a8x: {nominal: 0.274058, unit: m}
  a8y: {nominal: -0.315764, unit: m}
  a8z: {nominal: 0.004372, unit: m}
  b1x: {nominal: 0.002870, unit: m}
  b1y: {nominal: -0.201287, unit: m}
  b1z: {nominal: 0.000000, unit: m}
  b2x: {nominal: -0.144542, unit: m}
  b2y: {nominal: 0.210103, unit: m}
  b2z: {nominal: 0.000000, unit: m}
  b3x: {nominal: 0.349730, unit: m}
  b3y: {nominal: -0.107323, unit: m}
  b3z: {nominal: 0.000000, unit: m}
  b4x: {nominal: -0.057808, unit: m}
  b4y: {nominal: -0.063566, unit: m}
  b4z: {nominal: 0.000000, unit: m}
  b5x: {nominal: -0.195762, unit: m}
  b5y: {nominal: 0.195315, unit: m}
  b5z: {nominal: 0.000000, unit: m}
  b6x: {nominal: 0.065134, unit: m}
  b6y: {nominal: -0.203416, unit: m}
  b6z: {nominal: 0.000000, unit: m}
  b7x: {nominal: -0.200329, unit: m}
  b7y: {nominal: -0.103942, unit: m}
  b7z: {nominal: 0.000000, unit: m}
  b8x: {nominal: 0.143151, unit: m}
  b8y: {nominal: 0.098945, unit: m}
  b8z: {nominal: 0.000000, unit: m}
  L1: {nominal: 0.6, unit: m, doc: leg 1 length at theta1 = 0}
  L2: {nominal: 0.6, unit: m, doc: leg 2 length at theta2 = 0}
  L3: {nominal: 0.6, unit: m, doc: leg 3 length at theta3 = 0}
  L4: {nominal: 0.6, unit: m, doc: leg 4 length at theta4 = 0}
  L5: {nominal: 0.6, unit: m, doc: leg 5 length at theta5 = 0}
  L6: {nominal: 0.6, unit: m, doc: leg 6 length at theta6 = 0}
  L7: {nominal: 0.6, unit: m, doc: leg 7 length at theta7 = 0}
  L8: {nominal: 0.6, unit: m, doc: leg 8 length at theta8 = 0}

base:
  A1: [a1x, a1y, a1z]
  A2: [a2x, a2y, a2z]
  A3: [a3x, a3y, a3z]
  A4: [a4x, a4y, a4z]
  A5: [a5x, a5y, a5z]
  A6: [a6x, a6y, a6z]
  A7: [a7x, a7y, a7z]
  A8: [a8x, a8y, a8z]

platform:
  B1: [b1x, b1y, b1z]
  B2: [b2x, b2y, b2z]
  B3: [b3x, b3y, b3z]
  B4: [b4x, b4y, b4z]
  B5: [b5x, b5y, b5z]
  B6: [b6x, b6y, b6z]
  B7: [b7x, b7y, b7z]
  B8: [b8x, b8y, b8z]

legs:
  - {name: leg1, base: A1, platform: B1, joints: [U, P, S], actuated: 2, actuator: theta1,
     offset: L1, stroke: [0.0, 0.6]}
  - {name: leg2, base: A2, platform: B2, joints: [U, P, S], actuated: 2, actuator: theta2,
     offset: L2, stroke: [0.0, 0.6]}
  - {name: leg3, base: A3, platform: B3, joints: [U, P, S], actuated: 2, actuator: theta3,
     offset: L3, stroke: [0.0, 0.6]}
  - {name: leg4, base: A4, platform: B4, joints: [U, P, S], actuated: 2, actuator: theta4,
     offset: L4, stroke: [0.0, 0.6]}
  - {name: leg5, base: A5, platform: B5, joints: [U, P, S], actuated: 2, actuator: theta5,
     offset: L5, stroke: [0.0, 0.6]}
  - {name: leg6, base: A6, platform: B6, joints: [U, P, S], actuated: 2, actuator: theta6,
     offset: L6, stroke: [0.0, 0.6]}
  - {name: leg7, base: A7, platform: B7, joints: [U, P, S], actuated: 2, actuator: theta7,
     offset: L7, stroke: [0.0, 0.6]}
  - {name: leg8, base: A8, platform: B8, joints: [U, P, S], actuated: 2, actuator: theta8,
     offset: L8, stroke: [0.0, 0.6]}

home:
  pose: [0, 0, 0.55, 0, 0, 0]
