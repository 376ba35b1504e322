"""``mrpgen plan``: choose the MRPs of a calibration experiment (docs/plan.md).

1. Candidates: the design points of :mod:`mrpgen.experiments.design` (every acceptance test:
   strokes, driver away from its own reversal and from singular poses, branch, clearance for a
   sweep at the encoder's dx; readings STROKE_MARGIN inside the strokes; found again from the
   readings alone, as the calibration driver locates its model MRP) of every scheme and
   passive actuator; planar robots: the passive platform point on a grid over the inner 96 %
   of the base's bounding box (the (scheme, passive) pairs shared out over a process pool; the
   result does not depend on its size);
   spatial robots: seeded poses near home (``design.designs_near_home``). Parameters that no
   candidate identifies are held (``base_set``: identify's pivoted QR). Their identification
   rows and noise come from :mod:`mrpgen.identify` (``_from_points``: the generated ``mrp``
   sensitivities; ``locked_sensitivity``: the locked readings' noise moving the model MRP).
2. Noise model: every reading (passive and locked) has standard deviation s = dx / sqrt(12); the
   residual of record r has variance s^2 v_r, v_r = 1 + sum_l (d theta0_i / d theta_l)^2
   (docs/identify.md). The plan weights record r by 1 / v_r (relative), so the calibration is
   the best linear unbiased estimate and its covariance is s^2 (sum_r J_r^T J_r / v_r)^-1.
3. Criterion on the column-scaled Jacobian (columns divided by their norm over the candidate
   set, so the result does not depend on units): ``A`` (default) its trace in parameter units
   (the sum of the parameter variances), ``D`` log det of the covariance, ``E`` its largest
   eigenvalue (the weakest direction).
4. Discrete selection of N distinct candidates: greedy (each step adds the candidate that
   improves the criterion most), then Fedorov exchange (best improving swap, until none).
5. Continuous refinement (``refine``, casadi + IPOPT): the poses of the selected MRPs move,
   each on its own indicator's zero F_S(x) = 0 (the locked readings follow as ik_l(x)), inside
   the strokes less STROKE_MARGIN (as the candidates), with the driver's normalised indicator
   >= its threshold and within a box around the candidate; objective the same criterion,
   built from the exported casadi model (:mod:`mrpgen.codegen.casadi_export`: exact
   derivatives of the MRP sensitivities). Every refined point is designed again by
   ``design.design_point`` (all acceptance tests); a point that fails keeps its candidate, and
   the refinement is kept only if the criterion improves.
"""

from __future__ import annotations

import json
import math
import multiprocessing
import os
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .. import identify as ident
from ..errors import MrpgenError
from ..model.schemes import with_passive
from . import design as D
from .progress import progress

CRITERIA = ("D", "A", "E")
FORMAT = "mrpgen-plan-1"
GRID = 21  # candidate grid of the passive platform point, per axis
GRID_TRIM = 0.02  # the grid spans the base's bounding box less this fraction on every side
PER_PAIR = 6  # spatial candidates per (scheme, passive actuator), at least
SPATIAL_CANDIDATES_PER_MRP = 5  # spatial: at least this many candidates per planned MRP
#: spatial: at most this many candidates designed near home (0.05-0.2 s each): beyond, a
#: seeded share of the (scheme, watched) pairs, round robin (a 10-leg robot has 5040 pairs)
SPATIAL_MAX_CANDIDATES = 2500
RANDOM_DESIGNS = 20  # random feasible designs the plan is compared with
RANDOM_TRIES = 200  # random draws at most (a singular draw is not a feasible design)
SPATIAL_TRIES = 10  # poses near home tried per spatial candidate
REDESIGN_TOL = 1e-4  # a refined point's exact MRP within this of IPOPT's pose (m, rad)
#: every planned reading keeps this from its stroke's ends (m; a crank leg: the same travel of
#: its elbow), so that a plant that differs from the nominal model still reaches the MRP
STROKE_MARGIN = D.MARGIN


@dataclass
class Candidates:
    points: list  # DesignPoint, one per row
    J: np.ndarray  # (n, p) d theta0_i / d pi of the names, unscaled
    v: np.ndarray  # (n,) variance factor 1 + sum_l (d theta0_i / d theta_l)^2
    names: list
    rec: ident.Records


def candidates(robot, pkg, names=None, dx: float = 1e-4, grid: int = GRID,
               min_driver_indicator: float | None = None, seed: int = 0,
               per_pair: int = PER_PAIR, processes: int | None = None) -> Candidates:
    """Accepted design points of every scheme and passive actuator (module docstring, 1):
    planar robots on a grid of the passive platform point, spatial ones (and robots with chain
    legs, whose configurations are not any pose) near home. ``processes`` (default: every
    core) share out the planar pairs; the candidates are the same for any number."""
    if robot.space != "planar" or robot.chains:
        return spatial_candidates(robot, pkg, names, dx, seed, per_pair, min_driver_indicator)
    if min_driver_indicator is None:
        min_driver_indicator = D.MIN_DRIVER_INDICATOR
    cand = planar_grid(robot, grid)
    pairs = _pairs(pkg)
    _PAIR_JOB.update(pkg=pkg, robot=robot, points=cand, dx=dx, eta=min_driver_indicator,
                     strokes=inner_strokes(robot, pkg))
    try:
        n = min(processes or os.cpu_count() or 1, len(pairs))
        if n > 1 and "fork" in multiprocessing.get_all_start_methods():
            with multiprocessing.get_context("fork").Pool(n) as pool:  # imap: in pair order
                found = list(progress(pool.imap(_pair_candidates, pairs), len(pairs),
                                      "candidates (scheme, passive)"))
        else:
            found = list(progress(map(_pair_candidates, pairs), len(pairs),
                                  "candidates (scheme, passive)"))
    finally:
        _PAIR_JOB.clear()
    dps = [(k, dp) for (_, k), points in zip(pairs, found) for dp in points]
    return from_design_points(pkg, [dp for _, dp in dps], names, [k for k, _ in dps])


def planar_grid(robot, grid: int = GRID) -> np.ndarray:
    """The planar candidates' points P: a grid x grid grid over the base's bounding box less
    GRID_TRIM on every side, (grid^2, 2)."""
    base = np.array([robot.base_point(n) for n in robot.base_points])
    lo, hi = base.min(axis=0), base.max(axis=0)
    lo, hi = lo + GRID_TRIM * (hi - lo), hi - GRID_TRIM * (hi - lo)
    axes = [np.linspace(a, b, grid) for a, b in zip(lo, hi)]
    return np.array(np.meshgrid(*axes, indexing="ij")).reshape(len(axes), -1).T


_PAIR_JOB: dict = {}  # what the workers of ``candidates`` share (inherited by fork)


def _pair_candidates(pair: tuple[int, int]) -> list:
    """The accepted design points of one (scheme, passive) pair over the grid: inside the
    inner strokes, and found again from their readings alone (the calibration driver's pose fit
    from home, then its MRP Newton; near the base edge the fit can end in another minimum)."""
    job, (s, k) = _PAIR_JOB, pair
    dps = D.design_points(job["pkg"], job["robot"], s, job["points"], k=k, dx=job["dx"],
                          min_driver_indicator=job["eta"])  # the grid's clearances at once
    return [dp for dp in dps if dp.ok and _inside(dp.theta, job["strokes"])
            and D._found_again(job["pkg"], job["pkg"], dp, k)]


def inner_strokes(robot, pkg) -> tuple[np.ndarray, np.ndarray]:
    """(lo, hi): the strokes less STROKE_MARGIN at both ends, where planned readings lie."""
    p = np.asarray(pkg.NOMINAL, dtype=float)
    lo, hi = np.asarray(pkg.STROKES, dtype=float).T
    margin = np.array([STROKE_MARGIN * D._driver_scale(robot, q, p)[0] for q in range(len(lo))])
    return lo + margin, hi - margin


def _inside(theta, strokes) -> bool:
    lo, hi = strokes
    return bool(np.all((lo <= theta) & (theta <= hi)))


def spatial_per_pair(pkg, n_mrps: int) -> int:
    """Spatial candidates per (scheme, passive actuator) for a plan of ``n_mrps``: PER_PAIR,
    or more when the pairs are few, so that there are at least SPATIAL_CANDIDATES_PER_MRP
    candidates per planned MRP (a selection of 40 from 70 has little to choose from)."""
    return max(PER_PAIR, math.ceil(SPATIAL_CANDIDATES_PER_MRP * n_mrps
                                   / max(len(_pairs(pkg)), 1)))


def candidate_pairs(pkg, per_pair: int, seed: int = 0) -> tuple[list, int]:
    """(pairs in the order candidates are designed, how many): every pair, ``per_pair`` each;
    beyond SPATIAL_MAX_CANDIDATES that many, round robin over the pairs shuffled by ``seed``
    (each pair's own points do not depend on the order)."""
    pairs = _pairs(pkg)
    n = per_pair * len(pairs)
    if n <= SPATIAL_MAX_CANDIDATES:
        return pairs, n
    order = np.random.default_rng([seed, 13]).permutation(len(pairs))
    return [pairs[j] for j in order], SPATIAL_MAX_CANDIDATES


def _pairs(pkg) -> list[tuple[int, int]]:
    """Every (scheme index, k-th watched actuator) of the package."""
    return [(s, k) for s, sc in enumerate(pkg.SCHEMES) for k in range(len(sc.passive))]


def spatial_candidates(robot, pkg, names=None, dx: float = 1e-4, seed: int = 0,
                       per_pair: int = PER_PAIR, min_driver_indicator: float | None = None
                       ) -> Candidates:
    """Spatial robots: ``per_pair`` design points per (scheme, passive actuator) from seeded
    poses near home (``design.designs_near_home``: every acceptance test, found again from
    the readings alone), SPATIAL_TRIES poses tried per point; at most SPATIAL_MAX_CANDIDATES
    in all, round robin over the pairs in a seeded order (:func:`candidate_pairs`)."""
    pairs, n = candidate_pairs(pkg, per_pair, seed)
    dps, _ = D.designs_near_home(pkg, robot, pairs, n, seed, dx=dx,
                                 min_driver_indicator=min_driver_indicator,
                                 tries=SPATIAL_TRIES)
    inner = inner_strokes(robot, pkg)
    return from_design_points(pkg, [dp for dp in dps if _inside(dp.theta, inner)], names)


def base_set(c: Candidates, tol: float = 1e-9) -> tuple[list, list]:
    """(identifiable base set, held names) of the candidates' parameters: the rank of the
    scaled rows over every candidate, the base by identify's pivoted QR."""
    A, _ = _rows(c)
    sv = np.linalg.svd(A, compute_uv=False)
    rank = int(np.sum(sv > tol * sv[0])) if len(sv) and sv[0] > 0 else 0
    if rank == len(c.names):
        return list(c.names), []
    idx = sorted(ident.pivoted_qr_base(A, c.names, rank))
    return [c.names[j] for j in idx], [q for j, q in enumerate(c.names) if j not in idx]


def restrict(c: Candidates, names) -> Candidates:
    """The candidates with the columns of ``names`` only."""
    cols = [c.names.index(q) for q in names]
    return Candidates(c.points, c.J[:, cols], c.v, list(names), c.rec)


def _names(pkg, names):
    allp = list(pkg.PARAMETERS)
    names = [q for q, c in zip(allp, pkg.CALIBRATE) if c] if names is None else list(names)
    bad = [q for q in names if q not in allp]
    if bad or not names:
        raise MrpgenError(f"--parameters: unknown parameter(s) {', '.join(bad) or '(none)'} "
                          f"(parameters: {', '.join(allp)})")
    return names


def from_design_points(pkg, dps, names=None, ks=None) -> Candidates:
    """Identification rows (identify's generated sensitivities) and noise factors of design
    points; ``ks``: which passive actuator of each point's scheme (default: the one each
    point watches, ``dp.passive``)."""
    names = _names(pkg, names)
    if ks is None:
        ks = [pkg.SCHEMES[dp.scheme].passive.index(dp.passive) for dp in dps]
    pts = [(dp.scheme, k, dp.theta, dp.pose, j) for j, (dp, k) in enumerate(zip(dps, ks))]
    rec = ident._from_points(pkg, pts, None, "plan candidates")
    if rec.excluded:
        raise MrpgenError(f"design point {rec.excluded[0][0]}: {rec.excluded[0][1]}")
    cols = [list(pkg.PARAMETERS).index(q) for q in names]
    n = len(rec.schemes)
    pas = np.array([pkg.SCHEMES[s].passive[k] for s, k in zip(rec.schemes, rec.passive)],
                   dtype=int)
    J = rec.sens[np.arange(n), pas][:, cols] if n else np.zeros((0, len(cols)))
    v = ident.reading_variance(pkg, rec)
    return Candidates(list(dps), J, v, names, rec)


# ----------------------------------------------------------------------------- criteria


def criterion(M: np.ndarray, kind: str, scale: np.ndarray) -> np.ndarray:
    """Criterion (smaller is better) of information matrices M (..., p, p) in scaled
    coordinates: D log det M^-1, A trace of M^-1 in parameter units, E largest eigenvalue
    of M^-1. Singular M: +inf."""
    with np.errstate(all="ignore"):
        if kind == "D":
            sign, logdet = np.linalg.slogdet(M)
            return np.where(sign > 0, -logdet, np.inf)
        if kind == "E":
            w = np.linalg.eigvalsh(M)[..., 0]
            return np.where(w > 0, 1.0 / np.where(w > 0, w, 1.0), np.inf)
        if kind == "A":
            try:
                inv = np.linalg.inv(M)
            except np.linalg.LinAlgError:
                return np.full(M.shape[:-2], np.inf)
            d = np.diagonal(inv, axis1=-2, axis2=-1) / scale**2
            ok = np.all(d > 0, axis=-1) & np.all(np.isfinite(d), axis=-1)
            return np.where(ok, d.sum(axis=-1), np.inf)
    raise ValueError(f"criterion must be one of {CRITERIA}, got {kind!r}")


def _rows(c: Candidates) -> tuple[np.ndarray, np.ndarray]:
    """Scaled, noise-whitened rows a_r = (J_r / scale) / sqrt(v_r), and the scale."""
    scale = np.linalg.norm(c.J, axis=0) / math.sqrt(max(len(c.J), 1))
    scale[scale == 0] = 1.0
    return (c.J / scale) / np.sqrt(c.v)[:, None], scale


def select(c: Candidates, n: int, kind: str = "D", max_sweeps: int = 50) -> list[int]:
    """N distinct candidates: greedy, then Fedorov exchange (module docstring, 4)."""
    if n > len(c.J):
        raise MrpgenError(f"--mrps {n}: only {len(c.J)} feasible candidate MRPs")
    A, scale = _rows(c)
    p = A.shape[1]
    outer = A[:, :, None] * A[:, None, :]
    ridge = 1e-9 * np.eye(p)
    chosen: list[int] = []
    M = np.zeros((p, p))
    free = np.ones(len(A), bool)
    for _ in range(n):
        crit = criterion(M + ridge + outer, kind, scale)
        crit[~free] = np.inf
        j = int(np.argmin(crit))
        chosen.append(j)
        free[j] = False
        M = M + outer[j]
    best = float(criterion(M, kind, scale))
    for _ in range(max_sweeps):
        improved = False
        for pos in range(n):
            out = chosen[pos]
            crit = criterion(M - outer[out] + outer, kind, scale)
            crit[~free] = np.inf
            j = int(np.argmin(crit))
            if crit[j] < best * (1 - 1e-12) - 1e-15:
                M = M - outer[out] + outer[j]
                free[out], free[j] = True, False
                chosen[pos] = j
                best = float(crit[j])
                improved = True
        if not improved:
            break
    return chosen


def _full_rank(c: Candidates, idx) -> bool:
    """The records ``idx`` identify every parameter (numerical rank of the column-scaled rows,
    numpy's default tolerance)."""
    scale = np.linalg.norm(c.J, axis=0)
    scale[scale == 0] = 1.0
    rows = c.J[np.asarray(idx, dtype=int)] / scale
    return bool(len(rows) >= c.J.shape[1] and np.linalg.matrix_rank(rows) == c.J.shape[1])


def covariance(c: Candidates, idx, dx: float, weighted: bool = True) -> np.ndarray:
    """Covariance of the (weighted, 1 / v_r) least-squares estimate from the records idx at
    reading noise dx / sqrt(12) (identify's sandwich formula)."""
    idx = np.asarray(idx, dtype=int)
    J, v = c.J[idx], c.v[idx]
    w = 1.0 / v if weighted else np.ones(len(idx))
    s2 = dx**2 / 12.0
    Jw = J * np.sqrt(w)[:, None]
    G = np.linalg.pinv(Jw)
    return (G * (w * v * s2)) @ G.T


def predicted_mean_abs(cov: np.ndarray, samples: int = 20000, seed: int = 0) -> dict:
    """Median and p95 of mean |pi - pi_true| (the figure of merit of Fig. 4) for an unbiased
    Gaussian estimate of covariance cov."""
    rng = np.random.default_rng(seed)
    L = np.linalg.cholesky(cov + 1e-300 * np.eye(len(cov)))
    e = rng.standard_normal((samples, len(cov))) @ L.T
    f = np.mean(np.abs(e), axis=1)
    return {"median": float(np.median(f)), "p95": float(np.percentile(f, 95))}


# ----------------------------------------------------------------------------- refinement


def _min_driver_indicator(robot) -> float:
    """The candidates' driver threshold (``design``: spatial robots 0.05, planar 0.1)."""
    return (D.SPATIAL_MIN_DRIVER_INDICATOR if robot.space == "spatial"
            else D.MIN_DRIVER_INDICATOR)


def redesign(robot, pkg, dp, k: int, x, dx: float):
    """The design point of ``dp``'s scheme and passive actuator at the moved pose x, with the
    candidates' acceptance tests (``design.design_point`` at the passive leg's platform point,
    guess x; found again from the readings alone, as the candidates), or None when a test
    fails or the MRP is more than REDESIGN_TOL from x (IPOPT stopped at its iteration limit
    leaves F_S(x) ~ 1e-6, not 0: the design point is the exact MRP next to x)."""
    spatial = robot.space == "spatial"
    fast = D.fast_package(pkg) if spatial else pkg
    P = D._platform_point(robot, pkg.SCHEMES[dp.scheme].passive[k], np.asarray(x, float))
    kw = {"max_length": D.HOME_MAX_LENGTH} if spatial else {}
    dq = D.design_point(fast, robot, dp.scheme, P, k=k, dx=dx, guess=x,
                        min_driver_indicator=_min_driver_indicator(robot), **kw)
    if not dq.ok or np.abs(dq.pose - x).max() >= REDESIGN_TOL \
            or not _inside(dq.theta, inner_strokes(robot, pkg)):
        return None
    if not D._found_again(fast, pkg, dq, k):
        return None
    return dq


def refine(robot, pkg, c: Candidates, idx, kind: str = "D", dx: float = 1e-4,
           box=(0.02, 0.25), max_iter: int = 60, log=None):
    """Continuous refinement of the selected poses with casadi/IPOPT (module docstring, 5).
    Returns (design points, ks, info); the candidates' points where nothing improves."""
    import casadi as ca

    from ..codegen import casadi_export as cx

    t = time.perf_counter()
    funcs = cx.model_functions(pkg, robot)  # the package's casadi Functions (or from its SLP)
    t_model = time.perf_counter() - t
    A0, scale = _rows(c)
    idx = list(idx)
    p_nom = np.asarray(pkg.NOMINAL, dtype=float)
    cols = [list(pkg.PARAMETERS).index(q) for q in c.names]
    dim = robot.dim
    geo = D._Geometry(robot, p_nom)
    lo, hi = inner_strokes(robot, pkg)
    X, g, lbg, ubg, x0, lbx, ubx, eq = [], [], [], [], [], [], [], []
    M = 0
    P = ca.DM(p_nom)
    for j in idx:
        dp, k = c.points[j], int(c.rec.passive[j])
        sc = pkg.SCHEMES[dp.scheme]
        x = ca.MX.sym(f"x{j}", pkg.NPOSE)
        X.append(x)
        th = funcs["ik"](x, P)
        sens, dlock = cx.mrp_sensitivity(funcs, pkg, dp.scheme, k, x, th, P)
        row = sens[sc.passive[k], cols].T / ca.DM(scale)
        v = 1 + ca.sumsqr(dlock[sc.passive[k], list(sc.locked)])
        M = M + (row @ row.T) / v
        F = funcs["indicators"](x, P)[sc.indicators[k]]
        g += [F, th]
        lbg += [0.0] + list(lo)
        ubg += [0.0] + list(hi)
        eq += [True] + [False] * len(lo)
        npass = getattr(pkg, "NPASSIVE", 0)
        if npass:  # lower mobility: the passive constraint rows hold too (the motion manifold)
            g.append(funcs["closure"](x, th, P)[pkg.M:])
            lbg += [0.0] * npass
            ubg += [0.0] * npass
            eq += [True] * npass
        # driver regular: Hadamard ratio of the locked + driver rows (angle columns / L_c)
        jac = funcs["jacobian_pose"](x, th, P)
        # with every passive constraint row (lower mobility), as design's driver_indicator
        sel = with_passive(pkg, list(pkg.SUBSETS[sc.driver_subset]))
        rows = jac[sel, :] @ ca.diag(1.0 / ca.DM(geo.scale))
        nrm = ca.sum2(rows**2)
        prod = nrm[0]
        for q in range(1, nrm.shape[0]):
            prod = prod * nrm[q]
        had = ca.det(rows) ** 2 / prod
        g.append(had)
        lbg.append((1.2 * _min_driver_indicator(robot)) ** 2)
        ubg.append(1.0)
        eq.append(False)
        step = np.r_[np.full(dim, box[0]), np.full(pkg.NPOSE - dim, box[1])]
        x0 += list(dp.pose)
        lbx += list(dp.pose - step)
        ubx += list(dp.pose + step)
    if kind == "D":
        f = -ca.log(ca.det(M))
    elif kind == "A":
        f = ca.trace(ca.solve(M, ca.diag(ca.DM(1.0 / scale**2))))
    else:  # E: no smooth form; refine on D, the exchange already chose for E
        f = -ca.log(ca.det(M))
    # a feasible start: a candidate accepted below 1.2x the driver bound (or with a reading
    # nearer a stroke end than the margin) stays where it is, its constraints left out; an
    # infeasible start sent IPOPT into restoration and off every MRP at its iteration limit
    width = len(lbg) // len(idx)  # F, the M readings, the driver ratio of each point
    G = ca.vertcat(*g)
    g0 = np.array(ca.Function("g0", [ca.vertcat(*X)], [G])(x0)).ravel()
    lbg, ubg, ineq = np.array(lbg), np.array(ubg), ~np.array(eq)
    bad = (ineq & ((g0 < lbg) | (g0 > ubg))).reshape(len(idx), width).any(axis=1)
    free = np.repeat(~bad, width)
    for i in np.flatnonzero(bad):
        sl = slice(i * pkg.NPOSE, (i + 1) * pkg.NPOSE)
        lbx[sl] = ubx[sl] = x0[sl]
    nlp = {"x": ca.vertcat(*X), "f": f, "g": G[np.flatnonzero(free).tolist()]}
    lbg, ubg = lbg[free], ubg[free]
    opts = {"ipopt.print_level": 0, "print_time": 0, "ipopt.sb": "yes",
            "ipopt.max_iter": max_iter, "ipopt.hessian_approximation": "limited-memory",
            "ipopt.tol": 1e-8}
    t = time.perf_counter()
    solver = ca.nlpsol("plan", "ipopt", nlp, opts)
    sol = solver(x0=x0, lbx=lbx, ubx=ubx, lbg=lbg, ubg=ubg)
    stats = solver.stats()
    xs = np.array(sol["x"]).reshape(len(idx), pkg.NPOSE)
    # re-design every refined point with all acceptance tests; keep the candidate otherwise
    t_solve = time.perf_counter() - t
    new, ks, kept = [], [], 0
    for j, x, fixed in zip(idx, xs, bad):
        dp, k = c.points[j], int(c.rec.passive[j])
        dq = None if fixed else redesign(robot, pkg, dp, k, x, dx)
        new.append(dp if dq is None else dq)
        kept += dq is None
        ks.append(k)
    info = {"ipopt_status": stats.get("return_status"), "ipopt_iterations":
            int(stats.get("iter_count", 0)), "seconds": time.perf_counter() - t + t_model,
            "model_seconds": t_model, "ipopt_seconds": t_solve,
            "points_kept_at_candidate": kept}
    return new, ks, info


# ----------------------------------------------------------------------------- the plan


def plan(robot, pkg, n_mrps: int, names=None, dx: float = 1e-4, kind: str = "A",
         seed: int = 0, do_refine: bool = True, grid: int | None = GRID, log=None,
         processes: int | None = None, per_pair: int | None = None, check: int = 0,
         given: Candidates | None = None) -> dict:
    """The plan (a JSON-ready dict, docs/plan.md). ``per_pair``: spatial candidates per
    (scheme, passive actuator), default ``spatial_per_pair``; ``check``: that many check
    points for held-out validation (``design.check_designs``, the plan's seed); ``given``:
    the candidates already computed (``candidates`` with the same arguments), for studies
    that compare the plan with random designs of the same candidates."""
    if kind not in CRITERIA:
        raise MrpgenError(f"--criterion: one of {', '.join(CRITERIA)}, got {kind!r}")
    if not dx > 0:
        raise MrpgenError("--dx: the encoder resolution must be > 0")
    t0 = time.perf_counter()
    per_pair = per_pair or spatial_per_pair(pkg, n_mrps)
    c = given if given is not None else candidates(
        robot, pkg, names, dx, GRID if grid is None else grid, seed=seed,
        processes=processes, per_pair=per_pair)
    t_cand = time.perf_counter() - t0
    if not len(c.J):
        raise MrpgenError(f"--mrps {n_mrps}: no feasible candidate MRP")
    n_cand = len(c.J)
    base, held = base_set(c)
    if held:
        c = restrict(c, base)
    p = len(c.names)
    if n_mrps < p:
        raise MrpgenError(f"--mrps {n_mrps}: {robot.name} has {p} identifiable parameters "
                          f"here, a plan needs at least {p} MRPs (more for redundancy)")
    idx = select(c, n_mrps, kind)
    if not _full_rank(c, idx):
        raise MrpgenError(f"--mrps {n_mrps}: no selection of {n_mrps} of the {len(c.J)} "
                          f"candidates identifies the {p} parameters; plan more MRPs")
    if log:  # only now: a bad --mrps is one error line, no progress before it
        log(f"{n_cand} feasible candidate MRPs "
            f"({'given' if given is not None else f'{t_cand:.1f} s'})")
        if held:
            log(f"planning the {len(base)} identifiable parameters; held (not identifiable "
                f"from any candidate): {', '.join(held)}")
    A, scale = _rows(c)
    M = A[idx].T @ A[idx]
    crit_discrete = float(criterion(M, kind, scale))
    final = c.points and [c.points[j] for j in idx]
    ks = [int(c.rec.passive[j]) for j in idx]
    refined = None
    if do_refine and robot.chains:
        refined = {"used": False, "reason": "chain legs: the casadi model has no indicator "
                   "functions (the runtime evaluates det[E_S; Phi_z]); discrete plan"}
    elif do_refine:
        try:
            new, ks2, refined = refine(robot, pkg, c, idx, kind, dx, log=log)
            c2 = from_design_points(pkg, new, c.names, ks2)
            A2 = (c2.J / scale) / np.sqrt(c2.v)[:, None]
            crit2 = float(criterion(A2.T @ A2, kind, scale))
            refined["criterion_before"], refined["criterion_after"] = crit_discrete, crit2
            refined["used"] = bool(crit2 < crit_discrete)
            if refined["used"]:
                final, ks = new, ks2
        except ImportError as exc:
            refined = {"used": False, "reason": f"casadi not available ({exc})"}
    chosen = from_design_points(pkg, final, c.names, ks)
    cov = covariance(chosen, range(len(final)), dx)
    sig = np.sqrt(np.diag(cov))
    rng = np.random.default_rng(seed)
    rand = []
    for _ in range(RANDOM_TRIES):  # 20 feasible random designs, singular draws skipped
        r = rng.choice(len(c.J), size=n_mrps, replace=False)
        if _full_rank(c, r):
            rand.append(predicted_mean_abs(covariance(c, r, dx))["p95"])
        if len(rand) == RANDOM_DESIGNS:
            break
    pred = predicted_mean_abs(cov)
    checks: list = []
    if check:
        checks, _ = D.check_designs(pkg, robot, _pairs(pkg), check, seed, dx=dx)
    out = {
        "format": FORMAT, "robot": robot.name, "parameters": c.names, "dx": dx,
        "criterion": kind, "seed": seed, "candidates": len(c.J), "mrps": len(final),
        **({"candidates_per_pair": per_pair} if robot.space != "planar" or robot.chains
           else {}),
        "held": held,
        "noise_model": "every reading quantised: sigma = dx/sqrt(12), locked readings "
                       "included; weight = 1 / (1 + sum_l (dtheta_i/dtheta_l)^2)",
        "predicted_sigma": dict(zip(c.names, map(float, sig))),
        "predicted_mean_abs_error": pred,
        "random_designs_predicted_p95": ({"median": float(np.median(rand)),
                                          "min": float(np.min(rand)), "designs": len(rand)}
                                         if rand else None),
        "refinement": refined, "seconds": time.perf_counter() - t0,
        "points": [_point_json(robot, pkg, dp, k, w, dx)
                   for dp, k, w in zip(final, ks, 1.0 / chosen.v / (1.0 / chosen.v).max())],
    }
    if check:
        out["check"] = [_point_json(robot, pkg, dp, pkg.SCHEMES[dp.scheme].passive.index(
            dp.passive), 1.0, dx) for dp in checks]
    return out


def _point_json(robot, pkg, dp, k, weight, dx) -> dict:
    names = list(pkg.ACTUATORS)
    sc = pkg.SCHEMES[dp.scheme]
    span = dp.span(dx)
    t = float(dp.theta[dp.driver])
    return {
        "scheme": dp.label, "scheme_index": int(dp.scheme), "passive": names[dp.passive],
        "driver": names[dp.driver],
        "locked": {names[q]: float(dp.theta[q]) for q in sc.locked},
        "guess": [float(v) for v in dp.pose],
        "expected": {n: float(v) for n, v in zip(names, dp.theta)},
        "kind": dp.kind,
        "driver_from": t - span, "driver_to": t + span, "driver_direction": "increasing",
        "weight": float(weight), "curvature": float(dp.curvature),
        "margin_scale": float(dp.margin_scale), "point": [float(v) for v in dp.P],
        "driver_indicator": float(dp.driver_indicator), "clearance": float(dp.clearance),
    }


def write(out: dict, path) -> None:
    Path(path).write_text(json.dumps(out, indent=1) + "\n", encoding="utf-8")


def read(robot, pkg, path, key: str = "points") -> tuple[list, list, list]:
    """A plan file's points (``key`` "check": its check points) as design points (for the
    plant), passive index k and weights. Validated by identify's design-file reader (scheme,
    passive, locked, guess); a plan point needs the pose ``guess`` too, which identify's
    minimal format leaves optional. The kind, curvature and margin scale are the nominal
    model's at the MRP found from the guess (the file's, when given, must agree); weight,
    point, driver_indicator and clearance are checked (docs/plan.md, "plan.json"). Bad files:
    one-line MrpgenError naming the file and the place."""
    doc, pts = ident.read_design_doc(robot, pkg, path, key)
    if "format" in doc and doc["format"] != FORMAT:
        raise MrpgenError(f"{path}: format: {ident._text(doc['format'])} is not {FORMAT!r}")
    dps, ks, ws = [], [], []
    p = np.asarray(pkg.NOMINAL, dtype=float)
    lo, hi = np.asarray(pkg.STROKES, dtype=float).T
    names = list(pkg.ACTUATORS)
    for (s, k, theta, guess, j), raw in zip(pts, doc[key]):
        where = f"{path}: {key}[{j}]"
        if guess is None:
            raise MrpgenError(f"{where}.guess: a plan point needs the MRP pose")
        res = pkg.mrp(s, theta, guess, p, k)
        if res.status != pkg.OK:
            raise MrpgenError(f"{where}: no model MRP from the guess "
                              f"({pkg.STATUS[res.status]})")
        sc = pkg.SCHEMES[s]
        lock = list(sc.locked)
        if not np.abs(res.theta[lock] - theta[lock]).max() <= 1e-9:
            raise MrpgenError(f"{where}: no model MRP from the guess (the solver's pose does "
                              "not hold the locked readings)")
        ident.check_strokes(pkg, res.theta, where)
        kappa = D._curvature(pkg, sc, sc.passive[k], res.x, res.theta, p)
        if not math.isfinite(kappa) or kappa == 0:
            raise MrpgenError(f"{where}: no curvature of {names[sc.passive[k]]} at the "
                              f"model MRP (a degenerate reversal)")
        kind = "min" if kappa > 0 else "max"
        _agrees(where, raw, kappa, kind)
        scale = D._driver_scale(robot, sc.driver, p)[0]
        if "margin_scale" in raw:
            m = _number(where, raw, "margin_scale", 0.0, math.inf)
            if abs(m - scale) > 1e-9 * scale:
                raise MrpgenError(f"{where}.margin_scale: {m:g} is not the driver's "
                                  f"{scale:g} (driver units per m of margin)")
        w = _number(where, raw, "weight", 0.0, math.inf, 1.0)
        width = float(hi[sc.driver] - lo[sc.driver])
        # no clearance given: no second, wider sweep (docs/plan.md)
        clearance = _number(where, raw, "clearance", 0.0, width, 0.0, closed=True)
        indicator = _number(where, raw, "driver_indicator", 0.0, 1.0 + 1e-9, 1.0, closed=True)
        for q in ("driver_from", "driver_to"):
            if q in raw:
                _number(where, raw, q, -math.inf, math.inf)
        P = res.x[:robot.dim]
        if "point" in raw:
            P = raw["point"]
            vals = ([ident.finite_number(v) for v in P] if isinstance(P, list)
                    and len(P) == robot.dim else None)
            if vals is None or None in vals:
                raise MrpgenError(f"{where}.point: expected {robot.dim} finite numbers")
            P = np.array(vals, dtype=float)
        dps.append(D.DesignPoint(
            P=np.array(P, dtype=float), scheme=s, label=sc.label, driver=sc.driver,
            passive=sc.passive[k], pose=res.x, theta=res.theta,
            locked={q: float(theta[q]) for q in sc.locked}, kind=kind,
            curvature=float(kappa), driver_indicator=indicator, clearance=clearance,
            clearance_limit="", margin_scale=float(scale)))
        ks.append(k)
        ws.append(w)
    return dps, ks, ws


def _number(where: str, raw: dict, name: str, lo: float, hi: float,
            default: float | None = None, closed: bool = False) -> float:
    """raw[name] as a finite number in (lo, hi) (``closed``: [lo, hi]); ``default`` when
    absent. One-line MrpgenError at ``where``.name otherwise."""
    if name not in raw and default is not None:
        return default
    v = ident.finite_number(raw.get(name))
    ok = v is not None and ((lo <= v <= hi) if closed else (lo < v < hi))
    if not ok:
        if math.isinf(lo) and math.isinf(hi):
            rule = "a finite number"
        elif math.isinf(hi):
            rule = f"a number {'>=' if closed else '>'} {lo:g}"
        else:
            rule = f"a number in {'[' if closed else '('}{lo:g}, {hi:g}{']' if closed else ')'}"
        raise MrpgenError(f"{where}.{name}: must be {rule}, got {ident._text(raw.get(name))}")
    return v


def _agrees(where: str, raw: dict, kappa: float, kind: str) -> None:
    """The file's kind and curvature, when given, agree with the model's at the MRP."""
    if "kind" in raw and raw["kind"] != kind:
        raise MrpgenError(f"{where}.kind: {ident._text(raw['kind'])}, but the model MRP is a "
                          f"{kind} (curvature {kappa:.4g})")
    if "curvature" in raw:
        c = _number(where, raw, "curvature", -math.inf, math.inf)
        if c == 0 or (c > 0) != (kappa > 0):
            raise MrpgenError(f"{where}.curvature: {c:g}, but the model MRP has curvature "
                              f"{kappa:.4g} (a {kind})")


def simulate(robot, pkg, true_params, path, encoder, method: str = "sweep",
             key: str = "points"):
    """``mrpgen simulate --design plan.json [--check]``: measure every planned MRP (``key``
    "check": every check point) on the plant. Returns (records, rejections, weights of the
    records)."""
    dps, _, ws = read(robot, pkg, path, key)
    records, rejected, weights = [], [], []
    for dp, w in zip(dps, ws):  # one at a time: a rejection keeps the weights aligned
        rec, rej = D.measure_designs(robot, pkg, true_params, [dp], encoder, method=method)
        records += rec
        rejected += rej
        weights += [w] * len(rec)
    return records, rejected, weights


def write_csv(records, weights, path, robot) -> None:
    """The measurement CSV (docs/data-format.md) with the plan's weight column."""
    import csv

    names = list(robot.actuator_names)
    with open(path, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["locked", "driver", "passive", *names, "dx", "weight"])
        for r, wt in zip(records, weights):
            w.writerow(["+".join(r.locked), r.driver, r.passive,
                        *(repr(float(r.readings[n])) for n in names), repr(float(r.dx)),
                        repr(float(wt))])


def print_summary(out: dict) -> None:
    dx = out["dx"]
    pm = out["predicted_mean_abs_error"]
    print(f"{out['robot']}: {out['mrps']} MRPs chosen from {out['candidates']} candidates "
          f"({out['criterion']}-optimal, {len(out['parameters'])} parameters, dx = {dx:g})")
    sch = sorted({p["scheme_index"] for p in out["points"]})
    print(f"  schemes used: {len(sch)} ({', '.join(map(str, sch))})")
    print("  predicted sigma: " + ", ".join(f"{n} {s:.3g}" for n, s in
                                            out["predicted_sigma"].items()))
    rand = out["random_designs_predicted_p95"]
    print(f"  predicted mean |pi - pi_true|: median {pm['median'] / dx:.3g} dx, "
          f"p95 {pm['p95'] / dx:.3g} dx (random designs of the same size: "
          + (f"p95 {rand['median'] / dx:.3g} dx)" if rand else
             f"none of {RANDOM_TRIES} random draws identifies every parameter)"))
    r = out["refinement"]
    if r:
        if "criterion_after" in r:
            print(f"  casadi/IPOPT refinement: {r['ipopt_status']}, criterion "
                  f"{r['criterion_before']:.5g} -> {r['criterion_after']:.5g} "
                  f"({'used' if r['used'] else 'not used'}; "
                  f"{r['points_kept_at_candidate']} points kept at their candidate)")
        else:
            print(f"  refinement skipped: {r.get('reason')}")
    if "check" in out:
        print(f"  check points: {len(out['check'])} (`mrpgen simulate --design PLAN --check`)")
    print(f"  time {out['seconds']:.1f} s")
