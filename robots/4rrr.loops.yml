# Loop-closure sidecar of robots/4rrr.urdf: the planar 4RRR of robots/4rrr.yaml.
# Build: mrpgen build robots/4rrr.urdf --closures robots/4rrr.loops.yml
# Source: illustrative (no public URDF of a redundantly actuated parallel robot was found).
mrpgen: 1
name: fourrrr
title: Planar 4RRR RA-PKM (3 DOF, 4 revolute actuators)
space: planar
dof: 3
platform_frame: centre            # square platform, frame at its centre

closed_loop: [[tip2, B2_frame], [tip3, B3_frame], [tip4, B4_frame]]
type: [3d, 3d, 3d]
name_mot: [A1, A2, A3, A4]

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

geometry:                         # URDF joint origins that are parameters
  A2: {xyz: [LH, 0, 0]}
  A3: {xyz: [LH, LV, 0]}
  A4: {xyz: [0, LV, 0]}
  elbow1: {xyz: [a1, 0, 0]}
  elbow2: {xyz: [a2, 0, 0]}
  elbow3: {xyz: [a3, 0, 0]}
  elbow4: {xyz: [a4, 0, 0]}
  B1: {xyz: [d1, 0, 0]}
  tip2_fix: {xyz: [d2, 0, 0]}
  tip3_fix: {xyz: [d3, 0, 0]}
  tip4_fix: {xyz: [d4, 0, 0]}
  centre_fix: {xyz: [k/sqrt(2), k/sqrt(2), 0]}    # from B1, in the platform link
  B2_fix: {xyz: [2*k/sqrt(2), 0, 0]}
  B3_fix: {xyz: [2*k/sqrt(2), 2*k/sqrt(2), 0]}
  B4_fix: {xyz: [0, 2*k/sqrt(2), 0]}

actuators:                        # URDF joint coordinate = offset + reading
  A1: {name: theta1, stroke: [-1.8, 1.4]}
  A2: {name: theta2, offset: o2, stroke: [-0.2, 2.9]}
  A3: {name: theta3, offset: o3, stroke: [1.4, 4.5]}
  A4: {name: theta4, offset: o4, stroke: [-3.4, -0.2]}

home:                 # platform centred and level; every elbow outside the square
  pose: [0.3, 0.3, 0.0]
  theta: {theta1: -0.21443805686287343, theta2: 1.3563582699320231, theta3: 2.9271545967269197, theta4: -1.78523438365777}
