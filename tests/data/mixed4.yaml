# Test robot (reference tests): a planar 3-DOF platform on four legs of three kinds, one R-P-R
# (prismatic), one R-R-R (crank) and two P-R-R (sliders along the top and left edges of the
# base square). Base square of side 0.6 m, square platform of half-diagonal 0.1 m (the 4RRR
# layout); home readings solved numerically. Source: illustrative (tests/data, not a library
# robot).
mrpgen: 1
name: mixed4
title: Planar platform on R-P-R, R-R-R and two P-R-R legs (test robot)
space: planar
dof: 3

parameters:
  L1: {nominal: 0.2, unit: m, doc: leg 1 length at theta1 = 0}
  LH: {nominal: 0.6, unit: m}
  LV: {nominal: 0.6, unit: m}
  a2: {nominal: 0.3, unit: m, doc: crank length of leg 2}
  d2: {nominal: 0.3, unit: m}
  o2: {nominal: 0.0, unit: rad}
  d3: {nominal: 0.3, unit: m}
  o3: {nominal: 0.1, unit: m}
  s3: {nominal: 0.0, doc: slope of the slider line of leg 3}
  d4: {nominal: 0.25, unit: m}
  o4: {nominal: 0.1, unit: m}
  k:  {nominal: 0.1, unit: m, doc: half-diagonal of the square platform}

base:
  A1: [0, 0]
  A2: [LH, 0]
  A3: [LH, LV]
  A4: [0, LV]

platform:
  B1: [-k/sqrt(2), -k/sqrt(2)]
  B2: [k/sqrt(2), -k/sqrt(2)]
  B3: [k/sqrt(2), k/sqrt(2)]
  B4: [-k/sqrt(2), k/sqrt(2)]

legs:
  - {name: leg1, base: A1, platform: B1, joints: [R, P, R], actuated: 2, actuator: theta1,
     offset: L1, stroke: [0.0, 0.3]}
  - {name: leg2, base: A2, platform: B2, joints: [R, R, R], actuated: 1, actuator: theta2,
     offset: o2, crank: [a2, 0], length: d2, stroke: [-0.2, 2.9]}
  - {name: leg3, base: A3, platform: B3, joints: [P, R, R], actuated: 1, actuator: theta3,
     offset: o3, direction: [-1, s3], length: d3, stroke: [-0.25, 0.15]}
  - {name: leg4, base: A4, platform: B4, joints: [P, R, R], actuated: 1, actuator: theta4,
     offset: o4, direction: [0, -1], length: d4, stroke: [0.05, 0.4]}

home:
  pose: [0.3, 0.3, 0.0]
  theta: {theta2: 1.3563582699320227, theta3: -0.06416973546979787, theta4: 0.22892067674111238}
