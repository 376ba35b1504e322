"""Symbolic model: closure constraints, Jacobians, actuation schemes and indicator functions.

``derive`` and ``SymbolicModel`` load sympy on first use, so the combinatorics in
:mod:`.schemes` serve the run-time commands without it.
"""

__all__ = ["SymbolicModel", "derive"]


def __getattr__(name: str):
    if name in __all__:
        from . import closure

        return getattr(closure, name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
