"""Simulated plant for MRP self-calibration experiments (docs/method.md §5, §8).

The plant is the "real machine": its kinematics are those of
:class:`~mrpgen.reference.pinocchio_ref.PinocchioReference` at the TRUE parameters, and all it
reports are encoder readings. It deliberately uses nothing of the generated code, of
:mod:`mrpgen.model` or of :mod:`mrpgen.codegen`, so that data measured here can check the
generated calibration code independently.

A measurement (:meth:`Plant.sweep_mrp`) locks delta-1 actuators at true joint values, steps the
driver through a range, solves every step by the reference forward kinematics of the legs
locked + driver (continuation from the previous poses), reads all encoders, and detects the motion
reversal of the passive encoder from the sign change of its reading increments.

Any leg kind of the reference works: prismatic actuators read the leg length coordinate (m),
the revolute actuators of crank legs (R-R-R, R-U-S, R-S-S) read the joint angle (rad: the
encoder's ``dx``, ``offsets`` and ``sigma`` are then in radians, and the reading lies in the
reference's range (centre - pi, centre + pi]), sliders read their carriage coordinate (m).
"""

from __future__ import annotations

import csv
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from mrpgen import description as d
from mrpgen import expr as ex
from mrpgen.errors import NumericalFailure
from mrpgen.reference.pinocchio_ref import PinocchioReference

#: Signs of the paper's plant deviation (L1, L4, LH, LV, k) = nominal + dL * signs (method §8).
PAPER_SIGNS = (1.0, -1.0, -1.0, -1.0, 1.0)


@dataclass
class Encoder:
    """Encoder model shared by all actuators.

    ``read(theta) = round((theta + phase) / dx) * dx - phase + offsets + N(0, sigma^2)`` (no
    rounding when ``dx == 0``). ``phase`` (scalar or per actuator, in [0, dx)) is where the
    encoder's counts sit relative to the joint zero: it changes which true values share a count
    without biasing the readings. ``offsets`` (scalar or per actuator) are zero offsets added
    after quantisation, as is the noise (drawn from ``rng`` on every read).
    """

    dx: float = 0.0
    offsets: np.ndarray | float = 0.0
    sigma: float = 0.0
    rng: np.random.Generator = field(default_factory=lambda: np.random.default_rng(0))
    phase: np.ndarray | float = 0.0

    def read(self, theta: Sequence[float]) -> np.ndarray:
        """Readings of the true joint values ``theta`` (one per actuator)."""
        th = np.asarray(theta, dtype=float)
        ph = np.asarray(self.phase, dtype=float)
        out = np.round((th + ph) / self.dx) * self.dx - ph if self.dx > 0 else th.copy()
        out = out + np.asarray(self.offsets, dtype=float)
        if self.sigma > 0:
            out = out + self.rng.normal(0.0, self.sigma, size=th.shape)
        return out


@dataclass(frozen=True)
class MrpRecord:
    """One measured motion reversal point.

    ``readings``: every actuator's encoder reading at the MRP instant (the only data a real
    machine would give). The other fields are plant-side truth, for diagnostics and tests:
    ``pose`` the true pose, ``theta_true`` the true joint values, ``driver_value`` the driver's
    commanded (true) value, ``plateau`` the driver values of the first and last sample of the
    passive encoder's extremal plateau (``driver_value`` is their mean).
    """

    locked: tuple[str, ...]
    driver: str
    passive: str
    readings: dict[str, float]
    pose: np.ndarray
    kind: str  # 'min' or 'max' of the passive reading
    dx: float
    theta_true: dict[str, float]
    driver_value: float
    plateau: tuple[float, float]
    ok: bool = True


@dataclass(frozen=True)
class SweepFailure:
    """A sweep that produced no record. ``status`` is one of 'projection_failed', 'fk_failed',
    'out_of_stroke', 'no_reversal', 'multiple_reversals'; ``reason`` says what happened."""

    status: str
    reason: str
    ok: bool = False


def find_reversal(values: Sequence[float], hysteresis: float = 0.0
                  ) -> tuple[int, int, str] | str:
    """Locate the one reversal of a sampled signal from the sign change of its increments.

    With ``hysteresis`` h > 0 (noisy encoders), direction changes smaller than h do not count:
    the reversal is the extreme sample, provided the signal rises (falls) by more than h on
    both sides of it, and the extremal plateau is the run of samples within h of it.

    Zero increments (a plateau of equal readings, e.g. from quantisation) are skipped: a reversal
    is a nonzero increment followed, after zero or more zero increments, by one of opposite sign.
    Returns (first, last, kind): the sample indices of the extremal plateau (first == last for
    a strict extremum) and 'min' or 'max'; or 'no_reversal' / 'multiple_reversals'.
    """
    if hysteresis > 0:
        v = np.asarray(values, dtype=float)
        found = []
        for kind, k in (("min", int(np.argmin(v))), ("max", int(np.argmax(v)))):
            depth = (v - v[k]) if kind == "min" else (v[k] - v)
            sides = min(depth[:k].max(), depth[k + 1:].max()) if 0 < k < len(v) - 1 else 0.0
            if sides > hysteresis:
                first = last = k
                while first > 0 and depth[first - 1] <= hysteresis:
                    first -= 1
                while last < len(v) - 1 and depth[last + 1] <= hysteresis:
                    last += 1
                found.append((sides, (first, last, kind)))
        found.sort(reverse=True)
        if not found:
            return "no_reversal"
        if len(found) > 1 and found[1][0] > 10 * hysteresis:
            return "multiple_reversals"  # two clear extrema: not one reversal
        return found[0][1]  # a noise bump near an end of the sweep is not a reversal
    inc = np.diff(np.asarray(values, dtype=float))
    nz = np.flatnonzero(inc)
    signs = np.sign(inc[nz])
    changes = np.flatnonzero(signs[1:] != signs[:-1])
    if len(changes) == 0:
        return "no_reversal"
    if len(changes) > 1:
        return "multiple_reversals"
    c = changes[0]
    first, last = nz[c] + 1, nz[c + 1]  # increment a goes into sample a+1; b leaves sample b
    return int(first), int(last), ("min" if signs[c] < 0 else "max")


def golden_minimum(f, a: float, b: float, rtol: float = 1e-12) -> float:
    """Minimiser of a unimodal f on [a, b] by golden-section search (to rtol relative)."""
    g = (math.sqrt(5.0) - 1.0) / 2.0
    c, e = b - g * (b - a), a + g * (b - a)
    fc, fe = f(c), f(e)
    while b - a > rtol * max(1.0, abs(a)):
        if fc < fe:
            b, e, fe = e, c, fc
            c = b - g * (b - a)
            fc = f(c)
        else:
            a, c, fc = c, e, fe
            e = a + g * (b - a)
            fe = f(e)
    return 0.5 * (a + b)


def paper_plant_params(robot: d.RobotDescription, dL: float = 1e-3,
                       signs: Sequence[float] = PAPER_SIGNS) -> np.ndarray:
    """True parameters of the paper's plant: nominal + dL * signs, in parameter order.

    For the 4RPR (L1, L4, LH, LV, k) this is nominal + (dL, -dL, -dL, -dL, +dL) (docs/method.md §8).
    """
    nominal = robot.nominal_vector()
    if len(signs) != len(nominal):
        raise ValueError(f"{len(signs)} signs for {len(nominal)} parameters "
                         f"({', '.join(robot.parameter_names)})")
    return nominal + dL * np.asarray(signs, dtype=float)


def perturbed_params(robot: d.RobotDescription, scale: float = 1e-3, seed: int = 0
                     ) -> np.ndarray:
    """True parameters of a default plant for any robot: nominal + scale * s_p on every
    parameter with ``calibrate: true`` (s_p = +-1, drawn from ``seed``; 1 mm / 1 mrad at the
    default scale), the others nominal."""
    rng = np.random.default_rng(seed)
    signs = rng.choice([-1.0, 1.0], size=len(robot.parameters))
    mask = np.array([p.calibrate for p in robot.parameters], dtype=float)
    return robot.nominal_vector() + scale * signs * mask


#: Gauge freedoms :func:`in_gauge` knows: rigid motions of the base points, of the platform
#: points (every coordinate a plain parameter), and a uniform scale of every length (unit m),
#: invisible to robots whose encoders all read angles.
GAUGES = ("base", "platform", "scale")


def _rotation(w: np.ndarray) -> np.ndarray:
    """Rotation matrix of a rotation vector (3) or angle (1) (Rodrigues)."""
    if len(w) == 1:
        c, s = math.cos(w[0]), math.sin(w[0])
        return np.array([[c, -s], [s, c]])
    t = float(np.linalg.norm(w))
    K = np.array([[0.0, -w[2], w[1]], [w[2], 0.0, -w[0]], [-w[1], w[0], 0.0]])
    if t == 0.0:
        return np.eye(3)
    return np.eye(3) + math.sin(t) / t * K + (1.0 - math.cos(t)) / t**2 * K @ K


def _point_columns(robot: d.RobotDescription, points) -> list[list[int]]:
    names = list(robot.parameter_names)
    cols = []
    for key, coords in points.items():
        if not all(isinstance(c, ex.Name) for c in coords):
            raise ValueError(f"{robot.name}: point {key} has a coordinate that is not a plain "
                             "parameter: no rigid gauge")
        cols.append([names.index(c.name) for c in coords])
    return cols


def in_gauge(robot: d.RobotDescription, true: Sequence[float], est: Sequence[float],
             held: Sequence[str], gauges: Sequence[str]) -> np.ndarray:
    """The plant's parameters ``true`` moved along the ``gauges`` (of GAUGES) until the
    ``held`` parameters equal the estimate's: the same machine described in the estimate's
    gauge, so ``est - in_gauge(...)`` is the estimation error by value. Gauss-Newton in the
    gauge coordinates (per rigid motion an angle or rotation vector and a translation; a log
    scale); a ValueError when the held coordinates cannot be matched to 1e-12."""
    true, est = np.asarray(true, dtype=float), np.asarray(est, dtype=float)
    names = list(robot.parameter_names)
    idx = [names.index(n) for n in held]
    dim = robot.dim
    nrot = 1 if dim == 2 else 3
    groups = [(g, _point_columns(robot, robot.base_points if g == "base"
                                 else robot.platform_points)) for g in gauges if g != "scale"]
    lengths = [i for i, p in enumerate(robot.parameters) if p.unit == "m"]

    def moved(z: np.ndarray) -> np.ndarray:
        out = true.copy()
        at = 0
        for _g, cols in groups:
            R, t = _rotation(z[at:at + nrot]), z[at + nrot:at + nrot + dim]
            at += nrot + dim
            for c in cols:
                out[c] = R @ true[c] + t
        if "scale" in gauges:
            out[lengths] *= math.exp(z[at])
        return out

    nz = len(groups) * (nrot + dim) + ("scale" in gauges)
    z = np.zeros(nz)
    for _ in range(30):
        r = moved(z)[idx] - est[idx]
        J = np.array([(moved(z + h)[idx] - est[idx] - r) / 1e-7
                      for h in np.eye(nz) * 1e-7]).T.reshape(len(idx), nz)
        step = np.linalg.lstsq(J, -r, rcond=None)[0] if nz else np.zeros(0)
        z = z + step
        if not nz or np.abs(step).max() < 1e-15:
            break
    miss = np.abs(moved(z)[idx] - est[idx]).max() if idx else 0.0
    if not miss <= 1e-12:
        raise ValueError(f"in_gauge: the held parameters {', '.join(held)} cannot be matched "
                         f"along {', '.join(gauges) or 'no gauge'} (off by {miss:.3g})")
    return moved(z)


class Plant:
    """A simulated machine: reference kinematics at ``true_params`` seen through ``encoder``."""

    def __init__(self, robot: d.RobotDescription, true_params, encoder: Encoder | None = None):
        self.robot = robot
        self.ref = PinocchioReference(robot, true_params)
        self.true_params = self.ref.params.copy()
        self.encoder = encoder if encoder is not None else Encoder()
        self.names = robot.actuator_names

    # ---------------------------------------------------------------- helpers
    def project(self, locked: Mapping[int, float], pose: Sequence[float], tol: float = 1e-14,
                max_iter: int = 50) -> np.ndarray | None:
        """Nearest-point (minimum-norm Newton) projection of ``pose`` onto the locked motion."""
        sel = sorted(locked)
        theta = np.zeros(self.ref.m)
        theta[sel] = [locked[k] for k in sel]
        sel += list(range(self.ref.m, self.ref.m + self.ref.npassive))  # passive constraints
        x = np.array(pose, dtype=float)
        for _ in range(max_iter):
            g = self.ref.closure_residual(x, theta)[sel]
            jac = self.ref.closure_jacobian_pose(x, theta)[sel]
            step = -np.linalg.lstsq(jac, g, rcond=None)[0]
            x = x + step
            if np.linalg.norm(step) <= tol * (1.0 + np.linalg.norm(x)):
                return x
        return None

    def _out_of_stroke(self, theta: np.ndarray) -> str | None:
        """None when every sample (rows of ``theta``) lies in every leg's stroke, else why."""
        for k, leg in enumerate(self.robot.legs):
            if leg.stroke:
                lo, hi = float(theta[:, k].min()), float(theta[:, k].max())
                if lo < leg.stroke[0] or hi > leg.stroke[1]:
                    return (f"{leg.actuator} reaches [{lo:.6g}, {hi:.6g}], outside its stroke "
                            f"{list(leg.stroke)}")
        return None

    def _record(self, lock, driver, passive, read, pose, kind, th, t_mid, plateau) -> MrpRecord:
        return MrpRecord(
            locked=tuple(self.names[k] for k in lock), driver=self.names[driver],
            passive=self.names[passive], readings=dict(zip(self.names, map(float, read))),
            pose=np.array(pose), kind=kind, dx=float(self.encoder.dx),
            theta_true=dict(zip(self.names, map(float, th))), driver_value=float(t_mid),
            plateau=(float(plateau[0]), float(plateau[1])))

    # ---------------------------------------------------------------- measurement
    def sweep_mrp(self, locked: Mapping[int, float], driver: int, passive: int,
                  start_pose: Sequence[float], span: float, step: float = 2e-6,
                  refine: bool = True) -> MrpRecord | SweepFailure:
        """Measure the MRP of ``passive`` with ``locked`` held and ``driver`` swept.

        ``locked``: leg index -> TRUE joint value. ``start_pose`` is projected onto the locked
        motion; t0 is the driver's value there, and the driver visits the grid
        t_n = t0 + n * step, n = -N..N, N = round(span / step), each pose solved by the reference
        fk of legs locked + driver from a secant predictor of the two previous poses (from t0
        upwards, then from t0 downwards). At every sample all encoders are read; the MRP is the
        midpoint (by sample index) of the passive encoder's extremal plateau. When that midpoint
        falls between two samples, the driver is set to the mean of their values and the plant is
        solved and read there. With exact encoders (dx = 0, no noise) and ``refine``, the extremum
        is then located by golden-section search on the driver value instead (readings exact to
        rounding). Returns an :class:`MrpRecord` or a :class:`SweepFailure`.
        """
        ref, m = self.ref, self.ref.m
        lock = sorted(locked)
        if len(lock) != ref.dof - 1 or driver in lock or passive in lock or driver == passive \
                or not all(0 <= k < m for k in [*lock, driver, passive]):
            raise ValueError(f"bad scheme: locked={lock}, driver={driver}, passive={passive}")
        subset = [*lock, driver]
        x0 = self.project(locked, start_pose)
        if x0 is None:
            return SweepFailure("projection_failed",
                                "start_pose could not be projected onto the locked motion")
        t0 = float(ref.ik(x0)[driver])
        n_half = int(round(span / step))
        grid = t0 + step * np.arange(-n_half, n_half + 1)
        theta = np.zeros(m)
        theta[lock] = [locked[k] for k in lock]

        def solve(t: float, guess: np.ndarray) -> tuple[np.ndarray, str]:
            theta[driver] = t
            return ref.fk(theta, subset, guess)

        poses = np.empty((len(grid), ref.n_pose))
        poses[n_half] = x0
        for direction in (1, -1):
            prev, before = x0, x0
            for n in range(n_half + direction, n_half + direction * (n_half + 1), direction):
                pose, status = solve(grid[n], 2.0 * prev - before)
                if status != "ok":
                    return SweepFailure("fk_failed", f"fk {status} at {self.names[driver]} = "
                                        f"{grid[n]:.9g} (sample {n} of {len(grid)})")
                poses[n], before, prev = pose, prev, pose
        true_theta = np.array([ref.ik(p) for p in poses])
        bad = self._out_of_stroke(true_theta)
        if bad:
            return SweepFailure("out_of_stroke", f"the sweep leaves the stroke: {bad}")
        readings = np.array([self.encoder.read(t) for t in true_theta])
        noise = self.encoder.sigma
        found = find_reversal(readings[:, passive],
                              hysteresis=self.encoder.dx + 4.0 * noise if noise > 0 else 0.0)
        if isinstance(found, str):
            return SweepFailure(found, f"{found.replace('_', ' ')} of {self.names[passive]} for "
                                f"{self.names[driver]} in [{grid[0]:.9g}, {grid[-1]:.9g}]")
        first, last, kind = found
        mid2 = first + last  # twice the midpoint index
        if self.encoder.dx == 0 and self.encoder.sigma == 0 and refine:
            # exact encoders: locate the extremum itself (golden section on the driver value,
            # Pinocchio fk at every trial), so exact data are exact to rounding, not to step^2
            lo, hi = max(first - 1, 0), min(last + 1, len(grid) - 1)
            sign = 1.0 if kind == "min" else -1.0
            near = {}

            def value(t: float) -> float:
                j = int(np.clip(np.searchsorted(grid, t), lo, hi))
                pose_t, status_t = solve(t, near.get("pose", poses[j]))
                if status_t != "ok":
                    raise NumericalFailure("fk_failed", f"fk {status_t} while refining")
                near["pose"] = pose_t
                return sign * float(ref.ik(pose_t)[passive])

            t_mid = golden_minimum(value, float(grid[lo]), float(grid[hi]))
            pose, status = solve(t_mid, near["pose"])
            if status != "ok":
                return SweepFailure("fk_failed", f"fk {status} at the refined extremum")
            th = ref.ik(pose)
            read = self.encoder.read(th)
        elif mid2 % 2 == 0:
            t_mid = grid[mid2 // 2]
            pose, th, read = poses[mid2 // 2], true_theta[mid2 // 2], readings[mid2 // 2]
        else:
            t_mid = 0.5 * (grid[mid2 // 2] + grid[mid2 // 2 + 1])
            pose, status = solve(t_mid, 0.5 * (poses[mid2 // 2] + poses[mid2 // 2 + 1]))
            if status != "ok":
                return SweepFailure("fk_failed", f"fk {status} at the plateau midpoint")
            th = ref.ik(pose)
            read = self.encoder.read(th)
        return self._record(lock, driver, passive, read, pose, kind, th, t_mid,
                            (grid[first], grid[last]))


    @staticmethod
    def _rate_zero(rate, t: float, h: float) -> float:
        """The driver value near the golden-section minimiser ``t`` where the passive rate
        vanishes (regula falsi, Illinois, in t +- h / 4; ``t`` when no sign change brackets
        it): values locate an extremum to sqrt(eps) only, the rate to rounding, which makes
        the driver reading of an exact record exact too."""
        a, b = t - h / 4, t + h / 4
        fa, fb = rate(a), rate(b)
        if not (np.isfinite(fa) and np.isfinite(fb) and fa * fb < 0):
            return t
        side, c = 0, t
        for _ in range(200):
            last, c = c, (a * fb - b * fa) / (fb - fa)
            if c == last:
                break
            fc = rate(c)
            if fc * fb > 0:
                b, fb = c, fc
                fa, side = (fa / 2 if side == -1 else fa), -1
            elif fc * fa > 0:
                a, fa = c, fc
                fb, side = (fb / 2 if side == 1 else fb), 1
            else:
                return c
            if abs(b - a) <= 4e-16 * max(1.0, abs(c)):
                break
        return c

    def mrp_events(self, locked: Mapping[int, float], driver: int, passive: int,
                   start_pose: Sequence[float], span: float, samples: int = 40
                   ) -> MrpRecord | SweepFailure:
        """The limit of :meth:`sweep_mrp` for an infinitely fine sweep, at ~200 fk solves.

        The driver range t0 +- span is scanned coarsely (``samples`` each way, continuation) to
        bracket the one reversal of the passive joint; golden section locates the true extremum
        t*; with a quantising encoder, bisection then finds the driver values where the passive
        reading leaves its extremal count on either side (the joint value crosses the cell
        boundary), and the record is read at their midpoint. No noise (sigma must be 0).
        """
        if self.encoder.sigma > 0:
            raise ValueError("mrp_events needs a noise-free encoder; use sweep_mrp")
        ref, m = self.ref, self.ref.m
        lock = sorted(locked)
        subset = [*lock, driver]
        x0 = self.project(locked, start_pose)
        if x0 is None:
            return SweepFailure("projection_failed", "start_pose not on the locked motion")
        theta = np.zeros(m)
        theta[lock] = [locked[k] for k in lock]
        solved: dict[float, np.ndarray] = {}

        def pose_at(t: float) -> np.ndarray:
            near = min(solved, key=lambda u: abs(u - t)) if solved else None
            theta[driver] = t
            pose, status = ref.fk(theta, subset, x0 if near is None else solved[near])
            if status != "ok":
                raise NumericalFailure("fk_failed", f"fk {status} at {self.names[driver]} = "
                                       f"{t:.9g}")
            solved[t] = pose
            return pose

        def joint(t: float) -> float:
            return float(ref.ik(pose_at(t))[passive])

        t0 = float(ref.ik(x0)[driver])
        solved[t0] = x0
        h = span / samples
        try:
            grid = [t0]
            for direction in (1, -1):  # continuation outwards from t0
                for n in range(1, samples + 1):
                    grid.append(t0 + direction * n * h)
                    joint(grid[-1])
            grid = sorted(grid)
            values = np.array([joint(t) for t in grid])
            inc = np.sign(np.diff(values))
            changes = np.nonzero(inc[1:] != inc[:-1])[0]
            if len(changes) != 1:
                status = "no_reversal" if len(changes) == 0 else "multiple_reversals"
                return SweepFailure(status, f"{status.replace('_', ' ')} of "
                                    f"{self.names[passive]} for {self.names[driver]} in "
                                    f"[{grid[0]:.9g}, {grid[-1]:.9g}]")
            j = int(changes[0]) + 1
            kind = "min" if inc[j - 1] < 0 else "max"
            sign = 1.0 if kind == "min" else -1.0
            t_star = golden_minimum(lambda t: sign * joint(t), grid[j - 1], grid[j + 1])
            t_star = self._rate_zero(lambda t: ref.scheme_rates(pose_at(t), lock, driver)
                                     [passive], t_star, h)
            t_mid, edges = t_star, (t_star, t_star)
            dx = self.encoder.dx
            if dx > 0:
                ph = float(np.broadcast_to(np.asarray(self.encoder.phase, dtype=float),
                                           (m,))[passive])
                level = round((joint(t_star) + ph) / dx)
                boundary = (level + 0.5 * sign) * dx - ph  # the reading changes beyond this
                edges = []
                for direction in (-1, 1):
                    inside, outside = t_star, None
                    for n in range(1, 4 * samples + 1):
                        t = t_star + direction * n * h / 4
                        if sign * (joint(t) - boundary) >= 0:
                            outside = t
                            break
                        inside = t
                    if outside is None:
                        return SweepFailure("no_reversal", "the extremal count of "
                                            f"{self.names[passive]} does not end within span")
                    for _ in range(60):
                        mid = 0.5 * (inside + outside)
                        if sign * (joint(mid) - boundary) >= 0:
                            outside = mid
                        else:
                            inside = mid
                    edges.append(0.5 * (inside + outside))
                t_mid = 0.5 * (edges[0] + edges[1])
            pose = pose_at(t_mid)
        except NumericalFailure as exc:
            return SweepFailure("fk_failed", str(exc))
        th = ref.ik(pose)
        bad = self._out_of_stroke(th[None, :])
        if bad:
            return SweepFailure("out_of_stroke", f"the MRP is out of stroke: {bad}")
        read = self.encoder.read(th)
        return self._record(lock, driver, passive, read, pose, kind, th, t_mid, edges)


def write_csv(records: Sequence[MrpRecord], path: str | Path,
              robot: d.RobotDescription | None = None) -> None:
    """Write records in the data contract: ``locked`` (names joined by '+'), ``driver``,
    ``passive``, one column per actuator (its reading at the MRP), ``dx``.

    Actuator columns follow ``robot.actuator_names`` when ``robot`` is given, else the readings
    order of the first record. Floats are written as Python's shortest round-trip repr.
    """
    records = list(records)
    if robot is not None:
        names = list(robot.actuator_names)
    elif records:
        names = list(records[0].readings)
    else:
        raise ValueError("write_csv needs a robot to name the columns of an empty record list")
    with open(path, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["locked", "driver", "passive", *names, "dx"])
        for r in records:
            if not r.ok:
                raise TypeError(f"not a record: {r!r}")
            w.writerow(["+".join(r.locked), r.driver, r.passive,
                        *(_fmt(r.readings[n]) for n in names), _fmt(r.dx)])


def _fmt(v: float) -> str:
    return repr(float(v)) if math.isfinite(v) else str(v)
