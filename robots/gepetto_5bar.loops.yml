# Loop-closure sidecar of robots/gepetto_5bar.urdf, the planar five-bar linkage of Gepetto's
# example-parallel-robots (robots/5bar_linkage, BSD-3-Clause: see robots/gepetto_5bar.SOURCE).
# closed_loop, type and name_mot are that repository's robot.yaml, unchanged; the rest is what
# mrpgen needs (docs/robot-format.md section 14). The linkage moves in the URDF's yz plane: the
# base frame is the root link turned by pitch pi/2 (its z axis along the URDF x axis, its x axis
# pointing down, -z of the URDF). It has two arms for two DOF, so it is NOT redundantly
# actuated and mrpgen refuses to build it (name_mot: not redundantly actuated); it is shipped
# to show that a public URDF reads as is and its geometry matches Pinocchio's.
# Check: mrpgen build robots/gepetto_5bar.urdf --closures robots/gepetto_5bar.loops.yml
mrpgen: 1
name: gepetto5bar
title: Planar five-bar linkage of Gepetto's example-parallel-robots (2 DOF, 2 revolute actuators)
space: planar
dof: 2
platform_type: point
base_frame: {frame: built, rpy: [0, pi/2, 0]}
platform_frame: closedloop1_B     # the revolute joining the two distal links (a point platform)

closed_loop: [['closedloop1_A', 'closedloop1_B']]
type: ['6d']
name_mot: ['mot1', 'mot2']

parameters:
  a1: {nominal: 0.46, unit: m, doc: crank length of arm 1 (rod)}
  d1: {nominal: 0.46, unit: m, doc: distal link length of arm 1 (rod_2)}
  a2: {nominal: 0.46, unit: m, doc: crank length of arm 2 (rod_3)}
  d2: {nominal: 0.46, unit: m, doc: "distal link length of arm 2 (end_rod, up to the joint)"}
  o2: {nominal: 0.0, unit: rad, doc: encoder zero offset of actuator 2}

geometry:                         # URDF joint origins that are parameters (in the parent link)
  free1: {xyz: [0, -a1, 0.05]}
  closedloop1_A: {xyz: [0, -d1, 0]}
  free2: {xyz: [0, a2, 0]}
  closedloop1_B: {xyz: [0, -d2, 0.05]}

actuators:                        # URDF joint coordinate = offset + reading
  mot1: {name: theta1, leg: arm1, stroke: [-1.5, 1.5]}
  mot2: {name: theta2, leg: arm2, offset: o2, stroke: [-1.5, 1.5]}

home:
  pose: [0.7, 0.0]                # below the base, elbows outward
  theta: {theta1: 0.4049129004993235, theta2: -0.4049129004993235}
