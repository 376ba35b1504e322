# Test robot: robots/3rps4.yaml with a second redundant U-P-S leg (10 subsets: the shared
# gradient kernels with passive constraint rows).
# Spatial 3-DOF 3-RPS lower-mobility PKM with a fourth, redundant U-P-S leg (m = 4, dof = 3,
# rho = 1). source: illustrative (the symmetric 3-RPS layout of Lee and Shah, "Kinematic
# analysis of a three-degrees-of-freedom in-parallel actuated manipulator", IEEE J. Robotics
# and Automation 4(3), 1988; dimensions illustrative).
# Legs 1-3: a base revolute whose axis is tangent to the base circle (radius Rb) confines each
# leg to its radial-vertical plane, (B - A) . n = 0: three passive constraint rows, so the
# platform keeps dof = 6 - 3 = 3 (heave and two tilts; x, y, yaw follow). The actuated
# prismatic sets the leg length L_k + theta_k; a spherical joint holds the platform (radius rp).
# Leg 4: a U-P-S leg from the base between legs 1 and 3 to the platform between legs 1 and 2,
# the redundant actuator.
mrpgen: 1
name: threerps5
title: Spatial 3-RPS + 2 UPS RA-PKM (3 DOF, 5 prismatic actuators)
space: spatial
dof: 3

parameters:
  Rb: {nominal: 0.3, unit: m, doc: radius of the base circle of the revolutes}
  rp: {nominal: 0.15, unit: m, doc: radius of the platform circle of the spherical joints}
  L1: {nominal: 0.0, unit: m, doc: zero offset of actuator 1}
  L2: {nominal: 0.0, unit: m, doc: zero offset of actuator 2}
  L3: {nominal: 0.0, unit: m, doc: zero offset of actuator 3}
  L4: {nominal: 0.0, unit: m, doc: zero offset of actuator 4}
  a4x: {nominal: 0.259808, unit: m}
  a4y: {nominal: 0.15, unit: m}
  b4x: {nominal: -0.075, unit: m}
  b4y: {nominal: 0.129904, unit: m}
  L5: {nominal: 0.0, unit: m, doc: zero offset of actuator 5}

base:
  A1: [0, Rb, 0]
  A2: [-sqrt(3)/2*Rb, -Rb/2, 0]
  A3: [sqrt(3)/2*Rb, -Rb/2, 0]
  A4: [a4x, a4y, 0]
  A5: [-0.259808, 0.15, 0]

platform:
  B1: [0, rp, 0]
  B2: [-sqrt(3)/2*rp, -rp/2, 0]
  B3: [sqrt(3)/2*rp, -rp/2, 0]
  B4: [b4x, b4y, 0]
  B5: [0.075, 0.129904, 0]

legs:
  - {name: leg1, base: A1, platform: B1, joints: [R, P, S], actuated: 2, axis: [-1, 0, 0],
     actuator: theta1, offset: L1, stroke: [0.25, 0.65]}
  - {name: leg2, base: A2, platform: B2, joints: [R, P, S], actuated: 2,
     axis: [0.5, -sqrt(3)/2, 0], actuator: theta2, offset: L2, stroke: [0.25, 0.65]}
  - {name: leg3, base: A3, platform: B3, joints: [R, P, S], actuated: 2,
     axis: [0.5, sqrt(3)/2, 0], actuator: theta3, offset: L3, stroke: [0.25, 0.65]}
  - {name: leg4, base: A4, platform: B4, joints: [U, P, S], actuated: 2, actuator: theta4,
     offset: L4, stroke: [0.25, 0.75]}
  - {name: leg5, base: A5, platform: B5, joints: [U, P, S], actuated: 2, actuator: theta5,
     offset: L5, stroke: [0.25, 0.75]}

home:
  pose: [0, 0, 0.4, 0, 0, 0]
