"""Symbolic closure model of a distance-leg RA-PKM, derived on a straight-line program.

Every leg kind reduces to one distance equation between the platform point B_k(x) = p + R(x) b_k
and a point E_k(theta_k) moved by the actuator (docs/robot-format.md §5):
    prismatic: E = A, d = offset + theta;  crank: E = A + Rot(axis, offset + theta) c, d = length;
    slider: E = A + (offset + theta) u, d = length;
    g_k(x, theta; pi) = -branch_k (|B_k(x) - E_k(theta_k)|^2 - d_k(theta_k)^2) = 0,
oriented so that dg_k/dtheta_k < 0 on the home assembly branch (prismatic: branch = -1, the
plain |B - A|^2 - (offset + theta)^2). Rows r_k = dg_k/dx form the pose Jacobian. The indicator
of a delta-subset S of legs is F_S = det[r_k, k in S] (docs/method.md §3), with each r_k taken at
the reading the pose implies (E_k from the inverse kinematics of x), so F_S is a function of the
pose alone: theta_dot_i = (g_j,theta / g_i,theta) F_{l+i} / F_{l+j}. For a spatial platform the
indicator rows are in twist coordinates, r_k = dg_k/d(v, omega) (twist_row): the Euler-angle
rows dg_k/dx equal them times the Euler-rate map, whose determinant cos(pitch) would add a
spurious zero to every indicator at pitch = +-pi/2.
Determinants are Laplace expansions on shared minors (every minor of the first columns computed
once for all subsets). Their gradients: up to PER_SUBSET_GRADIENTS subsets, reverse mode on the
whole program, one kernel per subset; beyond, nothing per subset: dF_S = sum_kb C_kb d r_kb with
C the cofactor matrix of R_S, from kernels shared by all subsets (GradientGlue).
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
class GradientGlue:
    """Any subset's full gradient from three kernels shared by all subsets (nothing per subset):
    dF_S = sum_kb C_kb d r_kb with C the cofactors of the subset's rows R_S.

    * the indicators kernel also writes every leg's rows R, the minors of the first columns
      (``minors``, the values the Laplace expansions computed) and the ``tape``: the forward
      values the rows' reverse pass reads;
    * cofactors of a generic n x n matrix A from its first-column minors (``minor_inputs``:
      the subset's minors, gathered through ``subset_minors``): the reverse pass of its Laplace
      expansion only, division-free, so exact where R_S is singular (at the MRP);
    * the rows' vector-Jacobian product sum_kb W_kb d r_kb / d(x, params) from R and the tape:
      the reverse pass only.
    """

    subset_rows: list[tuple[int, ...]]  # per subset: its rows of R (legs, then passive rows)
    minors: list[sp.Expr]  # every minor of size 2..delta-1 any subset uses (indicator outputs)
    subset_minors: list[list[int]]  # per subset: the index in ``minors`` of each minor_inputs
    cofactor_inputs: list[list[sp.Symbol]]  # A_ij
    minor_inputs: list[sp.Symbol]  # generic minors, rows T of A, |T| = 2..delta-1
    determinant: sp.Expr
    cofactors: list[list[sp.Expr]]
    weights: list[list[sp.Symbol]]  # W_kb, m x n
    tape: list[sp.Symbol]  # forward program values the reverse pass reads (but R's entries)
    vjp: tuple[list[sp.Expr], list[sp.Expr]]  # sum W dR/dx, sum W dR/dparams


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
    indicator_rows: list[list[sp.Expr]]  # r_k at the reading the pose implies (F's rows)
    #: per subset (dF/dx, dF/dparams) by reverse mode on the whole program, for robots with at
    #: most PER_SUBSET_GRADIENTS subsets (small kernels, fastest); else empty and ``glue`` is set
    indicator_gradients: list[tuple[list[sp.Expr], list[sp.Expr]]] = field(default_factory=list)
    glue: GradientGlue | None = None
    timings: dict[str, float] = field(default_factory=dict)
    #: chain robots (model/chain.py): the rows' adjugate-weighted VJP; indicators numeric
    chain: object | None = None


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


class MovingLeg:
    """The anchor E(q) and distance d of a crank or slider leg, and the closed-form inverse
    kinematics: the anchor the platform point B implies on the leg's home branch, and its
    reading. Crank: E = A + c_par + cos q c_perp + sin q (n x c_perp); B fixes cos q and sin q
    by a circle intersection (no trigonometric inverse but one atan2 for the reading)."""

    def __init__(self, prog: Program, space: str, leg, k: int, a, end, offset, by_name):
        self.prog, self.leg, self.k, self.a, self.end, self.offset = prog, leg, k, a, end, offset
        self.d = len(a)
        self.length = ex.to_sympy(leg.length, by_name)
        if leg.kind == "slider":
            u = [ex.to_sympy(c, by_name) for c in leg.direction]
            norm = sp.sqrt(sum(c * c for c in u))
            self.u = [prog.assign(c / norm, f"u{k}_{i}") for i, c in enumerate(u)]
            return
        c = [ex.to_sympy(v, by_name) for v in leg.crank]
        if space == "planar":
            self.base = list(a)
            self.c, self.nc = c, [-c[1], c[0]]
            return
        axis = [ex.to_sympy(v, by_name) for v in leg.axis]
        norm = sp.sqrt(sum(v * v for v in axis))
        n = [prog.assign(v / norm, f"n{k}_{i}") for i, v in enumerate(axis)]
        along = prog.assign(sum(n[i] * c[i] for i in range(3)), f"cn{k}")
        self.base = [a[i] + along * n[i] for i in range(3)]
        self.c = [prog.assign(c[i] - along * n[i], f"cp{k}_{i}") for i in range(3)]
        self.nc = [n[1] * self.c[2] - n[2] * self.c[1], n[2] * self.c[0] - n[0] * self.c[2],
                   n[0] * self.c[1] - n[1] * self.c[0]]

    def anchor(self, q) -> list:
        if self.leg.kind == "slider":
            return [self.a[i] + q * self.u[i] for i in range(self.d)]
        cq, sq = sp.cos(q), sp.sin(q)
        return [self.base[i] + cq * self.c[i] + sq * self.nc[i] for i in range(self.d)]

    def _solve(self):
        if not hasattr(self, "_solution"):
            self._solution = self._intersect()
        return self._solution

    def _intersect(self):
        p, k, d, sign = self.prog, self.k, self.d, self.leg.branch
        if self.leg.kind == "slider":
            # names apart from twist_row's w<k>_<i> and the program's default s<n>
            w = [p.assign(self.end[i] - self.a[i], f"ws{k}_{i}") for i in range(d)]
            t = p.assign(sum(w[i] * self.u[i] for i in range(d)), f"t{k}")
            ww = sum(v * v for v in w)
            return p.assign(t + sign * sp.sqrt(self.length ** 2 - ww + t * t), f"sl{k}")
        # names apart from twist_row's w<k>_<i> (a spatial frame: the same leg's indicator row)
        w = [p.assign(self.end[i] - self.base[i], f"wc{k}_{i}") for i in range(d)]
        al = p.assign(sum(w[i] * self.c[i] for i in range(d)), f"al{k}")
        be = p.assign(sum(w[i] * self.nc[i] for i in range(d)), f"be{k}")
        kk = p.assign((sum(v * v for v in w) + sum(v * v for v in self.c)
                       - self.length ** 2) / 2, f"K{k}")
        rr = p.assign(al * al + be * be, f"rr{k}")
        root = p.assign(sp.sqrt(rr - kk * kk), f"rt{k}")
        # psi - atan2(be, al) = branch * acos(K / rho): sin(psi - phi) has the branch's sign
        cos_q = p.assign((al * kk - sign * be * root) / rr, f"cs{k}")
        sin_q = p.assign((be * kk + sign * al * root) / rr, f"sn{k}")
        return cos_q, sin_q

    def implied(self) -> list:
        """The anchor E the platform point B implies on the home branch."""
        if self.leg.kind == "slider":
            s = self._solve()
            return [self.a[i] + s * self.u[i] for i in range(self.d)]
        cq, sq = self._solve()
        return [self.base[i] + cq * self.c[i] + sq * self.nc[i] for i in range(self.d)]

    def reading(self, centre: float) -> sp.Expr:
        """The actuator reading at the implied anchor (crank: in (centre - pi, centre + pi])."""
        if self.leg.kind == "slider":
            return self._solve() - self.offset
        cq, sq = self._solve()
        ref = self.offset + sp.Float(centre)
        cr, sr = sp.cos(ref), sp.sin(ref)
        return sp.Float(centre) + sp.atan2(sq * cr - cq * sr, cq * cr + sq * sr)


#: robots with at most this many subsets get one straight-line gradient kernel per subset (the
#: fastest for small robots: no glue, no tape); beyond, the shared kernels of GradientGlue
PER_SUBSET_GRADIENTS = 4


def twist_row(prog: Program, k: int, w: list, arm: list) -> list:
    """The row of a spatial leg in twist coordinates: dg = w . dB with dB = v + omega x (R b),
    so dg = [w, (R b) x w] . (v, omega) (v the platform origin's velocity, omega the angular
    velocity, both in the base frame). Unlike dg/d(roll, pitch, yaw) it has no factor that
    vanishes at pitch = +-pi/2: indicators from these rows have no spurious zeros there."""
    w = [prog.assign(e, f"w{k}_{i}") for i, e in enumerate(w)]
    cross = [arm[1] * w[2] - arm[2] * w[1], arm[2] * w[0] - arm[0] * w[2],
             arm[0] * w[1] - arm[1] * w[0]]
    return w + [prog.assign(e, f"q{k}_{3 + i}") for i, e in enumerate(cross)]


def derive(robot: RobotDescription, check_samples: int = 20) -> SymbolicModel:
    """Derive the symbolic model of ``robot``; raises MrpgenError on architectural singularity."""
    if robot.chains:  # general serial chains: configuration z, numeric indicators
        from .chain import derive_chain

        return derive_chain(robot, check_samples)
    t0 = time.perf_counter()
    n, m, delta = len(robot.pose_names), robot.m, robot.dof
    # generated code reads in the robot's vocabulary: x_phi, th_theta2, p_LH (validated
    # identifiers; the prefixes keep them apart from the program's own names)
    x = [sp.Symbol(f"x_{name}", real=True) for name in robot.pose_names]
    theta = [sp.Symbol(f"th_{name}", real=True) for name in robot.actuator_names]
    params = [sp.Symbol(f"p_{name}", real=True) for name in robot.parameter_names]
    by_name = dict(zip(robot.parameter_names, params))
    d = robot.dim
    rot = (sp.eye(d) if robot.platform_type == "point" else rotation(robot.space, x))

    prog = Program()
    # sines and cosines of the angles once, as statements: their derivatives (-sin, cos) are
    # then program values too (Program.assign records them), which a tape can carry
    angles = x[robot.dim:] if robot.platform_type == "frame" else []
    trig = {f(a): prog.assign(f(a), f"{f.__name__}_{a}") for a in angles for f in (sp.cos, sp.sin)}
    rot = rot.xreplace(trig)
    # rotation entries once, shared by every leg
    rot = rot.applyfunc(lambda e: prog.assign(e, None) if not e.is_Atom else e)
    g, jac_x, jac_p, jac_theta, ik, rows = [], [], [], [], [], []
    cache: dict = {}
    twist = robot.space == "spatial" and robot.platform_type == "frame"
    for k, leg in enumerate(robot.legs):
        a = [ex.to_sympy(c, by_name) for c in robot.base_points[leg.base]]
        b = [ex.to_sympy(c, by_name) for c in robot.platform_points[leg.platform]]
        offset = ex.to_sympy(leg.offset, by_name)
        # R b once per leg: the reverse passes gather its adjoint before the rotation's
        arm = [prog.assign(sum(rot[i, j] * b[j] for j in range(d)), f"arm{k}_{i}")
               for i in range(d)]
        end = [x[i] + arm[i] for i in range(d)]
        if leg.kind == "prismatic":
            vec = [prog.assign(end[i] - a[i], f"d{k}_{i}") for i in range(d)]
            g.append(sum(v * v for v in vec) - (offset + theta[k]) ** 2)
            ik.append(sp.sqrt(sum(v * v for v in vec)) - offset)
            if twist:
                rows.append((k, twist_row(prog, k, [2 * v for v in vec], arm)))
            continue
        moving = MovingLeg(prog, robot.space, leg, k, a, end, offset, by_name)
        vec = [prog.assign(end[i] - e, f"d{k}_{i}")
               for i, e in enumerate(moving.anchor(offset + theta[k]))]
        g.append(-leg.branch * (sum(v * v for v in vec) - moving.length ** 2))
        ik.append(moving.reading(leg.centre))
        # the indicator row: dg/dx at the anchor the pose implies (E from the pose, held fixed)
        held = [prog.assign(end[i] - e, f"h{k}_{i}") for i, e in enumerate(moving.implied())]
        if twist:
            rows.append((k, twist_row(prog, k, [-2 * leg.branch * h for h in held], arm)))
            continue
        dend = [prog.gradient(end[i], x, cache, name=f"jb{k}{i}_") for i in range(d)]
        rows.append((k, [prog.assign(-2 * leg.branch * sum(held[i] * dend[i][j]
                                                             for i in range(d)), f"q{k}_{j}")
                         for j in range(n)]))
    # passive constraint rows h_j (lower mobility): rows m .. m + c - 1 of g, no actuator
    for j, con in enumerate(robot.constraints):
        g.append(passive_row(prog, robot, con, m + j, x, rot, by_name, rows, cache))
    # Jacobians: differentiate the small per-leg expressions through the program
    for k in range(len(g)):
        row_x = prog.gradient(g[k], x, cache, name=f"jx{k}_")
        jac_x.append([prog.assign(e, f"r{k}_{j}") for j, e in enumerate(row_x)])
        jac_p.append(prog.gradient(g[k], params, cache, name=f"jp{k}_"))
        if k >= m:
            continue
        # leg k reads only its own actuator: dg/dtheta is diagonal
        jt = prog.gradient(g[k], [theta[k]], cache, name=f"jt{k}_")[0]
        jac_theta.append([jt if i == k else sp.Integer(0) for i in range(m)])
    ind_rows = [list(row) for row in jac_x]
    for k, row in rows:
        ind_rows[k] = row
    t1 = time.perf_counter()

    subs = subsets(m, delta)
    # every indicator is det[R_S; H_x]: the subset's rows, then every passive constraint row
    passive = tuple(range(m, len(g)))
    full = [s + passive for s in subs]
    minors: dict[tuple[int, ...], sp.Expr] = {}
    for size in range(1, n + 1):
        needed = {c for s in full for c in combinations(s, size)}
        for rows in sorted(needed):
            col = size - 1
            if size == 1:
                minors[rows] = ind_rows[rows[0]][0]
                continue
            terms = [(-1) ** (t + col) * ind_rows[r][col] * minors[rows[:t] + rows[t + 1:]]
                     for t, r in enumerate(rows)]
            minors[rows] = prog.assign(sp.Add(*terms), "M" + "_".join(map(str, rows)))
    indicators = [minors[s] for s in full]
    grads, glue = [], None
    if len(subs) <= PER_SUBSET_GRADIENTS:
        for si in range(len(subs)):
            dfx = prog.gradient(indicators[si], x + params, cache, name=f"g{si}_")
            grads.append((dfx[:n], dfx[n:]))
    else:
        glue = gradient_glue(prog, ind_rows, x + params, full, minors, n, cache)
    t2 = time.perf_counter()

    model = SymbolicModel(robot, x, theta, params, g, jac_x, jac_theta, jac_p, ik, prog, subs,
                          enumerate_schemes(m, delta), indicators, ind_rows, grads, glue)
    model.timings = {"closure": t1 - t0, "indicators": t2 - t1}
    check_architecture(model, check_samples)
    model.timings["check"] = time.perf_counter() - t2
    return model


def gradient_glue(prog: Program, rows: list[list[sp.Expr]], wrt: list[sp.Symbol],
                  subs: list[tuple[int, ...]], minors: dict, delta: int, cache: dict
                  ) -> GradientGlue:
    """The shared gradient kernels' expressions (GradientGlue), appended to ``prog``."""
    m, n = len(rows), len(rows[0])
    forward = len(prog.statements)
    weights = [[sp.Symbol(f"rw{k}_{b}", real=True) for b in range(n)] for k in range(m)]
    seed = prog.assign(sp.Add(*[w * r for wk, rk in zip(weights, rows)
                                for w, r in zip(wk, rk) if r != 0]), "vjp")
    grad = prog.gradient(seed, wrt, cache, name="v")
    read = set().union(*(e.free_symbols for _, e in prog.statements[forward + 1:]),
                       *(e.free_symbols for e in grad))
    # values that are entries of the rows are read from R, which the glue holds anyway
    entries = {e for row in rows for e in row}
    tape = [sym for sym, _ in prog.statements[:forward] if sym in read and sym not in entries]

    # generic cofactors: forward Laplace statements (never evaluated: their values are inputs)
    a = [[sp.Symbol(f"A{i}_{j}", real=True) for j in range(delta)] for i in range(delta)]
    gen: dict[tuple[int, ...], sp.Expr] = {}
    for k in range(1, delta + 1):
        for t_rows in combinations(range(delta), k):
            if k == 1:
                gen[t_rows] = a[t_rows[0]][0]
                continue
            terms = [(-1) ** (t + k - 1) * a[r][k - 1] * gen[t_rows[:t] + t_rows[t + 1:]]
                     for t, r in enumerate(t_rows)]
            gen[t_rows] = prog.assign(sp.Add(*terms), "K" + "_".join(map(str, t_rows)))
    det = gen[tuple(range(delta))]
    cof = prog.gradient(det, [e for row in a for e in row], {}, name="kc")
    inner = [t for t in gen if 2 <= len(t) < delta]
    used = sorted({tuple(s[i] for i in t) for s in subs for t in inner})
    index = {t: i for i, t in enumerate(used)}
    return GradientGlue(
        subset_rows=[tuple(sub) for sub in subs], minors=[minors[t] for t in used],
        subset_minors=[[index[tuple(s[i] for i in t)] for t in inner] for s in subs],
        cofactor_inputs=a, minor_inputs=[gen[t] for t in inner], determinant=det,
        cofactors=[cof[i * delta:(i + 1) * delta] for i in range(delta)],
        weights=weights, tape=tape, vjp=(grad[:n], grad[n:]))


def passive_row(prog: Program, robot: RobotDescription, con, k: int, x, rot, by_name, rows,
                cache) -> sp.Expr:
    """h of one passive constraint (row k of g): plane (B - A) . n with n = axis / |axis|, or
    distance |B - A|^2 - length^2; appends its indicator row (twist coordinates for a spatial
    frame, dh/dx otherwise) to ``rows``."""
    d = robot.dim
    a = [ex.to_sympy(c, by_name) for c in robot.base_points[con.base]]
    b = [ex.to_sympy(c, by_name) for c in robot.platform_points[con.platform]]
    arm = [sum(rot[i, j] * b[j] for j in range(d)) for i in range(d)]
    vec = [prog.assign(x[i] + arm[i] - a[i], f"d{k}_{i}") for i in range(d)]
    if con.kind == "plane":
        axis = [ex.to_sympy(v, by_name) for v in con.axis]
        norm = sp.sqrt(sum(v * v for v in axis))
        w = [prog.assign(v / norm, f"n{k}_{i}") for i, v in enumerate(axis)]
        h = sum(vec[i] * w[i] for i in range(d))
    else:
        w = [2 * v for v in vec]
        h = sum(v * v for v in vec) - ex.to_sympy(con.length, by_name) ** 2
    if robot.space == "spatial" and robot.platform_type == "frame":
        rows.append((k, twist_row(prog, k, w, arm)))
    else:
        rows.append((k, [prog.assign(e, f"q{k}_{j}")
                         for j, e in enumerate(prog.gradient(h, x, cache, name=f"jh{k}_"))]))
    return h


#: check_architecture draws at most this many samples per sample it needs: a draw where a leg
#: cannot close (a crank out of reach: math domain error) is no valid sample and is skipped
ARCHITECTURE_DRAWS = 20


def check_architecture(model: SymbolicModel, samples: int, seed: int = 1) -> None:
    """An indicator identically zero on random valid samples is an architectural singularity.
    Samples are drawn near home (0.02 in position, 0.1 in the other coordinates, parameters
    1e-3 off); those where some leg cannot close are skipped, at most ARCHITECTURE_DRAWS
    draws per sample."""
    robot = model.robot
    rng = np.random.default_rng(seed)
    entries = inline(model.program, [e for row in model.indicator_rows for e in row])
    f = sp.lambdify([model.x, model.params], entries, modules="math")
    passive = list(range(robot.m, robot.m + robot.npassive))
    home = np.array(robot.home_pose)
    p0 = robot.nominal_vector()
    n = len(model.x)
    scale = np.array([0.02] * robot.dim + [0.1] * (n - robot.dim))
    worst = np.zeros(len(model.subsets))
    valid = 0
    for _ in range(ARCHITECTURE_DRAWS * samples):
        if valid == samples:
            break
        xs = home + scale * rng.uniform(-1, 1, n)
        ps = p0 + 1e-3 * rng.uniform(-1, 1, len(p0))
        try:
            jac = np.array(f(xs, ps), dtype=float).reshape(robot.m + robot.npassive, n)
        except (ValueError, ZeroDivisionError, OverflowError):
            continue  # a leg out of reach at this sample
        if not np.all(np.isfinite(jac)):
            continue
        valid += 1
        for si, s in enumerate(model.subsets):
            sub = jac[list(s) + passive]
            scale_rows = np.prod(np.linalg.norm(sub, axis=1))
            worst[si] = max(worst[si], abs(np.linalg.det(sub)) / max(scale_rows, 1e-300))
    if samples and not valid:
        raise MrpgenError(f"{robot.path}: home: no leg configuration closes near the home pose "
                          f"(every one of {ARCHITECTURE_DRAWS * samples} samples within 0.02 "
                          "of it leaves some leg's reach)")
    names = robot.actuator_names
    for sc in model.schemes:
        for i, si in zip(sc.passive, sc.indicators):
            if worst[si] < 1e-12:
                raise MrpgenError(f"{robot.path}: architectural singularity: the indicator of "
                                  f"scheme {sc.index} ({scheme_label(sc, names)}) for "
                                  f"{names[i]} is identically zero on {valid} samples")


def inline(prog: Program, exprs: list[sp.Expr]) -> list[sp.Expr]:
    """Substitute program symbols back (small expressions only, e.g. for numeric checks)."""
    needed = set().union(*(e.free_symbols for e in exprs))
    last = max((i for i, (sym, _) in enumerate(prog.statements) if sym in needed), default=-1)
    values: dict = {}
    for sym, rhs in prog.statements[: last + 1]:
        values[sym] = rhs.xreplace(values)
    return [e.xreplace(values) for e in exprs]
