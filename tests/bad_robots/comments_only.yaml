# Bad robot: nothing but comments.
# mrpgen: 1
