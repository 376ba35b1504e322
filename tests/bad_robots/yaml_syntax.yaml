# Bad robot: YAML syntax error (unclosed flow sequence on line 9).
mrpgen: 1
name: fourrpr
space: planar
dof: 3
parameters:
  k: {nominal: 0.15, unit: m}
base:
  A1: [0, 0
  A2: [LH, 0]
