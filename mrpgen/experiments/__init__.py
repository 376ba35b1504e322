"""Simulated experiments: a plant on the Pinocchio reference that measures MRPs (METHOD.md §5)."""
