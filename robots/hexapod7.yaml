# Spatial 6-DOF RA-PKM with 7 UPS legs (one redundant actuator). Every attachment
# coordinate and every actuator offset is a parameter (7*3 + 7*3 + 7 = 49).
# Base points on a circle of radius 0.5 m, platform points on a circle of radius 0.2 m,
# each platform point turned 0.9 rad ahead of its base point (inclined legs, no
# architectural singularity). Home: platform 0.55 m above the base, level.
mrpgen: 1
name: hexapod7
title: Spatial 7-UPS RA-PKM (6 DOF, 7 prismatic actuators)
space: spatial
dof: 6

parameters:
  a1x: {nominal: 0.500000, unit: m}
  a1y: {nominal: 0.000000, unit: m}
  a1z: {nominal: 0.000000, unit: m}
  a2x: {nominal: 0.311745, unit: m}
  a2y: {nominal: 0.390916, unit: m}
  a2z: {nominal: 0.020000, unit: m}
  a3x: {nominal: -0.111260, unit: m}
  a3y: {nominal: 0.487464, unit: m}
  a3z: {nominal: 0.000000, unit: m}
  a4x: {nominal: -0.450484, unit: m}
  a4y: {nominal: 0.216942, unit: m}
  a4z: {nominal: 0.020000, unit: m}
  a5x: {nominal: -0.450484, unit: m}
  a5y: {nominal: -0.216942, unit: m}
  a5z: {nominal: 0.000000, unit: m}
  a6x: {nominal: -0.111260, unit: m}
  a6y: {nominal: -0.487464, unit: m}
  a6z: {nominal: 0.020000, unit: m}
  a7x: {nominal: 0.311745, unit: m}
  a7y: {nominal: -0.390916, unit: m}
  a7z: {nominal: 0.000000, unit: m}
  b1x: {nominal: 0.124322, unit: m}
  b1y: {nominal: 0.156665, unit: m}
  b1z: {nominal: 0.000000, unit: m}
  b2x: {nominal: -0.044972, unit: m}
  b2y: {nominal: 0.194878, unit: m}
  b2z: {nominal: 0.000000, unit: m}
  b3x: {nominal: -0.180402, unit: m}
  b3y: {nominal: 0.086344, unit: m}
  b3z: {nominal: 0.000000, unit: m}
  b4x: {nominal: -0.179985, unit: m}
  b4y: {nominal: -0.087209, unit: m}
  b4z: {nominal: 0.000000, unit: m}
  b5x: {nominal: -0.044036, unit: m}
  b5y: {nominal: -0.195092, unit: m}
  b5z: {nominal: 0.000000, unit: m}
  b6x: {nominal: 0.125073, unit: m}
  b6y: {nominal: -0.156066, unit: m}
  b6z: {nominal: 0.000000, unit: m}
  b7x: {nominal: 0.199999, unit: m}
  b7y: {nominal: 0.000480, unit: m}
  b7z: {nominal: 0.000000, unit: m}
  L1: {nominal: 0.4, unit: m, doc: leg 1 length at theta1 = 0}
  L2: {nominal: 0.4, unit: m, doc: leg 2 length at theta2 = 0}
  L3: {nominal: 0.4, unit: m, doc: leg 3 length at theta3 = 0}
  L4: {nominal: 0.4, unit: m, doc: leg 4 length at theta4 = 0}
  L5: {nominal: 0.4, unit: m, doc: leg 5 length at theta5 = 0}
  L6: {nominal: 0.4, unit: m, doc: leg 6 length at theta6 = 0}
  L7: {nominal: 0.4, unit: m, doc: leg 7 length at theta7 = 0}

base:
  A1: [a1x, a1y, a1z]
  A2: [a2x, a2y, a2z]
  A3: [a3x, a3y, a3z]
  A4: [a4x, a4y, a4z]
  A5: [a5x, a5y, a5z]
  A6: [a6x, a6y, a6z]
  A7: [a7x, a7y, a7z]

platform:
  B1: [b1x, b1y, b1z]
  B2: [b2x, b2y, b2z]
  B3: [b3x, b3y, b3z]
  B4: [b4x, b4y, b4z]
  B5: [b5x, b5y, b5z]
  B6: [b6x, b6y, b6z]
  B7: [b7x, b7y, b7z]

legs:
  - {name: leg1, base: A1, platform: B1, joints: [U, P, S], actuated: 2,
     actuator: theta1, offset: L1, stroke: [0.0, 0.6]}
  - {name: leg2, base: A2, platform: B2, joints: [U, P, S], actuated: 2,
     actuator: theta2, offset: L2, stroke: [0.0, 0.6]}
  - {name: leg3, base: A3, platform: B3, joints: [U, P, S], actuated: 2,
     actuator: theta3, offset: L3, stroke: [0.0, 0.6]}
  - {name: leg4, base: A4, platform: B4, joints: [U, P, S], actuated: 2,
     actuator: theta4, offset: L4, stroke: [0.0, 0.6]}
  - {name: leg5, base: A5, platform: B5, joints: [U, P, S], actuated: 2,
     actuator: theta5, offset: L5, stroke: [0.0, 0.6]}
  - {name: leg6, base: A6, platform: B6, joints: [U, P, S], actuated: 2,
     actuator: theta6, offset: L6, stroke: [0.0, 0.6]}
  - {name: leg7, base: A7, platform: B7, joints: [U, P, S], actuated: 2,
     actuator: theta7, offset: L7, stroke: [0.0, 0.6]}

home:
  pose: [0.0, 0.0, 0.55, 0.0, 0.0, 0.0]   # x, y, z [m], roll, pitch, yaw [rad]
