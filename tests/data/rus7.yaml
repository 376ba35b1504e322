# Test robot (reference tests): a spatial 6-DOF platform on 7 moving-anchor legs, five cranks
# (R-U-S, R-S-S alternating; base revolutes about the tangent of the base circle, cranks of
# 0.15 m radial at theta = 0) and two vertical sliders (P-U-S). Attachment points of
# robots/hexapod7.yaml; link lengths chosen so that every leg closes at home with every crank
# at 0.5 rad and every slider at 0.1 m. Source: illustrative (tests/data, not a library robot).
mrpgen: 1
name: rus7
title: Spatial 6-DOF platform on five crank and two slider legs (test robot)
space: spatial
dof: 6

parameters:
  d1: {nominal: 0.7961745418139982, unit: m, doc: link length of leg 1}
  o1: {nominal: 0.0, unit: rad, doc: zero offset of actuator 1}
  d2: {nominal: 0.7676636425195208, unit: m, doc: link length of leg 2}
  o2: {nominal: 0.0, unit: rad, doc: zero offset of actuator 2}
  d3: {nominal: 0.7593855426199719, unit: m, doc: link length of leg 3}
  o3: {nominal: 0.0, unit: rad, doc: zero offset of actuator 3}
  d4: {nominal: 0.8453786903287462, unit: m, doc: link length of leg 4}
  o4: {nominal: 0.0, unit: rad, doc: zero offset of actuator 4}
  d5: {nominal: 0.7594827627993765, unit: m, doc: link length of leg 5}
  o5: {nominal: 0.0, unit: rad, doc: zero offset of actuator 5}
  d6: {nominal: 0.5529361394998522, unit: m, doc: link length of leg 6}
  o6: {nominal: 0.0, unit: m, doc: zero offset of actuator 6}
  d7: {nominal: 0.6196305849334748, unit: m, doc: link length of leg 7}
  o7: {nominal: 0.0, unit: m, doc: zero offset of actuator 7}

base:
  A1: [0.494729, -0.072408, 0.011]
  A2: [0.258668, 0.427891, 0.017]
  A3: [-0.070941, 0.494942, 0.017]
  A4: [-0.434049, 0.248197, 0.008]
  A5: [-0.444849, -0.228276, 0.022]
  A6: [-0.153945, -0.475711, 0.03]
  A7: [0.364095, -0.342688, 0.018]

platform:
  B1: [0.153974, 0.105589, 0.0]
  B2: [0.232046, 0.077495, 0.0]
  B3: [-0.158385, 0.171357, 0.0]
  B4: [0.024915, 0.217765, 0.0]
  B5: [-0.103179, -0.208178, 0.0]
  B6: [-0.163887, -0.116212, 0.0]
  B7: [0.192932, 0.067216, 0.0]

legs:
  - {name: leg1, base: A1, platform: B1, joints: [R, U, S], actuated: 1, actuator: theta1,
     offset: o1, crank: [0.14841878848582388, -0.021722412950689236, 0], axis: [0.14481608633792825, 0.9894585899054925, 0], length: d1, stroke: [-0.5, 1.5]}
  - {name: leg2, base: A2, platform: B2, joints: [R, S, S], actuated: 1, actuator: theta2,
     offset: o2, crank: [0.07760042450544191, 0.12836734053712887, 0], axis: [-0.8557822702475258, 0.5173361633696127, 0], length: d2, stroke: [-0.5, 1.5]}
  - {name: leg3, base: A3, platform: B3, joints: [R, U, S], actuated: 1, actuator: theta3,
     offset: o3, crank: [-0.0212822911106017, 0.14848253798034164, 0], axis: [-0.989883586535611, -0.14188194073734467, 0], length: d3, stroke: [-0.5, 1.5]}
  - {name: leg4, base: A4, platform: B4, joints: [R, S, S], actuated: 1, actuator: theta4,
     offset: o4, crank: [-0.1302146257229944, 0.07445905752707649, 0], axis: [-0.4963937168471766, -0.8680975048199626, 0], length: d4, stroke: [-0.5, 1.5]}
  - {name: leg5, base: A5, platform: B5, joints: [R, U, S], actuated: 1, actuator: theta5,
     offset: o5, crank: [-0.1334545492025835, -0.06848272261771737, 0], axis: [0.4565514841181158, -0.8896969946838901, 0], length: d5, stroke: [-0.5, 1.5]}
  - {name: leg6, base: A6, platform: B6, joints: [P, U, S], actuated: 1, actuator: theta6,
     offset: o6, direction: [0, 0, 1], length: d6, stroke: [-0.1, 0.3]}
  - {name: leg7, base: A7, platform: B7, joints: [P, U, S], actuated: 1, actuator: theta7,
     offset: o7, direction: [0, 0, 1], length: d7, stroke: [-0.1, 0.3]}

home:
  pose: [0, 0, 0.55, 0, 0, 0]
  theta: {theta1: 0.5, theta2: 0.5, theta3: 0.5, theta4: 0.5, theta5: 0.5, theta6: 0.1, theta7: 0.1}
