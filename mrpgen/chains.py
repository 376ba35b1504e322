"""General serial-chain legs: joints from a base point to a platform point, passive kept.

A chain leg is a list of revolute (R) and prismatic (P) joints; U and S joints are two and three
revolutes, and a spherical joint at the platform is the point closure itself. Its end meets the
platform at a point (``closure: point``: dim equations) or in a full frame (``frame``: 3 planar,
6 spatial). Unlike the distance legs (``description.DISTANCE_CHAINS``) nothing is eliminated:
the robot's configuration is z = (platform pose, every joint coordinate of every chain) and its
closure Phi(z; pi) = 0 is stacked from the chains (docs/robot-format.md §6).

The kinematics here is written once over a small ``Ops`` interface, so the same formulas serve
the loader's numeric checks (floats) and the symbolic model (sympy expressions); the Pinocchio
reference builds its own joint models and shares nothing with it.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from . import expr as ex

MAX_CHAIN_JOINTS = 12
ASSEMBLY_ITERATIONS = 60


@dataclass(frozen=True)
class ChainJoint:
    name: str
    type: str  # "R" or "P"
    axis: tuple[ex.Expr, ...]  # in the joint frame (planar R: () for the z axis)
    origin: tuple[ex.Expr, ...]  # translation from the previous frame, in that frame
    rotation: tuple[ex.Expr, ...]  # origin rotation: spatial (roll, pitch, yaw), planar (angle,)
    home: float | None = None  # the assembly's starting value at the home pose


@dataclass(frozen=True)
class Chain:
    """One chain leg (actuated or passive). ``actuated``: index of the actuated joint or None;
    its coordinate is offset + reading (the Leg of the same name holds offset and stroke)."""
    leg: str
    base: str
    platform: str
    joints: tuple[ChainJoint, ...]
    tip: tuple[ex.Expr, ...]  # the end point in the last joint frame
    tip_rotation: tuple[ex.Expr, ...]  # the end frame in the last joint frame (frame closure)
    closure: str  # "point" or "frame"
    actuated: int | None

    def rows(self, space: str) -> int:
        d = 2 if space == "planar" else 3
        return d + ((1 if d == 2 else 3) if self.closure == "frame" else 0)


@dataclass(frozen=True)
class Ops:
    """The arithmetic the kinematics needs: numbers (math) or sympy."""
    cos: Callable[[Any], Any]
    sin: Callable[[Any], Any]
    sqrt: Callable[[Any], Any]
    value: Callable[[ex.Expr], Any]  # a description expression -> number or sympy


def numeric_ops(env: Mapping[str, float]) -> Ops:
    return Ops(math.cos, math.sin, math.sqrt, lambda e: ex.evaluate(e, env))


def _mat(a, b):
    n, k, m = len(a), len(b), len(b[0])
    return [[sum(a[i][t] * b[t][j] for t in range(k)) for j in range(m)] for i in range(n)]


def _vec(a, v):
    return [sum(a[i][t] * v[t] for t in range(len(v))) for i in range(len(a))]


def rpy_matrix(ops: Ops, r, p, y):
    """Rz(y) Ry(p) Rx(r), the URDF / platform convention."""
    cr, sr, cp, sp_, cy, sy = ops.cos(r), ops.sin(r), ops.cos(p), ops.sin(p), ops.cos(y), ops.sin(y)
    return [[cy * cp, cy * sp_ * sr - sy * cr, cy * sp_ * cr + sy * sr],
            [sy * cp, sy * sp_ * sr + cy * cr, sy * sp_ * cr - cy * sr],
            [-sp_, cp * sr, cp * cr]]


def axis_rotation(ops: Ops, n, q):
    """Rotation by q about the unit axis n (Rodrigues)."""
    c, s = ops.cos(q), ops.sin(q)
    t = 1 - c
    x, y, z = n
    return [[c + t * x * x, t * x * y - s * z, t * x * z + s * y],
            [t * x * y + s * z, c + t * y * y, t * y * z - s * x],
            [t * x * z - s * y, t * y * z + s * x, c + t * z * z]]


def _unit(ops: Ops, v):
    norm = ops.sqrt(sum(c * c for c in v))
    return [c / norm for c in v]


def end_frame(space: str, chain: Chain, base, q, ops: Ops):
    """(position, orientation) of the chain's end: planar orientation an angle, spatial a 3x3
    matrix (nested lists), from the base point ``base`` (axes parallel to the base frame)."""
    if space == "planar":
        ang, pos = 0, list(base)
        for joint, qi in zip(chain.joints, q):
            c, s = ops.cos(ang), ops.sin(ang)
            t = [ops.value(e) for e in joint.origin]
            pos = [pos[0] + c * t[0] - s * t[1], pos[1] + s * t[0] + c * t[1]]
            ang = ang + ops.value(joint.rotation[0])
            if joint.type == "R":
                ang = ang + qi
            else:
                u = _unit(ops, [ops.value(e) for e in joint.axis])
                c, s = ops.cos(ang), ops.sin(ang)
                pos = [pos[0] + qi * (c * u[0] - s * u[1]), pos[1] + qi * (s * u[0] + c * u[1])]
        c, s = ops.cos(ang), ops.sin(ang)
        t = [ops.value(e) for e in chain.tip]
        pos = [pos[0] + c * t[0] - s * t[1], pos[1] + s * t[0] + c * t[1]]
        return pos, ang + ops.value(chain.tip_rotation[0])
    rot, pos = [[1, 0, 0], [0, 1, 0], [0, 0, 1]], list(base)
    for joint, qi in zip(chain.joints, q):
        t = [ops.value(e) for e in joint.origin]
        pos = [p + d for p, d in zip(pos, _vec(rot, t))]
        angles = [ops.value(e) for e in joint.rotation]
        if any(a != 0 for a in angles):
            rot = _mat(rot, rpy_matrix(ops, *angles))
        n = _unit(ops, [ops.value(e) for e in joint.axis])
        if joint.type == "R":
            rot = _mat(rot, axis_rotation(ops, n, qi))
        else:
            pos = [p + d for p, d in zip(pos, _vec(rot, [qi * c for c in n]))]
    pos = [p + d for p, d in zip(pos, _vec(rot, [ops.value(e) for e in chain.tip]))]
    angles = [ops.value(e) for e in chain.tip_rotation]
    if any(a != 0 for a in angles):
        rot = _mat(rot, rpy_matrix(ops, *angles))
    return pos, rot


def closure_residual(space: str, chain: Chain, base, point, platform_rot, q, ops: Ops):
    """Phi of one chain: end position - platform point (base frame), then for a frame closure
    the orientation error vee(R_x^T R_e - R_e^T R_x) / 2 (planar: sin(end angle - phi)), zero
    where the end frame is the platform frame's (and at half turns, far from any assembly).
    ``platform_rot``: phi (planar) or the platform's rotation matrix; ``point``: the platform
    point in the base frame."""
    pos, rot = end_frame(space, chain, base, q, ops)
    res = [p - b for p, b in zip(pos, point)]
    if chain.closure != "frame":
        return res
    if space == "planar":  # vee(R_x^T R_e - R_e^T R_x) / 2 of a turn about z: 2 pi periodic
        return res + [ops.sin(rot - platform_rot)]
    e = _mat([list(r) for r in zip(*platform_rot)], rot)  # R_x^T R_e
    return res + [(e[2][1] - e[1][2]) / 2, (e[0][2] - e[2][0]) / 2, (e[1][0] - e[0][1]) / 2]


# ------------------------------------------------------------------ numeric (loader checks)


def platform_frame(robot, pose, ops: Ops):
    """(position, orientation) of the platform: planar phi, spatial the rotation matrix."""
    d = robot.dim
    pos = list(pose[:d])
    if robot.platform_type == "point":
        return pos, (0 if robot.space == "planar" else [[1, 0, 0], [0, 1, 0], [0, 0, 1]])
    if robot.space == "planar":
        return pos, pose[2]
    return pos, rpy_matrix(ops, *pose[3:6])


def platform_point(robot, pos, rot, b):
    if robot.space == "planar":
        phi = rot
        c, s = math.cos(phi), math.sin(phi)
        return [pos[0] + c * b[0] - s * b[1], pos[1] + s * b[0] + c * b[1]]
    return [p + d for p, d in zip(pos, _vec(rot, b))]


def chain_slices(robot) -> list[slice]:
    """Each chain's joint coordinates within z (after the platform's coordinates)."""
    out, start = [], robot.nplatform
    for chain in robot.chains:
        out.append(slice(start, start + len(chain.joints)))
        start += len(chain.joints)
    return out


def residuals(robot, z, params=None, only: int | None = None) -> np.ndarray:
    """Phi(z; pi) of every chain, stacked (floats); ``only``: that chain's rows alone."""
    ops = numeric_ops(robot.values(params))
    z = [float(v) for v in z]
    pos, rot = platform_frame(robot, z, ops)
    out: list[float] = []
    for k, (chain, sl) in enumerate(zip(robot.chains, chain_slices(robot))):
        if only is not None and k != only:
            continue
        base = [ops.value(e) for e in robot.base_points[chain.base]]
        b = [ops.value(e) for e in robot.platform_points[chain.platform]]
        point = platform_point(robot, pos, rot, b)
        out += closure_residual(robot.space, chain, base, point, rot, z[sl], ops)
    return np.array(out, dtype=float)


def jacobian(robot, z, params=None, h: float = 1e-7) -> np.ndarray:
    """dPhi/dz by central differences (validation only; the model differentiates exactly)."""
    z = np.asarray(z, dtype=float)
    cols = []
    for i in range(len(z)):
        e = np.zeros(len(z))
        e[i] = h * max(1.0, abs(z[i]))
        cols.append((residuals(robot, z + e, params) - residuals(robot, z - e, params))
                    / (2 * e[i]))
    return np.array(cols).T


def assemble_leg(robot, chain: Chain, sl: slice, z: np.ndarray, fixed: dict[int, float]
                 ) -> tuple[np.ndarray, float]:
    """The joint coordinates of one chain closing it at z's platform pose (Gauss-Newton from
    z[sl], with the joints in ``fixed`` held at their values by extra rows). Returns the
    coordinates and the final residual norm."""
    z = np.array(z, dtype=float)
    index = robot.chains.index(chain)

    def res(q):
        y = z.copy()
        y[sl] = q
        r = residuals(robot, y, only=index)
        extra = [q[j] - v for j, v in fixed.items()]
        return np.concatenate([r, extra])

    q = z[sl].copy()
    for _ in range(ASSEMBLY_ITERATIONS):
        r = res(q)
        if not np.all(np.isfinite(r)):
            break
        J = np.empty((len(r), len(q)))
        for j in range(len(q)):
            e = np.zeros(len(q))
            e[j] = 1e-7
            J[:, j] = (res(q + e) - res(q - e)) / 2e-7
        step = np.linalg.lstsq(J, -r, rcond=None)[0]
        if not np.all(np.isfinite(step)):
            break
        big = float(np.max(np.abs(step))) if len(step) else 0.0
        if big > 0.5:  # a bounded step: at most half a radian or half a metre
            step *= 0.5 / big
        q = q + step
        if big < 1e-13:
            break
    r = res(q)
    return q, float(np.linalg.norm(r)) if np.all(np.isfinite(r)) else math.inf


# ------------------------------------------------------------------------------ reading

CHAIN_LEG_KEYS = {"name": True, "base": True, "platform": True, "chain": True, "actuator": False,
                  "offset": False, "stroke": False, "closure": False, "tip": False,
                  "tip_rotation": False}
JOINT_KEYS = {"name": False, "type": True, "axis": False, "origin": False, "rotation": False,
              "actuated": False, "home": False}
CLOSURES = ("point", "frame")


def clashing_coordinate(chains) -> tuple[int, int, str, str] | None:
    """(chain index, joint index, name, what has it already) of the first configuration
    coordinate whose name ``<leg>_<joint>`` is another chain joint's too: leg ``a`` joint
    ``b_q1`` and leg ``a_b`` joint ``q1`` would be one coordinate of the model."""
    seen: dict[str, str] = {}
    for i, c in enumerate(chains):
        for j, joint in enumerate(c.joints):
            full = f"{c.leg}_{joint.name}"
            if full in seen:
                return i, j, full, seen[full]
            seen[full] = f"joint {joint.name!r} of leg {c.leg!r}"
    return None


def read_chain(ld, spec: dict, place: str, name: str, base: str, platform: str, space: str,
               ptype: str, env: Mapping[str, float]) -> Chain:
    """A chain leg's ``chain``, ``closure``, ``tip`` and ``tip_rotation`` (``ld``: the
    description loader, for its typed accessors and one-line errors)."""
    d = 2 if space == "planar" else 3
    nrot = 1 if space == "planar" else 3
    joints_spec = spec["chain"]
    if not isinstance(joints_spec, list) or not joints_spec:
        raise ld.err(f"{place}.chain", "expected a non-empty list of joints "
                     "({type: R|P, axis: [...], origin: [...], ...})")
    if len(joints_spec) > MAX_CHAIN_JOINTS:
        raise ld.err(f"{place}.chain", f"{len(joints_spec)} joints: this version reads at most "
                     f"{MAX_CHAIN_JOINTS} per chain")
    closure = spec.get("closure", "point")
    if not isinstance(closure, str) or closure not in CLOSURES:
        raise ld.err(f"{place}.closure", f"expected 'point' or 'frame', got {closure!r}"
                     if isinstance(closure, str) else "expected 'point' or 'frame'")
    if closure == "frame" and ptype == "point":
        raise ld.err(f"{place}.closure", "a point platform has no frame to close on")
    joints, actuated, seen = [], None, set()
    zero = ex.parse(0, frozenset())
    for j, js in enumerate(joints_spec):
        jp = f"{place}.chain[{j + 1}]"
        js = ld.mapping(js, jp, JOINT_KEYS)
        jtype = js["type"]
        if not isinstance(jtype, str) or jtype not in ("R", "P"):
            raise ld.err(f"{jp}.type", f"expected R (revolute) or P (prismatic), got "
                         f"{jtype!r}" if isinstance(jtype, str) else "expected R or P"
                         " (write a U joint as two R, an S joint as three R)")
        jname = ld.ident(js.get("name", f"q{j + 1}"), f"{jp}.name", "joint name")
        if jname in seen:
            raise ld.err(f"{jp}.name", f"duplicate joint name {jname!r} in leg {name}")
        seen.add(jname)
        full = f"{name}_{jname}"
        if len(full) > 64:
            raise ld.err(f"{jp}.name", f"{full!r} (leg and joint name) is longer than 64 "
                         "characters")
        if space == "planar" and jtype == "R":
            if "axis" in js:
                raise ld.err(f"{jp}.axis", "a planar revolute turns about the z axis (no axis)")
            axis: tuple[ex.Expr, ...] = ()
        else:
            if "axis" not in js:
                raise ld.err(jp, f"missing required field 'axis' (a {space} "
                             f"{'revolute' if jtype == 'R' else 'prismatic'} joint needs it)")
            axis = ld.vector(js["axis"], f"{jp}.axis", d, env)
        origin = (ld.vector_any(js["origin"], f"{jp}.origin", d, env) if "origin" in js
                  else (zero,) * d)
        rot = (ld.vector_any(js["rotation"], f"{jp}.rotation", nrot, env) if "rotation" in js
               else (zero,) * nrot)
        act = js.get("actuated", False)
        if not isinstance(act, bool):
            raise ld.err(f"{jp}.actuated", "expected true or false")
        if act:
            if actuated is not None:
                raise ld.err(f"{jp}.actuated", f"leg {name} already has an actuated joint "
                             f"(joint {actuated + 1}): one actuator per leg")
            actuated = j
        home = ld.number(js["home"], f"{jp}.home") if "home" in js else None
        joints.append(ChainJoint(jname, jtype, axis, origin, rot, home))
    tip = (ld.vector_any(spec["tip"], f"{place}.tip", d, env) if "tip" in spec
           else (zero,) * d)
    if "tip_rotation" in spec and closure != "frame":
        raise ld.err(f"{place}.tip_rotation", "only a frame closure has an end frame")
    tip_rot = (ld.vector_any(spec["tip_rotation"], f"{place}.tip_rotation", nrot, env)
               if "tip_rotation" in spec else (zero,) * nrot)
    for key in ("actuator", "offset", "stroke"):
        if actuated is None and key in spec:
            raise ld.err(f"{place}.{key}", f"leg {name} has no actuated joint (mark one with "
                         "`actuated: true`)")
        if actuated is not None and key in ("actuator", "offset") and key not in spec:
            raise ld.err(place, f"missing required field {key!r} (leg {name} is actuated)")
    return Chain(name, base, platform, tuple(joints), tip, tip_rot, closure, actuated)
