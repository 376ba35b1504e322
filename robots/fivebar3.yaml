# Planar five-bar with a redundant third arm: a point platform (2 DOF) driven by three R-R-R
# arms with actuated base revolutes. Illustrative geometry: base revolutes at (0, 0), (0.4, 0)
# and (0.2, 0.5) m, cranks 0.2 m, distal links 0.25, 0.3, 0.25 m; home at (0.2, 0.22) m.
# Calibration (docs/calibration.md, "Point platforms"): the encoders read angles only, so a
# uniform scale of every length is invisible to them: LB is the scale reference (measured, not
# calibrated). d2 differs from d1: with d1 = d2 and a1 = a2 = LB / 2 the elbows of arms 1 and 2
# coincide near home (a dead centre on a whole circle): condition ~1e6 there.
# Source: illustrative.
mrpgen: 1
name: fivebar3
title: Planar five-bar with a redundant third arm (2 DOF, 3 revolute actuators)
space: planar
dof: 2
platform_type: point

parameters:
  LB: {nominal: 0.4, unit: m, calibrate: false,
      doc: distance between the first two base revolutes (the scale reference)}
  cx: {nominal: 0.2, unit: m, doc: x of the third base revolute}
  cy: {nominal: 0.5, unit: m, doc: y of the third base revolute}
  a1: {nominal: 0.2, unit: m, doc: crank length of arm 1}
  a2: {nominal: 0.2, unit: m, doc: crank length of arm 2}
  a3: {nominal: 0.2, unit: m, doc: crank length of arm 3}
  d1: {nominal: 0.25, unit: m, doc: distal link length of arm 1}
  d2: {nominal: 0.3, unit: m, doc: distal link length of arm 2}
  d3: {nominal: 0.25, unit: m, doc: distal link length of arm 3}
  o2: {nominal: 0.0, unit: rad, doc: encoder zero offset of actuator 2}
  o3: {nominal: 0.0, unit: rad, doc: encoder zero offset of actuator 3}

base:
  A1: [0, 0]
  A2: [LB, 0]
  A3: [cx, cy]

platform:
  P: [0, 0]            # the end point itself

legs:
  - {name: arm1, base: A1, platform: P, joints: [R, R, R], actuated: 1, actuator: theta1,
     offset: 0, crank: [a1, 0], length: d1, stroke: [-1.4, 1.1]}
  - {name: arm2, base: A2, platform: P, joints: [R, R, R], actuated: 1, actuator: theta2,
     offset: o2, crank: [a2, 0], length: d2, stroke: [-3.98, -1.48]}
  - {name: arm3, base: A3, platform: P, joints: [R, R, R], actuated: 1, actuator: theta3,
     offset: o3, crank: [a3, 0], length: d3, stroke: [-1.7, 0.7]}

home:
  pose: [0.2, 0.22]
  theta: {theta1: -0.15051655430094613, theta2: -2.732551597565303, theta3: -0.5225680994499069}
