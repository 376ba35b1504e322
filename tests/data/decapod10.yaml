# Spatial 6-DOF RA-PKM with 10 U-P-S legs (four redundant actuators: rho = 4, 210 six-leg
# subsets, 1260 schemes): the scaling case of bench/scaling.py (issue 8, item 5).
# Every attachment coordinate and every actuator offset is a parameter (10*3 + 10*3 + 10 = 70).
# Geometry (illustrative): base points at radii 0.4..0.75 m and heights 0..15 cm, platform
# points at radii 0.08..0.32 m and heights -5..5 cm; found by a random search and a hill climb
# (moving the legs of the worst subset) maximising the worst normalised sigma_min of the 210
# six-leg subsets at home (mrpgen.description.subset_conditioning: angular columns divided by
# the rms platform radius, rows normalised): 0.020, twice the loader's warning threshold.
# With 10 legs no six-leg subset is far from the others: 0.02 is what the search reached
# (octapod8: 0.12). Home: platform 0.55 m above the base, level.
# Source: illustrative.
mrpgen: 1
name: decapod10
title: Spatial 10-UPS RA-PKM (6 DOF, 10 prismatic actuators)
space: spatial
dof: 6

parameters:
  a1x: {nominal: 0.143048, unit: m}
  a1y: {nominal: 0.665788, unit: m}
  a1z: {nominal: 0.126403, unit: m}
  a2x: {nominal: -0.233015, unit: m}
  a2y: {nominal: 0.645434, unit: m}
  a2z: {nominal: 0.110112, unit: m}
  a3x: {nominal: -0.283739, unit: m}
  a3y: {nominal: 0.532131, unit: m}
  a3z: {nominal: 0.119176, unit: m}
  a4x: {nominal: -0.464133, unit: m}
  a4y: {nominal: 0.401768, unit: m}
  a4z: {nominal: 0.053644, unit: m}
  a5x: {nominal: -0.393916, unit: m}
  a5y: {nominal: 0.220191, unit: m}
  a5z: {nominal: 0.075584, unit: m}
  a6x: {nominal: -0.458401, unit: m}
  a6y: {nominal: 0.074034, unit: m}
  a6z: {nominal: 0.140879, unit: m}
  a7x: {nominal: -0.419315, unit: m}
  a7y: {nominal: -0.269790, unit: m}
  a7z: {nominal: 0.060961, unit: m}
  a8x: {nominal: -0.118220, unit: m}
  a8y: {nominal: -0.578735, unit: m}
  a8z: {nominal: 0.143892, unit: m}
  a9x: {nominal: 0.357157, unit: m}
  a9y: {nominal: -0.473768, unit: m}
  a9z: {nominal: 0.000227, unit: m}
  a10x: {nominal: 0.661678, unit: m}
  a10y: {nominal: -0.196249, unit: m}
  a10z: {nominal: 0.016182, unit: m}
  b1x: {nominal: 0.192479, unit: m}
  b1y: {nominal: 0.058841, unit: m}
  b1z: {nominal: -0.026855, unit: m}
  b2x: {nominal: -0.062106, unit: m}
  b2y: {nominal: 0.132808, unit: m}
  b2z: {nominal: 0.049723, unit: m}
  b3x: {nominal: 0.030471, unit: m}
  b3y: {nominal: -0.274037, unit: m}
  b3z: {nominal: 0.016158, unit: m}
  b4x: {nominal: 0.132591, unit: m}
  b4y: {nominal: -0.059611, unit: m}
  b4z: {nominal: 0.006459, unit: m}
  b5x: {nominal: 0.146824, unit: m}
  b5y: {nominal: -0.125345, unit: m}
  b5z: {nominal: -0.049995, unit: m}
  b6x: {nominal: -0.090977, unit: m}
  b6y: {nominal: -0.109000, unit: m}
  b6z: {nominal: -0.021457, unit: m}
  b7x: {nominal: 0.102053, unit: m}
  b7y: {nominal: 0.091571, unit: m}
  b7z: {nominal: -0.034955, unit: m}
  b8x: {nominal: -0.156703, unit: m}
  b8y: {nominal: -0.055789, unit: m}
  b8z: {nominal: 0.049448, unit: m}
  b9x: {nominal: 0.047807, unit: m}
  b9y: {nominal: 0.170539, unit: m}
  b9z: {nominal: 0.005075, unit: m}
  b10x: {nominal: -0.179102, unit: m}
  b10y: {nominal: -0.055707, unit: m}
  b10z: {nominal: -0.004186, unit: m}
  L1: {nominal: 0.4, unit: m, doc: leg 1 length at theta1 = 0}
  L2: {nominal: 0.4, unit: m, doc: leg 2 length at theta2 = 0}
  L3: {nominal: 0.4, unit: m, doc: leg 3 length at theta3 = 0}
  L4: {nominal: 0.4, unit: m, doc: leg 4 length at theta4 = 0}
  L5: {nominal: 0.4, unit: m, doc: leg 5 length at theta5 = 0}
  L6: {nominal: 0.4, unit: m, doc: leg 6 length at theta6 = 0}
  L7: {nominal: 0.4, unit: m, doc: leg 7 length at theta7 = 0}
  L8: {nominal: 0.4, unit: m, doc: leg 8 length at theta8 = 0}
  L9: {nominal: 0.4, unit: m, doc: leg 9 length at theta9 = 0}
  L10: {nominal: 0.4, unit: m, doc: leg 10 length at theta10 = 0}

base:
  A1: [a1x, a1y, a1z]
  A2: [a2x, a2y, a2z]
  A3: [a3x, a3y, a3z]
  A4: [a4x, a4y, a4z]
  A5: [a5x, a5y, a5z]
  A6: [a6x, a6y, a6z]
  A7: [a7x, a7y, a7z]
  A8: [a8x, a8y, a8z]
  A9: [a9x, a9y, a9z]
  A10: [a10x, a10y, a10z]

platform:
  B1: [b1x, b1y, b1z]
  B2: [b2x, b2y, b2z]
  B3: [b3x, b3y, b3z]
  B4: [b4x, b4y, b4z]
  B5: [b5x, b5y, b5z]
  B6: [b6x, b6y, b6z]
  B7: [b7x, b7y, b7z]
  B8: [b8x, b8y, b8z]
  B9: [b9x, b9y, b9z]
  B10: [b10x, b10y, b10z]

legs:
  - {name: leg1, base: A1, platform: B1, joints: [U, P, S], actuated: 2, actuator: theta1,
     offset: L1, stroke: [0.0, 0.8]}
  - {name: leg2, base: A2, platform: B2, joints: [U, P, S], actuated: 2, actuator: theta2,
     offset: L2, stroke: [0.0, 0.8]}
  - {name: leg3, base: A3, platform: B3, joints: [U, P, S], actuated: 2, actuator: theta3,
     offset: L3, stroke: [0.0, 0.8]}
  - {name: leg4, base: A4, platform: B4, joints: [U, P, S], actuated: 2, actuator: theta4,
     offset: L4, stroke: [0.0, 0.8]}
  - {name: leg5, base: A5, platform: B5, joints: [U, P, S], actuated: 2, actuator: theta5,
     offset: L5, stroke: [0.0, 0.8]}
  - {name: leg6, base: A6, platform: B6, joints: [U, P, S], actuated: 2, actuator: theta6,
     offset: L6, stroke: [0.0, 0.8]}
  - {name: leg7, base: A7, platform: B7, joints: [U, P, S], actuated: 2, actuator: theta7,
     offset: L7, stroke: [0.0, 0.8]}
  - {name: leg8, base: A8, platform: B8, joints: [U, P, S], actuated: 2, actuator: theta8,
     offset: L8, stroke: [0.0, 0.8]}
  - {name: leg9, base: A9, platform: B9, joints: [U, P, S], actuated: 2, actuator: theta9,
     offset: L9, stroke: [0.0, 0.8]}
  - {name: leg10, base: A10, platform: B10, joints: [U, P, S], actuated: 2, actuator: theta10,
     offset: L10, stroke: [0.0, 0.8]}

home:
  pose: [0, 0, 0.55, 0, 0, 0]
