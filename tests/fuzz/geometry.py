"""Random valid robots: seeded geometry of every architecture the distance path takes.

A case is a robot file written from scratch (not a mutation): planar or spatial, a frame or a
point platform, dof + 1 to dof + 3 legs, each leg prismatic, a crank or a slider, at random
base and platform points around a random home pose. Crank and slider legs get the link length
that closes them at a random home joint value, so the file's home readings are exact and known
here (numpy only, nothing of mrpgen): the generated code must reproduce them.
"""

from __future__ import annotations

import math
import random
from dataclasses import dataclass

import numpy as np
from test_reference import rotation as _rotation  # the pose convention in closed form

#: joints of each leg kind, (space, kind) -> (joints, 1-based actuated joint)
JOINTS = {("planar", "prismatic"): ("[R, P, R]", 2), ("planar", "crank"): ("[R, R, R]", 1),
          ("planar", "slider"): ("[P, R, R]", 1), ("spatial", "prismatic"): ("[U, P, S]", 2),
          ("spatial", "crank"): ("[R, U, S]", 1), ("spatial", "slider"): ("[P, U, S]", 1)}
DOF = {("planar", "frame"): 3, ("planar", "point"): 2, ("spatial", "frame"): 6,
       ("spatial", "point"): 3}


@dataclass(frozen=True)
class GeometryCase:
    id: str
    text: str
    space: str
    platform_type: str
    home_pose: tuple[float, ...]
    home_theta: tuple[float, ...]


def _vec(v) -> str:
    return "[" + ", ".join(repr(float(c)) for c in v) + "]"


def _r(v):
    """Coordinates as the file writes them (the home readings are computed from these)."""
    return np.round(np.asarray(v, dtype=float), 9)


def random_geometry(rng: random.Random, index: int) -> GeometryCase:
    """One random valid robot (module docstring)."""
    space = rng.choice(["planar", "spatial"])
    ptype = rng.choice(["frame", "frame", "point"])
    dof = DOF[space, ptype]
    m = dof + rng.randint(1, 3)
    dim = 2 if space == "planar" else 3
    rb, rp = rng.uniform(0.35, 0.6), rng.uniform(0.08, 0.22)
    if space == "planar":
        pose = [rng.uniform(-0.03, 0.03), rng.uniform(-0.03, 0.03)]
        pose += [rng.uniform(-0.2, 0.2)] if ptype == "frame" else []
    else:
        pose = [rng.uniform(-0.03, 0.03), rng.uniform(-0.03, 0.03), rng.uniform(0.45, 0.6)]
        pose += [rng.uniform(-0.1, 0.1) for _ in range(3)] if ptype == "frame" else []
    pose = [float(v) for v in _r(pose)]
    rot = _rotation(space, pose) if ptype == "frame" else np.eye(dim)
    params, base, plat, legs, home = [], [], [], [], []
    for k in range(m):
        ang = 2 * math.pi * (k + rng.uniform(-0.25, 0.25)) / m
        radial = np.array([math.cos(ang), math.sin(ang)] + ([0.0] if dim == 3 else []))
        a = _r(rb * radial + (np.array([0, 0, rng.uniform(-0.02, 0.02)]) if dim == 3 else 0))
        if ptype == "frame":
            pang = ang + rng.uniform(-0.4, 0.4)
            b = _r(rp * np.array([math.cos(pang), math.sin(pang)] + ([0.0] if dim == 3 else [])))
            plat.append(f"  B{k + 1}: {_vec(b)}")
        else:
            b = np.zeros(dim)
        end = np.array(pose[:dim]) + rot @ b
        kind = rng.choice(["prismatic", "crank", "slider"])
        joints, actuated = JOINTS[space, kind]
        base.append(f"  A{k + 1}: {_vec(a)}")
        name = f"theta{k + 1}"
        at = "P" if ptype == "point" else f"B{k + 1}"
        fields = (f"name: leg{k + 1}, base: A{k + 1}, platform: {at}, "
                  f"joints: {joints}, actuated: {actuated}, actuator: {name}")
        if kind == "prismatic":
            params.append(f"  L{k + 1}: {{nominal: 0.0, unit: m}}")
            t = float(np.linalg.norm(end - a))
            fields += f", offset: L{k + 1}, stroke: [{t - 0.3:.6f}, {t + 0.3:.6f}]"
        elif kind == "crank":
            q = round(rng.uniform(0.2, 1.2), 9)
            r = rng.uniform(0.1, 0.2)
            if dim == 2:
                c = _r(r * radial)
                centre, cp, nc = a, c, np.array([-c[1], c[0]])
                axis = ""
            else:
                n = _r([-radial[1], radial[0], 0.0])  # tangent of the base circle
                n = n / np.linalg.norm(n)  # as the loader normalises it
                c = _r(r * radial)
                along = float(n @ c)  # the crank's part along the axis moves the circle
                centre, cp = a + along * n, c - along * n
                nc = np.cross(n, cp)
                axis = f", axis: {_vec(n)}"
            elbow = centre + math.cos(q) * cp + math.sin(q) * nc
            params.append(f"  d{k + 1}: {{nominal: {float(np.linalg.norm(end - elbow))!r}, "
                          "unit: m}")
            fields += (f", offset: 0, crank: {_vec(c)}{axis}, length: d{k + 1}, "
                       f"stroke: [{q - 1.5:.6f}, {q + 1.5:.6f}]")
            t = q
        else:
            u = _r([0.0, 0.0, 1.0] if dim == 3 else [-radial[1], radial[0]])
            u = u / np.linalg.norm(u)
            q = round(rng.uniform(0.0, 0.1), 9)
            elbow = a + q * u
            params.append(f"  d{k + 1}: {{nominal: {float(np.linalg.norm(end - elbow))!r}, "
                          "unit: m}")
            fields += (f", offset: 0, direction: {_vec(u)}, length: d{k + 1}, "
                       f"stroke: [{q - 0.3:.6f}, {q + 0.3:.6f}]")
            t = q
        home.append(t)
        legs.append(f"  - {{{fields}}}")
    lines = ["mrpgen: 1", f"name: geo{index}", f"title: random geometry {index}",
             f"space: {space}", f"dof: {dof}"]
    if ptype == "point":
        lines.append("platform_type: point")
    lines += ["", "parameters:", *params, "", "base:", *base, "", "platform:"]
    lines += plat if ptype == "frame" else [f"  P: {_vec(np.zeros(dim))}"]
    lines += ["", "legs:", *legs, "", "home:", f"  pose: {_vec(pose)}",
              "  theta: {" + ", ".join(f"theta{k + 1}: {t!r}" for k, t in enumerate(home))
              + "}", ""]
    return GeometryCase(f"geometry-{index:03d}-{space}-{ptype}-{m}legs", "\n".join(lines),
                        space, ptype, tuple(pose), tuple(home))


def geometry_cases(n: int, seed: int) -> list[GeometryCase]:
    return [random_geometry(random.Random(f"geometry-{seed}-{i}"), i) for i in range(n)]
