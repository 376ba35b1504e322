# Test robot (reference tests): a spatial 3-DOF point platform driven by four legs, one of
# every spatial moving-anchor kind: R-U-S and R-S-S cranks (base revolutes about tangential,
# one tilted, axes), P-U-S and P-S-S sliders (one vertical, one slanted line). Delta-like,
# illustrative; home readings solved numerically (elbows outwards, carriages above the
# effector). Source: illustrative (tests/data, not a library robot).
mrpgen: 1
name: delta4
title: Spatial point platform with R-U-S, R-S-S, P-U-S and P-S-S legs (test robot)
space: spatial
dof: 3
platform_type: point

parameters:
  R:  {nominal: 0.25, unit: m, doc: base radius}
  rb: {nominal: 0.05, unit: m, doc: effector radius}
  a1: {nominal: 0.12, unit: m, doc: crank length of leg 1}
  a2: {nominal: 0.12, unit: m, doc: crank length of leg 2}
  t1: {nominal: 0.2, doc: tilt of the crank axis of leg 1}
  s4: {nominal: 0.3, doc: slant of the slider line of leg 4}
  d1: {nominal: 0.3, unit: m}
  d2: {nominal: 0.32, unit: m}
  d3: {nominal: 0.3, unit: m}
  d4: {nominal: 0.31, unit: m}
  o1: {nominal: 0.0, unit: rad}
  o2: {nominal: 0.1, unit: rad}
  o3: {nominal: 0.2, unit: m}
  o4: {nominal: 0.15, unit: m}

base:
  A1: [R, 0, 0]
  A2: [0, R, 0]
  A3: [-R, 0, 0]
  A4: [0, -R, 0]

platform:
  B1: [rb, 0, 0]
  B2: [0, rb, 0]
  B3: [-rb, 0, 0]
  B4: [0, -rb, 0]

legs:
  - {name: leg1, base: A1, platform: B1, joints: [R, U, S], actuated: 1, actuator: theta1,
     offset: o1, crank: [a1, 0, 0], axis: [t1, 1, 0], length: d1, stroke: [-2.2, -0.2]}
  - {name: leg2, base: A2, platform: B2, joints: [R, S, S], actuated: 1, actuator: theta2,
     offset: o2, crank: [0, a2, 0], axis: [-1, 0, 0], length: d2, stroke: [-2.3, -0.3]}
  - {name: leg3, base: A3, platform: B3, joints: [P, U, S], actuated: 1, actuator: theta3,
     offset: o3, direction: [0, 0, 1], length: d3, stroke: [0.1, 0.5]}
  - {name: leg4, base: A4, platform: B4, joints: [P, S, S], actuated: 1, actuator: theta4,
     offset: o4, direction: [0, s4, 1], length: d4, stroke: [0.3, 0.7]}

home:
  pose: [0.01, -0.02, 0.3]
  theta: {theta1: -1.2517712728184942, theta2: -1.3339137113685764, theta3: 0.3133072900770154, theta4: 0.48667562478219406}
