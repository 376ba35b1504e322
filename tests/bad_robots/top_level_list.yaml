# Bad robot: a list at the top level.
- mrpgen: 1
- name: fourrpr
