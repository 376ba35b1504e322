# Loop-closure sidecar of robots/4rpr.urdf: the planar 4RPR of robots/4rpr.yaml (same parameters,
# legs, strokes and home). Build: mrpgen build robots/4rpr.urdf --closures robots/4rpr.loops.yml
# Closures in the convention of Gepetto's example-parallel-robots (closed_loop, type, name_mot);
# the rest is what MRP calibration needs (docs/robot-format.md section 14).
mrpgen: 1
name: fourrpr
title: Planar 4RPR RA-PKM (3 DOF, 4 prismatic actuators)
space: planar
dof: 3
platform_frame: platform          # URDF link: origin at vertex C, x axis along C -> B

closed_loop: [[leg2_slider, B], [leg3_slider, D], [leg4_slider, C]]
type: [3d, 3d, 3d]                # point joints at the cut: the platform revolutes
name_mot: [leg1_P, leg2_P, leg3_P, leg4_P]

parameters:
  L1: {nominal: 0.0,  unit: m, doc: reference displacement of actuator 1 (length at theta1 = 0)}
  L4: {nominal: 0.0,  unit: m, doc: reference displacement of actuator 4}
  LH: {nominal: 0.5,  unit: m, doc: horizontal side of the base rectangle}
  LV: {nominal: 0.5,  unit: m, doc: vertical side of the base rectangle}
  k:  {nominal: 0.15, unit: m, doc: side of the equilateral platform triangle}

geometry:                         # URDF joint origins that are parameters
  A2: {xyz: [LH, 0, 0]}
  A3: {xyz: [LH, LV, 0]}
  A4: {xyz: [0, LV, 0]}
  B_fix: {xyz: [k, 0, 0]}
  D_fix: {xyz: [k/2, sqrt(3)/2*k, 0]}

actuators:                        # URDF joint coordinate = offset + reading
  leg1_P: {name: theta1, leg: leg1, offset: L1, stroke: [0.02, 0.75]}
  leg2_P: {name: theta2, leg: leg2, stroke: [0.02, 0.75]}
  leg3_P: {name: theta3, leg: leg3, stroke: [0.02, 0.75]}
  leg4_P: {name: theta4, leg: leg4, offset: L4, stroke: [0.02, 0.75]}

home:
  pose: [0.2, 0.2, 0.0]     # x, y of C [m], phi [rad]
