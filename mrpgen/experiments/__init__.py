"""Simulated experiments: a plant on the Pinocchio reference that measures MRPs (method §5)."""
