# a crank stroke wider than one turn
mrpgen: 1
name: fourrrr
title: Planar 4RRR RA-PKM (3 DOF, 4 revolute actuators)
space: planar
dof: 3

parameters:
  LH: {nominal: 0.6, unit: m, doc: horizontal side of the base square}
  LV: {nominal: 0.6, unit: m, doc: vertical side of the base square}
  a1: {nominal: 0.3, unit: m, doc: crank length of leg 1}
  a2: {nominal: 0.3, unit: m, doc: crank length of leg 2}
  a3: {nominal: 0.3, unit: m, doc: crank length of leg 3}
  a4: {nominal: 0.3, unit: m, doc: crank length of leg 4}
  d1: {nominal: 0.3, unit: m, doc: distal link length of leg 1}
  d2: {nominal: 0.3, unit: m, doc: distal link length of leg 2}
  d3: {nominal: 0.3, unit: m, doc: distal link length of leg 3}
  d4: {nominal: 0.3, unit: m, doc: distal link length of leg 4}
  o2: {nominal: 0.0, unit: rad, doc: encoder zero offset of actuator 2}
  o3: {nominal: 0.0, unit: rad, doc: encoder zero offset of actuator 3}
  o4: {nominal: 0.0, unit: rad, doc: encoder zero offset of actuator 4}
  k:  {nominal: 0.1, unit: m, doc: half-diagonal of the square platform}

base:
  A1: [0, 0]
  A2: [LH, 0]
  A3: [LH, LV]
  A4: [0, LV]

platform:             # square corners, counter-clockwise, platform frame at its centre
  B1: [-k/sqrt(2), -k/sqrt(2)]
  B2: [k/sqrt(2), -k/sqrt(2)]
  B3: [k/sqrt(2), k/sqrt(2)]
  B4: [-k/sqrt(2), k/sqrt(2)]

legs:                 # crank: the vector A -> elbow at joint angle 0 (along the base x axis)
  - {name: leg1, base: A1, platform: B1, joints: [R, R, R], actuated: 1, actuator: theta1,
     offset: 0, crank: [a1, 0], length: d1, stroke: [-1.8, 1.4]}
  - {name: leg2, base: A2, platform: B2, joints: [R, R, R], actuated: 1, actuator: theta2,
     offset: o2, crank: [a2, 0], length: d2, stroke: [-4.0, 2.9]}
  - {name: leg3, base: A3, platform: B3, joints: [R, R, R], actuated: 1, actuator: theta3,
     offset: o3, crank: [a3, 0], length: d3, stroke: [1.4, 4.5]}
  - {name: leg4, base: A4, platform: B4, joints: [R, R, R], actuated: 1, actuator: theta4,
     offset: o4, crank: [a4, 0], length: d4, stroke: [-3.4, -0.2]}

home:                 # platform centred and level; every elbow outside the square
  pose: [0.3, 0.3, 0.0]
  theta: {theta1: -0.21443805686287343, theta2: 1.3563582699320231, theta3: 2.9271545967269197, theta4: -1.78523438365777}
