"""``mrpgen verify``: the generated C and Python against the independent Pinocchio reference.

Every quantity is compared on random valid configurations with perturbed parameters:
closure residual and Jacobians, IK, FK (every delta-subset, from the home pose), indicators against
determinants of the reference Jacobian, indicator gradients and parameter Jacobians against
central differences of the reference (parameters: on rebuilt Pinocchio models), and the
indicators against the passive actuators' rates along every scheme's 1-DOF motion, including at
zeros of the indicator (the model's MRPs). Every comparison is made for both the Python module
and the compiled C library.

FK poses are compared as placements (:func:`pose_error`): positions in max-norm, orientations by
the angle of the relative rotation, so a Newton run that ends at the same placement with angles
shifted by 2 pi k or at the other roll/pitch/yaw triple of the same rotation is not an error.
Each failure names the implementation, the quantity, and where its largest error was seen (the
sample, the subset by index and legs, the scheme).
"""

from __future__ import annotations

import json
import math
import sys
from dataclasses import dataclass, field

import numpy as np

from .description import RobotDescription, load, rotation
from .errors import MrpgenError
from .package import c_library, load_generated

#: quantity -> tolerance (absolute, on quantities of order 0.01..1; relative where named so)
TOLERANCES = {
    "closure": 1e-10, "jacobian_pose": 1e-10, "jacobian_theta": 1e-10, "ik": 1e-10,
    "fk": 1e-10, "fk vs pinocchio fk": 1e-10, "indicators (relative)": 1e-10,
    "scheme rates (relative)": 1e-8,
    "rate at indicator zero (relative)": 1e-8, "jacobian_params vs FD": 1e-7,
    "indicator dF/dx vs FD (relative)": 1e-7, "indicator dF/dp vs FD (relative)": 1e-7,
}


@dataclass
class Report:
    errors: dict[str, dict[str, float]] = field(default_factory=dict)  # impl -> quantity -> err
    samples: int = 0
    notes: list[str] = field(default_factory=list)
    #: impl -> quantity -> where the largest error was seen ("sample 3, subset theta1+...")
    worst: dict[str, dict[str, str]] = field(default_factory=dict)

    def add(self, impl: str, quantity: str, err: float, where: str = "") -> None:
        d = self.errors.setdefault(impl, {})
        err = float(err)
        old = d.get(quantity)
        # NaN counts as the worst error (max() would drop it)
        if old is None or err > old or (math.isnan(err) and not math.isnan(old)):
            d[quantity] = err
            self.worst.setdefault(impl, {})[quantity] = where

    def failures(self) -> list[str]:
        out = []
        for impl, qs in self.errors.items():
            for q, e in qs.items():
                if not e <= TOLERANCES[q]:
                    where = self.worst.get(impl, {}).get(q, "")
                    out.append(f"{impl}: {q} error {e:.3g} > {TOLERANCES[q]:g}"
                               + (f" (worst at {where})" if where else ""))
        return out


def subset_name(robot: RobotDescription, s) -> str:
    """``theta1+theta2+theta3`` for the legs of a subset."""
    return "+".join(robot.actuator_names[i] for i in s)


def pose_error(robot: RobotDescription, a, b) -> float:
    """Distance of two poses as placements: positions in max-norm, orientations by the angle of
    the relative rotation, so angles that differ by 2 pi k, and roll/pitch/yaw triples of the
    same rotation, are the same pose."""
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    d = robot.dim
    pos = float(np.abs(a[:d] - b[:d]).max())
    if robot.platform_type == "point" or len(a) == d:
        return pos
    if robot.space == "planar":
        ang = abs(math.remainder(float(a[d] - b[d]), 2 * math.pi))
    else:
        rel = rotation(robot.space, a).T @ rotation(robot.space, b)
        # the rotation angle from the skew part (accurate at small angles) and the trace
        s = 0.5 * np.linalg.norm([rel[2, 1] - rel[1, 2], rel[0, 2] - rel[2, 0],
                                  rel[1, 0] - rel[0, 1]])
        c = 0.5 * (np.trace(rel) - 1.0)
        ang = math.atan2(s, c)
    return max(pos, ang) if math.isfinite(pos) and math.isfinite(ang) else math.inf


def _signed_det_sign(locked: tuple[int, ...], i: int) -> int:
    """Sign turning det[r_locked; r_i] (i last) into det over the sorted subset."""
    return -1 if sum(1 for k in locked if k > i) % 2 else 1


def compare(robot: RobotDescription, pkg, samples: int = 100, seed: int = 0,
            fd_groups: int = 10) -> Report:
    """Run every comparison; ``pkg`` is the imported generated package."""
    from .reference.pinocchio_ref import PinocchioReference

    impls = {"python": pkg, "c": c_library(pkg)}
    rng = np.random.default_rng(seed)
    nominal_ref = PinocchioReference(robot)
    poses = nominal_ref.random_configurations(samples, rng)
    rep = Report(samples=samples)
    # a lower-mobility robot: every subset's square rows end with the passive constraints
    subsets = [tuple(s) for s in pkg.SUBSETS]
    passive = tuple(range(robot.m, robot.m + robot.npassive))
    rows_m = robot.m + robot.npassive
    group = max(1, samples // fd_groups)
    for k, x in enumerate(poses):
        params = nominal_ref.random_parameters(rng)
        ref = PinocchioReference(robot, params)
        x = ref.project_passive(x)  # lower mobility: onto the perturbed robot's constraints
        theta = ref.ik(x) + rng.uniform(-1e-3, 1e-3, robot.m)  # off the closure too
        th_closed = ref.ik(x)
        jref = ref.closure_jacobian_pose(x)
        fref = np.array([ref.indicator(x, s) for s in subsets])
        rows_ref = ref.indicator_rows(x)
        scale_f = np.array([np.prod(np.linalg.norm(rows_ref[list(s + passive)], axis=1))
                            for s in subsets])
        # FK from a guess near x (far guesses may reach another assembly mode, as they should)
        span = np.where(np.arange(len(x)) < robot.dim, 0.01, 0.05)
        guesses = [x + span * rng.uniform(-1, 1, len(x)) for _ in subsets]
        # well-conditioned subsets must return x itself; every subset must match Pinocchio
        regular = [is_regular(jref[list(s + passive)]) for s in subsets]
        ref_fk = [ref.fk(th_closed, list(s), g) for s, g in zip(subsets, guesses)]
        fd = k % group == 0  # finite differences on a subset of samples (rebuilt models)
        at = f"sample {k}"
        names = [f"{at}, subset {si} ({subset_name(robot, s)})" for si, s in enumerate(subsets)]
        for (xr, status), ok, where in zip(ref_fk, regular, names):
            if ok:
                rep.add("reference", "fk", pose_error(robot, xr, x) if status == "ok"
                        else np.inf, where)
        if fd:
            dp = param_fd(robot, params, x, theta, subsets)
            dx = pose_fd(ref, x, subsets)
        for name, impl in impls.items():
            rep.add(name, "closure", np.abs(impl.closure(x, theta, params)
                                            - ref.closure_residual(x, theta)).max(), at)
            jx = impl.jacobian_pose(x, theta, params).reshape(rows_m, -1)
            # crank and slider rows depend on theta (the elbow E(theta)): compare at theta
            rep.add(name, "jacobian_pose",
                    np.abs(jx - ref.closure_jacobian_pose(x, theta)).max(), at)
            jt = impl.jacobian_theta(x, theta, params).reshape(robot.m, robot.m)
            rep.add(name, "jacobian_theta",
                    np.abs(jt - ref.closure_jacobian_theta(x, theta)).max(), at)
            rep.add(name, "ik", np.abs(impl.ik(x, params) - th_closed).max(), at)
            f = impl.indicators(x, params)
            rel = np.abs(f - fref) / scale_f
            worst = int(np.argmax(np.where(np.isnan(rel), np.inf, rel)))
            rep.add(name, "indicators (relative)", rel[worst], names[worst])
            for s, guess, ok, (xr, st), where in zip(subsets, guesses, regular, ref_fk, names):
                res = impl.fk(th_closed, list(s), guess, params)
                if ok:
                    rep.add(name, "fk", pose_error(robot, res.x, x) if res.status == 0
                            else np.inf, where)
                if st == "ok" and (ok or res.status == 0):
                    rep.add(name, "fk vs pinocchio fk", pose_error(robot, res.x, xr)
                            if res.status == 0 else np.inf, where)
                elif st == "ok":  # a nearly singular subset: an honest failure, not an error
                    rep.notes.append(f"{where}: nearly singular, generated FK "
                                     f"{pkg.STATUS.get(res.status, res.status)} where "
                                     f"Pinocchio's converged ({name})")
            if fd:
                jp = impl.jacobian_params(x, theta, params).reshape(rows_m, -1)
                rep.add(name, "jacobian_params vs FD", np.abs(jp - dp["closure"]).max(), at)
                for si in range(len(subsets)):
                    _, gx, gp = impl.indicators_gradient(si, x, params)
                    rep.add(name, "indicator dF/dx vs FD (relative)",
                            np.abs(gx - dx[si]).max() / scale_f[si], names[si])
                    rep.add(name, "indicator dF/dp vs FD (relative)",
                            np.abs(gp - dp["indicator"][si]).max() / scale_f[si], names[si])
        check_rates(rep, robot, impls, ref, x, params, at)
    for k in range(min(samples, 10)):
        check_rate_at_zero(rep, robot, impls, nominal_ref, poses[k], k)
    return rep


def is_regular(rows: np.ndarray, threshold: float = 0.02) -> bool:
    """Smallest singular value of the row-normalised subset Jacobian above ``threshold``."""
    unit = rows / np.linalg.norm(rows, axis=1, keepdims=True)
    return bool(np.linalg.svd(unit, compute_uv=False)[-1] >= threshold)


def check_rates(rep: Report, robot, impls, ref, x, params, at: str = "") -> None:
    """theta_dot_i = (g_theta,j / g_theta,i) det[r_l; r_i] / det[r_l; r_j] with F from the
    generated code (``impls``: name -> the Python module or the C library), rates and
    g_theta,k = dg_k/dtheta_k from the reference (prismatic legs: -2 l_k, so the ratio is
    l_j / l_i)."""
    gtheta = np.diag(ref.closure_jacobian_theta(x, ref.ik(x)))
    schemes = impls["python"].SCHEMES
    rates = [ref.scheme_rates(x, list(sc.locked), sc.driver) for sc in schemes]
    for name, impl in impls.items():
        f = impl.indicators(x, params)
        for s, (sc, rate) in enumerate(zip(schemes, rates)):
            fj = _signed_det_sign(sc.locked, sc.driver) * f[sc.driver_subset]
            for i, si in zip(sc.passive, sc.indicators):
                fi = _signed_det_sign(sc.locked, i) * f[si]
                predicted = gtheta[sc.driver] / gtheta[i] * fi / fj
                rep.add(name, "scheme rates (relative)",
                        abs(predicted - rate[i]) / max(1.0, abs(rate[i])),
                        f"{at}, scheme {s} ({sc.label}), subset {si} "
                        f"({subset_name(robot, impls['python'].SUBSETS[si])})")


def check_rate_at_zero(rep: Report, robot, impls, ref, x0, k) -> None:
    """Move onto a zero of each indicator (Newton along its gradient, with each implementation's
    own indicators) and check that the reference rate of the passive actuator vanishes there
    for every scheme using it."""
    pkg = impls["python"]
    for name, impl in impls.items():
        for si in range(len(pkg.SUBSETS)):
            x = np.array(x0, dtype=float)
            try:  # the path may leave the reachable workspace (a crank leg's ik fails there)
                for _ in range(50):
                    F, gx, _ = impl.indicators_gradient(si, x)
                    x = x - _zero_step(robot, impl, x, F[si], gx)
                F = impl.indicators(x)
            except (RuntimeError, ValueError):
                rep.notes.append(f"no indicator zero found from sample {k}, subset {si} ({name})")
                continue
            rows = impl.jacobian_pose(x, impl.ik(x)).reshape(robot.m + robot.npassive, -1)[
                list(pkg.SUBSETS[si]) + list(range(robot.m, robot.m + robot.npassive))]
            if not abs(F[si]) <= 1e-14 * np.prod(np.linalg.norm(rows, axis=1)):
                rep.notes.append(f"no indicator zero found from sample {k}, subset {si} ({name})")
                continue
            for s, sc in enumerate(pkg.SCHEMES):
                if si not in sc.indicators or sc.driver_subset == si:
                    continue
                i = sc.passive[sc.indicators.index(si)]
                try:
                    rates = ref.scheme_rates(x, list(sc.locked), sc.driver)
                except Exception:  # driver singular there too: not a regular MRP
                    continue
                rep.add(name, "rate at indicator zero (relative)",
                        abs(rates[i]) / max(1.0, np.abs(rates).max()),
                        f"zero of subset {si} ({subset_name(robot, pkg.SUBSETS[si])}) from "
                        f"sample {k}, scheme {s} ({sc.label})")


def _zero_step(robot, impl, x, f, gx) -> np.ndarray:
    """Minimum-norm Newton step onto F = 0 (and, for a lower-mobility robot, onto its passive
    constraints h = 0, rows m.. of the closure: the rates are defined on that manifold only)."""
    if not robot.npassive:
        return f * gx / (gx @ gx)
    th = impl.ik(x)
    h = impl.closure(x, th)[robot.m:]
    H = impl.jacobian_pose(x, th).reshape(robot.m + robot.npassive, -1)[robot.m:]
    return np.linalg.lstsq(np.vstack([gx, H]), np.concatenate([[f], h]), rcond=None)[0]


def param_fd(robot, params, x, theta, subsets, h: float = 1e-6) -> dict[str, np.ndarray]:
    """Central differences over parameters on rebuilt reference models."""
    from .reference.pinocchio_ref import PinocchioReference

    n = len(params)
    out = {"closure": np.zeros((robot.m + robot.npassive, n)),
           "indicator": np.zeros((len(subsets), n))}
    for j in range(n):
        e = np.zeros(n)
        e[j] = h
        rp, rm = PinocchioReference(robot, params + e), PinocchioReference(robot, params - e)
        out["closure"][:, j] = (rp.closure_residual(x, theta)
                                - rm.closure_residual(x, theta)) / (2 * h)
        out["indicator"][:, j] = [(rp.indicator(x, s) - rm.indicator(x, s)) / (2 * h)
                                  for s in subsets]
    return out


def pose_fd(ref, x, subsets, h: float = 1e-6) -> np.ndarray:
    out = np.zeros((len(subsets), len(x)))
    for j in range(len(x)):
        e = np.zeros(len(x))
        e[j] = h
        out[:, j] = [(ref.indicator(x + e, s) - ref.indicator(x - e, s)) / (2 * h)
                     for s in subsets]
    return out


def verify(robot_path: str, generated: str | None, samples: int, seed: int,
           as_json: bool = False) -> int:
    """CLI entry: print the maximum error per quantity (a table, or JSON); non-zero exit on
    any mismatch."""
    robot = load(robot_path)
    for w in robot.warnings:
        print(f"mrpgen: warning: {robot.path}: {w}", file=sys.stderr)
    try:
        pkg = load_generated(robot, generated)
    except MrpgenError as exc:  # no package to compare (missing or stale): a failed verify
        print(json.dumps({"robot": robot.name, "samples": samples, "seed": seed,
                          "error": str(exc), "failures": [str(exc)], "ok": False}, indent=1)
              if as_json else exc)
        return 1
    rep = compare(robot, pkg, samples, seed)
    fails = rep.failures()
    if as_json:
        print(json.dumps({
            "robot": robot.name, "samples": samples, "seed": seed,
            "errors": {q: {impl: rep.errors.get(impl, {}).get(q)
                           for impl in ("python", "c", "reference")} for q in TOLERANCES},
            "tolerances": dict(TOLERANCES), "notes": list(rep.notes),
            "failures": [str(f) for f in fails], "ok": not fails}, indent=1))
        return 0 if not fails else 1
    print(f"{robot.name}: {samples} random configurations with perturbed parameters, "
          f"seed {seed}")
    print(f"  {'quantity':36s} {'python':>10s} {'c':>10s} {'pinocchio':>10s} {'tolerance':>10s}")
    for q, tol in TOLERANCES.items():
        vals = [rep.errors.get(impl, {}).get(q) for impl in ("python", "c", "reference")]
        cells = [f"{v:10.2e}" if v is not None else f"{'-':>10s}" for v in vals]
        print(f"  {q:36s} {cells[0]} {cells[1]} {cells[2]} {tol:10.0e}")
    zeros = sum(1 for n in rep.notes if n.startswith("no indicator zero"))
    if zeros:
        print(f"  note: {zeros} indicator-zero searches did not converge (not checked)")
    others = [n for n in rep.notes if not n.startswith("no indicator zero")]
    for n in others[:5]:
        print(f"  note: {n}")
    if len(others) > 5:
        print(f"  note: and {len(others) - 5} more")
    for f in fails:
        print(f"  FAIL {f}")
    print("  all within tolerance" if not fails else f"  {len(fails)} mismatches")
    return 0 if not fails else 1
