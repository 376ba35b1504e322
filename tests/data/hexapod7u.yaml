# hexapod7 (robots/hexapod7.yaml) with its legs written as general chains whose universal
# joints have an offset e_k between the two axes (joint 2 `origin: [0, 0, e_k]`): the end point
# then lies on no sphere about a fixed point, so the chain cannot be eliminated into one
# distance equation. Every e_k (nominal 0.02 m) is a parameter, as is every attachment
# coordinate and actuator offset (49 + 7 = 56). U: R about x, then R about y; P along the U's z
# axis (actuated, coordinate L_k + theta_k); the S at the platform is the point closure.
mrpgen: 1
name: hexapod7u
title: Spatial 7-UPS RA-PKM with offset universal joints (6 DOF, 7 prismatic actuators)
space: spatial
dof: 6

parameters:
  a1x: {nominal: 0.494729, unit: m}
  a1y: {nominal: -0.072408, unit: m}
  a1z: {nominal: 0.011, unit: m}
  a2x: {nominal: 0.258668, unit: m}
  a2y: {nominal: 0.427891, unit: m}
  a2z: {nominal: 0.017, unit: m}
  a3x: {nominal: -0.070941, unit: m}
  a3y: {nominal: 0.494942, unit: m}
  a3z: {nominal: 0.017, unit: m}
  a4x: {nominal: -0.434049, unit: m}
  a4y: {nominal: 0.248197, unit: m}
  a4z: {nominal: 0.008, unit: m}
  a5x: {nominal: -0.444849, unit: m}
  a5y: {nominal: -0.228276, unit: m}
  a5z: {nominal: 0.022, unit: m}
  a6x: {nominal: -0.153945, unit: m}
  a6y: {nominal: -0.475711, unit: m}
  a6z: {nominal: 0.03, unit: m}
  a7x: {nominal: 0.364095, unit: m}
  a7y: {nominal: -0.342688, unit: m}
  a7z: {nominal: 0.018, unit: m}
  b1x: {nominal: 0.153974, unit: m}
  b1y: {nominal: 0.105589, unit: m}
  b1z: {nominal: 0.0, unit: m}
  b2x: {nominal: 0.232046, unit: m}
  b2y: {nominal: 0.077495, unit: m}
  b2z: {nominal: 0.0, unit: m}
  b3x: {nominal: -0.158385, unit: m}
  b3y: {nominal: 0.171357, unit: m}
  b3z: {nominal: 0.0, unit: m}
  b4x: {nominal: 0.024915, unit: m}
  b4y: {nominal: 0.217765, unit: m}
  b4z: {nominal: 0.0, unit: m}
  b5x: {nominal: -0.103179, unit: m}
  b5y: {nominal: -0.208178, unit: m}
  b5z: {nominal: 0.0, unit: m}
  b6x: {nominal: -0.163887, unit: m}
  b6y: {nominal: -0.116212, unit: m}
  b6z: {nominal: 0.0, unit: m}
  b7x: {nominal: 0.192932, unit: m}
  b7y: {nominal: 0.067216, unit: m}
  b7z: {nominal: 0.0, unit: m}
  L1: {nominal: 0.4, unit: m, doc: leg 1 length at theta1 = 0}
  L2: {nominal: 0.4, unit: m, doc: leg 2 length at theta2 = 0}
  L3: {nominal: 0.4, unit: m, doc: leg 3 length at theta3 = 0}
  L4: {nominal: 0.4, unit: m, doc: leg 4 length at theta4 = 0}
  L5: {nominal: 0.4, unit: m, doc: leg 5 length at theta5 = 0}
  L6: {nominal: 0.4, unit: m, doc: leg 6 length at theta6 = 0}
  L7: {nominal: 0.4, unit: m, doc: leg 7 length at theta7 = 0}
  e1: {nominal: 0.02, unit: m, doc: offset between the two U axes of leg 1}
  e2: {nominal: 0.02, unit: m, doc: offset between the two U axes of leg 2}
  e3: {nominal: 0.02, unit: m, doc: offset between the two U axes of leg 3}
  e4: {nominal: 0.02, unit: m, doc: offset between the two U axes of leg 4}
  e5: {nominal: 0.02, unit: m, doc: offset between the two U axes of leg 5}
  e6: {nominal: 0.02, unit: m, doc: offset between the two U axes of leg 6}
  e7: {nominal: 0.02, unit: m, doc: offset between the two U axes of leg 7}

base:
  A1: [a1x, a1y, a1z]
  A2: [a2x, a2y, a2z]
  A3: [a3x, a3y, a3z]
  A4: [a4x, a4y, a4z]
  A5: [a5x, a5y, a5z]
  A6: [a6x, a6y, a6z]
  A7: [a7x, a7y, a7z]

platform:
  B1: [b1x, b1y, b1z]
  B2: [b2x, b2y, b2z]
  B3: [b3x, b3y, b3z]
  B4: [b4x, b4y, b4z]
  B5: [b5x, b5y, b5z]
  B6: [b6x, b6y, b6z]
  B7: [b7x, b7y, b7z]

legs:
  - name: leg1
    base: A1
    platform: B1
    actuator: theta1
    offset: L1
    stroke: [0.0, 0.6]
    chain:
      - {type: R, axis: [1, 0, 0]}
      - {type: R, axis: [0, 1, 0], origin: [0, 0, e1]}
      - {type: P, axis: [0, 0, 1], actuated: true}
  - name: leg2
    base: A2
    platform: B2
    actuator: theta2
    offset: L2
    stroke: [0.0, 0.6]
    chain:
      - {type: R, axis: [1, 0, 0]}
      - {type: R, axis: [0, 1, 0], origin: [0, 0, e2]}
      - {type: P, axis: [0, 0, 1], actuated: true}
  - name: leg3
    base: A3
    platform: B3
    actuator: theta3
    offset: L3
    stroke: [0.0, 0.6]
    chain:
      - {type: R, axis: [1, 0, 0]}
      - {type: R, axis: [0, 1, 0], origin: [0, 0, e3]}
      - {type: P, axis: [0, 0, 1], actuated: true}
  - name: leg4
    base: A4
    platform: B4
    actuator: theta4
    offset: L4
    stroke: [0.0, 0.6]
    chain:
      - {type: R, axis: [1, 0, 0]}
      - {type: R, axis: [0, 1, 0], origin: [0, 0, e4]}
      - {type: P, axis: [0, 0, 1], actuated: true}
  - name: leg5
    base: A5
    platform: B5
    actuator: theta5
    offset: L5
    stroke: [0.0, 0.6]
    chain:
      - {type: R, axis: [1, 0, 0]}
      - {type: R, axis: [0, 1, 0], origin: [0, 0, e5]}
      - {type: P, axis: [0, 0, 1], actuated: true}
  - name: leg6
    base: A6
    platform: B6
    actuator: theta6
    offset: L6
    stroke: [0.0, 0.6]
    chain:
      - {type: R, axis: [1, 0, 0]}
      - {type: R, axis: [0, 1, 0], origin: [0, 0, e6]}
      - {type: P, axis: [0, 0, 1], actuated: true}
  - name: leg7
    base: A7
    platform: B7
    actuator: theta7
    offset: L7
    stroke: [0.0, 0.6]
    chain:
      - {type: R, axis: [1, 0, 0]}
      - {type: R, axis: [0, 1, 0], origin: [0, 0, e7]}
      - {type: P, axis: [0, 0, 1], actuated: true}

home:
  pose: [0.0, 0.0, 0.55, 0.0, 0.0, 0.0]   # x, y, z [m], roll, pitch, yaw [rad]
