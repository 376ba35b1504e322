# Bad robot: robot name 'mrp' (the generated runtime's namespace: its files and C identifiers)
mrpgen: 1
name: mrp
title: Planar 4RPR RA-PKM (3 DOF, 4 prismatic actuators)
space: planar
dof: 3

parameters:
  L1: {nominal: 0.0,  unit: m, doc: reference displacement of actuator 1 (length at theta1 = 0)}
  L4: {nominal: 0.0,  unit: m, doc: reference displacement of actuator 4}
  LH: {nominal: 0.5,  unit: m, doc: horizontal side of the base rectangle}
  LV: {nominal: 0.5,  unit: m, doc: vertical side of the base rectangle}
  k:  {nominal: 0.15, unit: m, doc: side of the equilateral platform triangle}

base:                 # attachment points in the base frame
  A1: [0, 0]
  A2: [LH, 0]
  A3: [LH, LV]
  A4: [0, LV]

platform:             # attachment points in the platform frame, triangle C, B, D counter-clockwise
  C: [0, 0]
  B: [k, 0]
  D: [k/2, sqrt(3)/2*k]

legs:
  - {name: leg1, base: A1, platform: C, joints: [R, P, R], actuated: 2, actuator: theta1,
     offset: L1, stroke: [0.02, 0.75]}
  - {name: leg2, base: A2, platform: B, joints: [R, P, R], actuated: 2, actuator: theta2,
     offset: 0, stroke: [0.02, 0.75]}
  - {name: leg3, base: A3, platform: D, joints: [R, P, R], actuated: 2, actuator: theta3,
     offset: 0, stroke: [0.02, 0.75]}
  - {name: leg4, base: A4, platform: C, joints: [R, P, R], actuated: 2, actuator: theta4,
     offset: L4, stroke: [0.02, 0.75]}

home:                 # assembly branch: platform inside the rectangle, C -> B -> D counter-clockwise
  pose: [0.2, 0.2, 0.0]     # x, y of C [m], phi [rad]
