# Bad robot: 12 spatial U-P-S legs give C(12, 6) = 924 six-leg subsets, above the cap (462).
mrpgen: 1
name: twelve
space: spatial
dof: 6

parameters:
  a1x: 0.591027
  a1y: 0.103377
  a1z: 0.003959
  a2x: 0.370242
  a2y: 0.472145
  a2z: 0.052859
  a3x: -0.227280
  a3y: 0.555287
  a3z: 0.045934
  a4x: -0.504973
  a4y: 0.324041
  a4z: 0.006235
  a5x: -0.531710
  a5y: 0.278001
  a5z: 0.064133
  a6x: -0.598346
  a6y: -0.044526
  a6z: 0.085263
  a7x: -0.582851
  a7y: -0.142424
  a7z: 0.059294
  a8x: -0.571105
  a8y: -0.183953
  a8z: 0.026010
  a9x: 0.013243
  a9y: -0.599854
  a9z: 0.083988
  a10x: 0.281433
  a10y: -0.529902
  a10z: 0.050950
  a11x: 0.569040
  a11y: -0.190246
  a11z: 0.051089
  a12x: 0.571172
  a12y: -0.183747
  a12z: 0.075303
  b1x: 0.197205
  b1y: 0.177920
  b1z: -0.021125
  b2x: 0.017609
  b2y: 0.195377
  b2z: 0.019178
  b3x: 0.001022
  b3y: 0.178227
  b3z: 0.010997
  b4x: -0.157565
  b4y: 0.170079
  b4z: 0.017226
  b5x: -0.069917
  b5y: 0.183397
  b5z: -0.018503
  b6x: -0.198574
  b6y: -0.169804
  b6z: 0.018142
  b7x: -0.187638
  b7y: -0.053693
  b7z: -0.018521
  b8x: -0.197324
  b8y: 0.088191
  b8z: -0.025107
  b9x: 0.099862
  b9y: -0.192805
  b9z: 0.021314
  b10x: 0.009804
  b10y: -0.100970
  b10z: 0.021677
  b11x: 0.187719
  b11y: -0.019298
  b11z: 0.022592
  b12x: 0.159189
  b12y: 0.099957
  b12z: -0.001685
  L1: 0.3
  L2: 0.3
  L3: 0.3
  L4: 0.3
  L5: 0.3
  L6: 0.3
  L7: 0.3
  L8: 0.3
  L9: 0.3
  L10: 0.3
  L11: 0.3
  L12: 0.3

base:
  A1: [a1x, a1y, a1z]
  A2: [a2x, a2y, a2z]
  A3: [a3x, a3y, a3z]
  A4: [a4x, a4y, a4z]
  A5: [a5x, a5y, a5z]
  A6: [a6x, a6y, a6z]
  A7: [a7x, a7y, a7z]
  A8: [a8x, a8y, a8z]
  A9: [a9x, a9y, a9z]
  A10: [a10x, a10y, a10z]
  A11: [a11x, a11y, a11z]
  A12: [a12x, a12y, a12z]

platform:
  B1: [b1x, b1y, b1z]
  B2: [b2x, b2y, b2z]
  B3: [b3x, b3y, b3z]
  B4: [b4x, b4y, b4z]
  B5: [b5x, b5y, b5z]
  B6: [b6x, b6y, b6z]
  B7: [b7x, b7y, b7z]
  B8: [b8x, b8y, b8z]
  B9: [b9x, b9y, b9z]
  B10: [b10x, b10y, b10z]
  B11: [b11x, b11y, b11z]
  B12: [b12x, b12y, b12z]

legs:
  - {name: leg1, base: A1, platform: B1, joints: [U, P, S], actuated: 2, actuator: theta1, offset: L1}
  - {name: leg2, base: A2, platform: B2, joints: [U, P, S], actuated: 2, actuator: theta2, offset: L2}
  - {name: leg3, base: A3, platform: B3, joints: [U, P, S], actuated: 2, actuator: theta3, offset: L3}
  - {name: leg4, base: A4, platform: B4, joints: [U, P, S], actuated: 2, actuator: theta4, offset: L4}
  - {name: leg5, base: A5, platform: B5, joints: [U, P, S], actuated: 2, actuator: theta5, offset: L5}
  - {name: leg6, base: A6, platform: B6, joints: [U, P, S], actuated: 2, actuator: theta6, offset: L6}
  - {name: leg7, base: A7, platform: B7, joints: [U, P, S], actuated: 2, actuator: theta7, offset: L7}
  - {name: leg8, base: A8, platform: B8, joints: [U, P, S], actuated: 2, actuator: theta8, offset: L8}
  - {name: leg9, base: A9, platform: B9, joints: [U, P, S], actuated: 2, actuator: theta9, offset: L9}
  - {name: leg10, base: A10, platform: B10, joints: [U, P, S], actuated: 2, actuator: theta10, offset: L10}
  - {name: leg11, base: A11, platform: B11, joints: [U, P, S], actuated: 2, actuator: theta11, offset: L11}
  - {name: leg12, base: A12, platform: B12, joints: [U, P, S], actuated: 2, actuator: theta12, offset: L12}

home:
  pose: [0, 0, 0.55, 0, 0, 0]

