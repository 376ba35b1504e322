"""Symbolic closure model of a distance-leg RA-PKM, derived on a straight-line program.

For a leg k with base point A_k, platform point b_k and actuated length offset_k + theta_k:
    g_k(x, theta; pi) = |p + R(x) b_k - A_k|^2 - (offset_k + theta_k)^2 = 0.
Rows r_k = dg_k/dx form the pose Jacobian. The indicator of a delta-subset S of legs is
F_S = det[r_k, k in S] (docs/method.md §3): theta_dot_i = (l_j / l_i) F_{l+i} / F_{l+j}.
Determinants are Laplace expansions on shared minors (every minor of the first columns computed
once for all subsets), gradients are reverse-mode on that program.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from itertools import combinations

import numpy as np
import sympy as sp

from .. import expr as ex
from ..description import RobotDescription
from ..errors import MrpgenError
from .schemes import Scheme, enumerate_schemes, scheme_label, subsets
from .slp import Program


@dataclass
class SymbolicModel:
    robot: RobotDescription
    x: list[sp.Symbol]
    theta: list[sp.Symbol]
    params: list[sp.Symbol]
    g: list[sp.Expr]
    jac_x: list[list[sp.Expr]]  # entries of dg/dx as program symbols
    jac_theta: list[list[sp.Expr]]
    jac_p: list[list[sp.Expr]]
    ik: list[sp.Expr]
    program: Program
    subsets: list[tuple[int, ...]]
    schemes: list[Scheme]
    indicators: list[sp.Expr]  # program symbols, one per subset
    #: per subset: (dF/dx, dF/dp) as program expressions
    indicator_gradients: list[tuple[list[sp.Expr], list[sp.Expr]]]
    timings: dict[str, float] = field(default_factory=dict)


def rotation(space: str, x: list[sp.Symbol]) -> sp.Matrix:
    """Platform orientation: planar R(phi); spatial Rz(yaw) Ry(pitch) Rx(roll)."""
    if space == "planar":
        c, s = sp.cos(x[2]), sp.sin(x[2])
        return sp.Matrix([[c, -s], [s, c]])
    r, p, y = x[3:6]
    rx = sp.Matrix([[1, 0, 0], [0, sp.cos(r), -sp.sin(r)], [0, sp.sin(r), sp.cos(r)]])
    ry = sp.Matrix([[sp.cos(p), 0, sp.sin(p)], [0, 1, 0], [-sp.sin(p), 0, sp.cos(p)]])
    rz = sp.Matrix([[sp.cos(y), -sp.sin(y), 0], [sp.sin(y), sp.cos(y), 0], [0, 0, 1]])
    return rz * ry * rx


def derive(robot: RobotDescription, check_samples: int = 20) -> SymbolicModel:
    """Derive the symbolic model of ``robot``; raises MrpgenError on architectural singularity."""
    t0 = time.perf_counter()
    n, m, delta = len(robot.pose_names), robot.m, robot.dof
    # generated code reads in the robot's vocabulary: x_phi, th_theta2, p_LH (validated
    # identifiers; the prefixes keep them apart from the program's own names)
    x = [sp.Symbol(f"x_{name}", real=True) for name in robot.pose_names]
    theta = [sp.Symbol(f"th_{name}", real=True) for name in robot.actuator_names]
    params = [sp.Symbol(f"p_{name}", real=True) for name in robot.parameter_names]
    by_name = dict(zip(robot.parameter_names, params))
    d = robot.dim
    rot = rotation(robot.space, x)

    prog = Program()
    # rotation entries once, shared by every leg
    rot = rot.applyfunc(lambda e: prog.assign(e, None) if not e.is_Atom else e)
    g, jac_x, jac_p, ik = [], [], [], []
    for k, leg in enumerate(robot.legs):
        a = [ex.to_sympy(c, by_name) for c in robot.base_points[leg.base]]
        b = [ex.to_sympy(c, by_name) for c in robot.platform_points[leg.platform]]
        vec = [x[i] + sum(rot[i, j] * b[j] for j in range(d)) - a[i] for i in range(d)]
        vec = [prog.assign(v, f"d{k}_{i}") for i, v in enumerate(vec)]
        length = ex.to_sympy(leg.offset, by_name) + theta[k]
        g.append(sum(v * v for v in vec) - length**2)
        ik.append(sp.sqrt(sum(v * v for v in vec)) - ex.to_sympy(leg.offset, by_name))
    # Jacobians: differentiate the small per-leg expressions through the program
    cache: dict = {}
    for k in range(m):
        row_x = prog.gradient(g[k], x, cache, name=f"jx{k}_")
        jac_x.append([prog.assign(e, f"r{k}_{j}") for j, e in enumerate(row_x)])
        jac_p.append(prog.gradient(g[k], params, cache, name=f"jp{k}_"))
    jac_theta = [[sp.diff(g[k], theta[i]) for i in range(m)] for k in range(m)]
    t1 = time.perf_counter()

    subs = subsets(m, delta)
    minors: dict[tuple[int, ...], sp.Expr] = {}
    for size in range(1, delta + 1):
        needed = {c for s in subs for c in combinations(s, size)}
        for rows in sorted(needed):
            col = size - 1
            if size == 1:
                minors[rows] = jac_x[rows[0]][0]
                continue
            terms = [(-1) ** (t + col) * jac_x[r][col] * minors[rows[:t] + rows[t + 1:]]
                     for t, r in enumerate(rows)]
            minors[rows] = prog.assign(sp.Add(*terms), "M" + "_".join(map(str, rows)))
    indicators = [minors[s] for s in subs]
    grads = []
    for si in range(len(subs)):
        dfx = prog.gradient(indicators[si], x + params, cache, name=f"g{si}_")
        grads.append((dfx[:n], dfx[n:]))
    t2 = time.perf_counter()

    model = SymbolicModel(robot, x, theta, params, g, jac_x, jac_theta,
                          jac_p, ik, prog, subs, enumerate_schemes(m, delta), indicators, grads)
    model.timings = {"closure": t1 - t0, "indicators": t2 - t1}
    check_architecture(model, check_samples)
    model.timings["check"] = time.perf_counter() - t2
    return model


def check_architecture(model: SymbolicModel, samples: int, seed: int = 1) -> None:
    """An indicator identically zero on random valid samples is an architectural singularity."""
    robot = model.robot
    rng = np.random.default_rng(seed)
    entries = inline(model.program, [e for row in model.jac_x for e in row])
    f = sp.lambdify([model.x, model.params], entries, modules="math")
    home = np.array(robot.home_pose)
    p0 = robot.nominal_vector()
    n = len(model.x)
    scale = np.array([0.02] * robot.dim + [0.1] * (n - robot.dim))
    worst = np.zeros(len(model.subsets))
    for _ in range(samples):
        xs = home + scale * rng.uniform(-1, 1, n)
        ps = p0 + 1e-3 * rng.uniform(-1, 1, len(p0))
        jac = np.array(f(xs, ps)).reshape(robot.m, n)
        for si, s in enumerate(model.subsets):
            sub = jac[list(s)]
            scale_rows = np.prod(np.linalg.norm(sub, axis=1))
            worst[si] = max(worst[si], abs(np.linalg.det(sub)) / max(scale_rows, 1e-300))
    names = robot.actuator_names
    for sc in model.schemes:
        for i, si in zip(sc.passive, sc.indicators):
            if worst[si] < 1e-12:
                raise MrpgenError(f"{robot.path}: architectural singularity: the indicator of "
                                  f"scheme {sc.index} ({scheme_label(sc, names)}) for "
                                  f"{names[i]} is identically zero on {samples} samples")


def inline(prog: Program, exprs: list[sp.Expr]) -> list[sp.Expr]:
    """Substitute program symbols back (small expressions only, e.g. for numeric checks)."""
    needed = set().union(*(e.free_symbols for e in exprs))
    last = max((i for i, (sym, _) in enumerate(prog.statements) if sym in needed), default=-1)
    values: dict = {}
    for sym, rhs in prog.statements[: last + 1]:
        values[sym] = rhs.xreplace(values)
    return [e.xreplace(values) for e in exprs]
