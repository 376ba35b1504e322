"""Actuation schemes: lock delta-1 actuators, drive one, watch the other rho (method §2-3)."""

from __future__ import annotations

from dataclasses import dataclass
from itertools import combinations


@dataclass(frozen=True)
class Scheme:
    """One actuation scheme; actuator indices are 0-based leg positions."""

    index: int
    locked: tuple[int, ...]
    driver: int
    passive: tuple[int, ...]
    #: per passive actuator, the index of its indicator (the delta-subset locked + {passive})
    indicators: tuple[int, ...]
    #: the delta-subset locked + {driver}: its determinant must be non-zero at the MRP
    driver_subset: int


def subsets(m: int, delta: int) -> list[tuple[int, ...]]:
    """The distinct indicator subsets: every delta-subset of the m legs, lexicographic."""
    return list(combinations(range(m), delta))


def enumerate_schemes(m: int, delta: int) -> list[Scheme]:
    """All (rho+1) * C(m, delta-1) schemes, ordered by lock set, then driver."""
    index = {s: k for k, s in enumerate(subsets(m, delta))}
    out = []
    for locked in combinations(range(m), delta - 1):
        free = [i for i in range(m) if i not in locked]
        for driver in free:
            passive = tuple(i for i in free if i != driver)
            inds = tuple(index[tuple(sorted(locked + (i,)))] for i in passive)
            out.append(Scheme(len(out), locked, driver, passive, inds,
                              index[tuple(sorted(locked + (driver,)))]))
    return out


def scheme_label(s: Scheme, names: tuple[str, ...]) -> str:
    """Human-readable scheme: ``lock theta1+theta4, drive theta3, watch theta2``."""
    return (f"lock {'+'.join(names[i] for i in s.locked)}, drive {names[s.driver]}, "
            f"watch {'+'.join(names[i] for i in s.passive)}")


def with_passive(pkg, legs) -> list[int]:
    """Rows of a square system of a generated package (M, NPASSIVE): the legs, then every
    passive constraint row M .. M + NPASSIVE - 1 (lower mobility; none otherwise)."""
    return list(legs) + list(range(pkg.M, pkg.M + getattr(pkg, "NPASSIVE", 0)))
