"""Symbolic model: closure constraints, Jacobians, actuation schemes and indicator functions."""

from .closure import SymbolicModel, derive

__all__ = ["SymbolicModel", "derive"]
