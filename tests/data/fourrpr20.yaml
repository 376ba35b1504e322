# Planar 4RPR (the geometry of robots/4rpr.yaml) with the full parameter set: every base and
# platform attachment coordinate and every actuator offset is a parameter, 4*2 + 4*2 + 4 = 20.
# Legs 1 and 4 attach at their own platform points P1 and P4, both nominally at the vertex C of
# robots/4rpr.yaml (so the nominal machine is that 4RPR at pi0). Self-calibration cannot fix
# the base frame or the platform frame (docs/method.md section 6): the identification Jacobian
# has the 3 + 3 rigid motions of the base points and of the platform points in its null space,
# rank 20 - 6 = 14 (tests/test_gauge.py).
mrpgen: 1
name: fourrpr20
title: Planar 4RPR with every attachment coordinate and offset a parameter (20)
space: planar
dof: 3

parameters:
  a1x: {nominal: 0.0, unit: m}
  a1y: {nominal: 0.0, unit: m}
  a2x: {nominal: 0.5, unit: m}
  a2y: {nominal: 0.0, unit: m}
  a3x: {nominal: 0.5, unit: m}
  a3y: {nominal: 0.5, unit: m}
  a4x: {nominal: 0.0, unit: m}
  a4y: {nominal: 0.5, unit: m}
  p1x: {nominal: 0.0, unit: m}
  p1y: {nominal: 0.0, unit: m}
  p2x: {nominal: 0.15, unit: m}
  p2y: {nominal: 0.0, unit: m}
  p3x: {nominal: 0.075, unit: m}
  p3y: {nominal: sqrt(3)/2*0.15, unit: m}
  p4x: {nominal: 0.0, unit: m}
  p4y: {nominal: 0.0, unit: m}
  L1: {nominal: 0.0, unit: m, doc: length of leg 1 at theta1 = 0}
  L2: {nominal: 0.0, unit: m, doc: length of leg 2 at theta2 = 0}
  L3: {nominal: 0.0, unit: m, doc: length of leg 3 at theta3 = 0}
  L4: {nominal: 0.0, unit: m, doc: length of leg 4 at theta4 = 0}

base:
  A1: [a1x, a1y]
  A2: [a2x, a2y]
  A3: [a3x, a3y]
  A4: [a4x, a4y]

platform:
  P1: [p1x, p1y]
  P2: [p2x, p2y]
  P3: [p3x, p3y]
  P4: [p4x, p4y]

legs:
  - {name: leg1, base: A1, platform: P1, joints: [R, P, R], actuated: 2, actuator: theta1,
     offset: L1, stroke: [0.02, 0.75]}
  - {name: leg2, base: A2, platform: P2, joints: [R, P, R], actuated: 2, actuator: theta2,
     offset: L2, stroke: [0.02, 0.75]}
  - {name: leg3, base: A3, platform: P3, joints: [R, P, R], actuated: 2, actuator: theta3,
     offset: L3, stroke: [0.02, 0.75]}
  - {name: leg4, base: A4, platform: P4, joints: [R, P, R], actuated: 2, actuator: theta4,
     offset: L4, stroke: [0.02, 0.75]}

home:
  pose: [0.2, 0.2, 0.0]
