"""Independent numeric reference (Pinocchio, no sympy) for the generated code."""
