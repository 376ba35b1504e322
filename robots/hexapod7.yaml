# Spatial 6-DOF RA-PKM with 7 U-P-S legs (one redundant actuator). Every attachment
# coordinate and every actuator offset is a parameter (7*3 + 7*3 + 7 = 49).
# Geometry (not symmetric on purpose: a 7-fold rotational copy of one leg is architecturally
# singular): base point k at angle 2*pi*k/7 + j_k on a circle of radius 0.5 m at height z_k;
# platform point k turned by the twist t_k from it, at radius r_k. Twists alternate in sign.
# The jitters were picked by a search maximising the worst normalised singular value over
# the 6-leg subsets (0.078 at home, >= 0.06 within 5 cm / 0.15 rad of it).
# Home: platform 0.55 m above the base, level; every 6-leg subset is regular there.
mrpgen: 1
name: hexapod7
title: Spatial 7-UPS RA-PKM (6 DOF, 7 prismatic actuators)
space: spatial
dof: 6

parameters:
  a1x: {nominal: 0.494729, unit: m}
  a1y: {nominal: -0.072408, unit: m}
  a1z: {nominal: 0.011000, unit: m}
  a2x: {nominal: 0.258668, unit: m}
  a2y: {nominal: 0.427891, unit: m}
  a2z: {nominal: 0.017000, unit: m}
  a3x: {nominal: -0.070941, unit: m}
  a3y: {nominal: 0.494942, unit: m}
  a3z: {nominal: 0.017000, unit: m}
  a4x: {nominal: -0.434049, unit: m}
  a4y: {nominal: 0.248197, unit: m}
  a4z: {nominal: 0.008000, unit: m}
  a5x: {nominal: -0.444849, unit: m}
  a5y: {nominal: -0.228276, unit: m}
  a5z: {nominal: 0.022000, unit: m}
  a6x: {nominal: -0.153945, unit: m}
  a6y: {nominal: -0.475711, unit: m}
  a6z: {nominal: 0.030000, unit: m}
  a7x: {nominal: 0.364095, unit: m}
  a7y: {nominal: -0.342688, unit: m}
  a7z: {nominal: 0.018000, unit: m}
  b1x: {nominal: 0.153974, unit: m}
  b1y: {nominal: 0.105589, unit: m}
  b1z: {nominal: 0.000000, unit: m}
  b2x: {nominal: 0.232046, unit: m}
  b2y: {nominal: 0.077495, unit: m}
  b2z: {nominal: 0.000000, unit: m}
  b3x: {nominal: -0.158385, unit: m}
  b3y: {nominal: 0.171357, unit: m}
  b3z: {nominal: 0.000000, unit: m}
  b4x: {nominal: 0.024915, unit: m}
  b4y: {nominal: 0.217765, unit: m}
  b4z: {nominal: 0.000000, unit: m}
  b5x: {nominal: -0.103179, unit: m}
  b5y: {nominal: -0.208178, unit: m}
  b5z: {nominal: 0.000000, unit: m}
  b6x: {nominal: -0.163887, unit: m}
  b6y: {nominal: -0.116212, unit: m}
  b6z: {nominal: 0.000000, unit: m}
  b7x: {nominal: 0.192932, unit: m}
  b7y: {nominal: 0.067216, unit: m}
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
