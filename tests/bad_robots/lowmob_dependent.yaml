# robots/3rps4.yaml with one defect: a passive R-P-S repeats the plane of leg 1: dependent constraints
mrpgen: 1
name: threerps4
title: Spatial 3-RPS + UPS RA-PKM (3 DOF, 4 prismatic actuators)
space: spatial
dof: 2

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

base:
  A1: [0, Rb, 0]
  A2: [-sqrt(3)/2*Rb, -Rb/2, 0]
  A3: [sqrt(3)/2*Rb, -Rb/2, 0]
  A4: [a4x, a4y, 0]

platform:
  B1: [0, rp, 0]
  B2: [-sqrt(3)/2*rp, -rp/2, 0]
  B3: [sqrt(3)/2*rp, -rp/2, 0]
  B4: [b4x, b4y, 0]

legs:
  - {name: leg1, base: A1, platform: B1, joints: [R, P, S], actuated: 2, axis: [-1, 0, 0],
     actuator: theta1, offset: L1, stroke: [0.25, 0.65]}
  - {name: leg2, base: A2, platform: B2, joints: [R, P, S], actuated: 2,
     axis: [0.5, -sqrt(3)/2, 0], actuator: theta2, offset: L2, stroke: [0.25, 0.65]}
  - {name: leg3, base: A3, platform: B3, joints: [R, P, S], actuated: 2,
     axis: [0.5, sqrt(3)/2, 0], actuator: theta3, offset: L3, stroke: [0.25, 0.65]}
  - {name: leg4, base: A4, platform: B4, joints: [U, P, S], actuated: 2, actuator: theta4,
     offset: L4, stroke: [0.25, 0.75]}
passive_legs:
  - {name: plane1, base: A1, platform: B1, joints: [R, P, S], axis: [-1, 0, 0]}

home:
  pose: [0, 0, 0.4, 0, 0, 0]
