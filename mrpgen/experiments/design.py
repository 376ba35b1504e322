"""Experiment design for MRP self-calibration of RA-PKM (docs/method.md §4, §8).

For a workspace point P and an actuation scheme (locked legs l, driver j, passive i),
:func:`design_point` finds the pose x at which the platform point of the passive leg is at P and
the NOMINAL model has an MRP of i (F_{l+i}(x) = 0), and returns the locked values
theta_l = ik(x)[l] that make the machine pass through that MRP. It uses only the generated
package (``ik``, ``fk``, ``closure``, ``indicators``, ``indicators_gradient``, ``jacobian_pose``,
``mrp``) and the robot description (platform and base points), so it works for any generated
robot: planar or spatial, frame or point platform (step 1 below is for planar frame platforms;
the others are designed as in "Other robots"). :func:`simulate_dataset` then measures the
designed MRPs on the simulated plant (:mod:`mrpgen.experiments.plant`, Pinocchio at the true
parameters).

Design of one point (P fixed; unknowns x, y, phi):

1. With C = P - R(phi) b (b: the passive leg's platform point) "platform point at P" holds for
   every phi, and F_{l+i} is a function of phi alone. It is sampled at 1 degree over a full
   turn; every sign change is bisected, then polished by Newton on the 3 equations
   {C + R(phi) b - P = 0, F_{l+i}(x) = 0}.
2. Assembly branch: the root nearest ``guess`` (default HOME) in the distance
   |C - C_g|^2 + (L_c wrap(phi - phi_g))^2, L_c the platform size (largest |platform point|);
   it must have every platform point strictly inside the convex hull of the base points
   (docs/method.md §7), else the point is rejected (no silent jump to a far-away MRP). C -> B -> D
   keeps the orientation of HOME for every pose (a pose is a rotation, never a mirror image).
   Roots where the locked legs alone are singular (F vanishes there for every phi of the lock)
   are discarded. For the default point sets of the 4RPR the choice is the "closest" MRP: the
   passive point on the segment from C to its base point, B closest to A2 (paper Fig. 2b);
   :attr:`DesignPoint.kind` says 'min' or 'max' in general.
3. Rejections (:class:`Rejected`, with a reason): no root or no convergence; off the branch; an
   actuator outside its stroke (``pkg.STROKES``); the driver near its own reversal or another
   singularity (normalised driver indicator eta < ``min_driver_indicator``, default 0.1);
   ``pkg.mrp`` from x not confirming x, or zero curvature (not a simple MRP); the extremal
   plateau of the passive reading not fitting between the MRP and the nearest limit of the
   driver's travel (below).

Other robots (spatial, or a point platform): one root, by minimum-norm Newton (pose columns
scaled as below) from the guess moved so that the passive platform point is at P. Spatial frame
platform: on {C + R b - P = 0, F_{l+i} = 0} (4 equations, 6 unknowns: the passive point exactly at
P, the orientation nearest the guess's). Point platform: the pose is fixed by P, so P is only the
start of Newton on {F_{l+i} = 0}: the design pose is the zero of F nearest P (``DesignPoint.P``
stays the requested point; the pose says where the MRP is). The base-hull test of step 2 applies
to planar robots only. The acceptance figures below use the same scaling, L_c times every angle
column (none for a point platform).

Acceptance figures (fields of :class:`DesignPoint`):

* ``driver_indicator`` eta = |det r~_{l+j}| / prod |r~_k|: Hadamard ratio of the locked +
  driver rows of the pose Jacobian with the phi column divided by L_c (all columns lengths);
  1 for orthogonal rows, 0 at the driver's own reversal.
* ``clearance``: driver travel from the MRP to the nearest of (the driver's own reversal,
  another reversal of the passive, a leg leaving its stroke), min over both directions along
  the locked 1-DOF curve (traced by continuation). The largest usable sweep half-range.
* ``curvature`` kappa = d2 theta_i / d theta_j^2 at the MRP: theta_i ~ theta_i* + kappa / 2
  (theta_j - theta_j*)^2, so an encoder of resolution dx shows its extremal count over at most
  +-sqrt(2 dx / |kappa|) of driver travel. The sweep half-range is :meth:`DesignPoint.span` =
  sqrt(2 dx / |kappa|) + margin (margin 5 mm: covers the shift of the true MRP from the nominal
  one, up to 2.8 mm for the paper plant, and leaves samples beyond the plateau). A point is
  accepted when clearance >= span(dx) + margin for the ``dx`` it is designed for (default
  1e-3 m, the coarsest of the paper). The margin is a length: for a revolute (crank) driver it
  is travel of the crank's elbow, margin / |crank| in radians of the driver
  (:attr:`DesignPoint.margin_scale` = 1 / |crank|; 1 for prismatic and slider drivers), and
  travel, clearance and dx are then in radians.

Default point sets of the paper experiment (lock theta1 + theta4; docs/method.md §8;
docs/experiment-design.md). The MRPs of theta2 and theta3 coincide (the driver is at its own
reversal) where the angle A2-C-A3 is 60 degrees, a band through the left half of the
0.5 x 0.5 m base, and the driver travel between them grows towards the right edge, which itself
bounds the points (platform inside the base). Hence the points of B (scheme "drive theta3, watch
theta2") lie right of centre and below the mid-line, and the points of D (scheme "drive theta2,
watch theta3") are their mirror images in the mid-line y = LV / 2 (the robot is symmetric under
that mirror with legs 2 <-> 3 and 1 <-> 4):

* grid: 4 x 4, centre (0.37, 0.16), half-width 0.03 m: x in {0.34, 0.36, 0.38, 0.40},
  y in {0.13, 0.15, 0.17, 0.19} for B;
* circle: 20 points, centre (0.37, 0.16), radius 0.04 m;
* D: the same with y -> 0.5 - y (centre (0.37, 0.34)).

At the nominal parameters every one of these 72 design points is accepted at dx = 1e-3 with
eta >= 0.51, clearance >= 19.6 mm of driver travel, actuator readings in [0.164, 0.462] m
(stroke [0.02, 0.75]) and the platform >= 12.6 mm inside the base rectangle.
"""

from __future__ import annotations

import csv
import dataclasses
import math
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from types import ModuleType

import numpy as np

from mrpgen import description as d
from mrpgen import expr as ex
from mrpgen.errors import MrpgenError
from mrpgen.experiments.plant import Encoder, MrpRecord, Plant
from mrpgen.limits import NotFinite, parse_number
from mrpgen.model.schemes import with_passive

#: Defaults of the acceptance tests (see the module docstring).
MIN_DRIVER_INDICATOR = 0.1
MARGIN = 5e-3  # m of driver travel
DESIGN_DX = 1e-3  # the coarsest encoder resolution of the paper experiment

#: The schemes of the paper experiment (pkg.SCHEMES labels), passive actuator -> label.
PAPER_SCHEMES = {"theta2": "lock theta1+theta4, drive theta3, watch theta2",
                 "theta3": "lock theta1+theta4, drive theta2, watch theta3"}
#: Default point sets of the paper experiment (4RPR, nominal LV = 0.5): passive actuator ->
#: centre of the grid and of the circle of the passive platform point (B for theta2, D for
#: theta3: the mirror image in y = 0.25).
PAPER_CENTER = {"theta2": (0.37, 0.16), "theta3": (0.37, 0.34)}
PAPER_GRID = (4, 0.03)  # n, half-width [m]
PAPER_CIRCLE = (20, 0.04)  # N, radius [m]


@dataclass(frozen=True)
class DesignPoint:
    """An accepted design point: the NOMINAL model has an MRP of ``passive`` at ``pose``.

    ``locked`` maps the locked legs to the values to lock them at; ``theta`` are all actuator
    readings at the MRP (nominal model); ``kind`` is 'min' or 'max' of the passive reading.
    ``driver_indicator``, ``clearance`` (m of driver travel), ``clearance_limit`` (what limits
    it), ``curvature`` (d2 theta_i / d theta_j^2, 1/m): see the module docstring.
    """

    P: np.ndarray
    scheme: int
    label: str
    driver: int
    passive: int
    pose: np.ndarray
    theta: np.ndarray
    locked: dict[int, float]
    kind: str
    curvature: float
    driver_indicator: float
    clearance: float
    clearance_limit: str
    ok: bool = True
    margin_scale: float = 1.0  # driver units per m of margin (crank drivers: 1 / |crank|)

    def span(self, dx: float, margin: float = MARGIN) -> float:
        """Sweep half-range [driver units: m, or rad for a crank driver] for encoder resolution
        ``dx``: sqrt(2 dx / |kappa|) (half the widest possible extremal plateau) + ``margin``
        (a length, times :attr:`margin_scale`)."""
        return math.sqrt(2.0 * dx / abs(self.curvature)) + margin * self.margin_scale


@dataclass(frozen=True)
class Rejected:
    """A point that gives no design point or no record, and why. ``stage``: 'design' or
    'plant' (the plant sweep failed; ``reason`` then starts with the plant's status)."""

    P: np.ndarray
    reason: str
    stage: str = "design"
    ok: bool = False


# ----------------------------------------------------------------------------- point sets

def grid_points(n: int, center: Sequence[float], half_width: float) -> np.ndarray:
    """n x n equidistant grid over the square center +- half_width, rows (x, y); x fastest."""
    if n < 1:
        raise ValueError(f"grid needs n >= 1, got {n}")
    c = np.asarray(center, dtype=float)
    t = np.linspace(-half_width, half_width, n) if n > 1 else np.zeros(1)
    gx, gy = np.meshgrid(c[0] + t, c[1] + t)
    return np.column_stack([gx.ravel(), gy.ravel()])


def circle_points(N: int, center: Sequence[float], radius: float) -> np.ndarray:
    """N points equally spaced on the circle, counter-clockwise from angle 0, rows (x, y)."""
    if N < 1:
        raise ValueError(f"circle needs N >= 1, got {N}")
    a = 2.0 * np.pi * np.arange(N) / N
    return np.asarray(center, dtype=float) + radius * np.column_stack([np.cos(a), np.sin(a)])


def paper_points(kind: str, passive: str = "theta2") -> np.ndarray:
    """Default point set of the paper experiment: ``kind`` 'grid' (4 x 4) or 'circle' (20) of
    the passive platform point of scheme ``PAPER_SCHEMES[passive]`` (B for 'theta2', D for
    'theta3')."""
    if passive not in PAPER_CENTER:
        raise ValueError(f"passive must be one of {sorted(PAPER_CENTER)}, got {passive!r}")
    if kind == "grid":
        return grid_points(PAPER_GRID[0], PAPER_CENTER[passive], PAPER_GRID[1])
    if kind == "circle":
        return circle_points(PAPER_CIRCLE[0], PAPER_CENTER[passive], PAPER_CIRCLE[1])
    raise ValueError(f"kind must be 'grid' or 'circle', got {kind!r}")


#: points of a ``--points`` CSV file at most: each is designed and measured on the plant for
#: every (scheme, watched) pair, ~0.5 s a record, so minutes, not hours (cli.MAX_NEAR_HOME)
MAX_POINTS = 5000


def read_points(path: str | Path, dim: int | None = None) -> np.ndarray:
    """Points from a CSV file with a header naming columns ``x`` and ``y``, and ``z`` for the
    points of a spatial robot (other columns are ignored): rows (x, y) or (x, y, z); ``dim``
    (2 or 3), when given, the coordinates a point must have. At most MAX_POINTS points. Every
    problem is a one-line :class:`MrpgenError` naming the file and line."""
    try:
        with open(path, newline="", encoding="utf-8-sig") as fh:  # a byte-order mark allowed
            rows = []  # (line, fields) of the non-blank rows
            for n, row in enumerate(csv.reader(fh), 1):
                if any(c.strip() for c in row):
                    rows.append((n, row))
                if len(rows) > MAX_POINTS + 1:
                    raise MrpgenError(f"{path}: more than {MAX_POINTS} points: at most "
                                      f"{MAX_POINTS} in one run")
    except OSError as exc:
        raise MrpgenError(f"{path}: cannot read points: {exc.strerror or exc}") from None
    except (UnicodeDecodeError, csv.Error) as exc:
        raise MrpgenError(f"{path}: not a CSV text file: {exc}") from None
    if not rows:
        raise MrpgenError(f"{path}: empty file (expected a header 'x,y' and one point a line)")
    line, header = rows[0]
    names = [c.strip().lower() for c in header]
    if "x" not in names or "y" not in names:
        raise MrpgenError(f"{path}:{line}: the header must name columns 'x' and 'y', got "
                          f"{','.join(header)!r}")
    twice = [c for c in ("x", "y", "z") if names.count(c) > 1]
    if twice:
        raise MrpgenError(f"{path}:{line}: the header names column {twice[0]!r} twice")
    cols = [names.index(c) for c in ("x", "y", "z") if c in names]
    if dim is not None and len(cols) != dim:
        raise MrpgenError(f"{path}:{line}: the points of a {'planar' if dim == 2 else 'spatial'}"
                          f" robot are rows ({', '.join('xyz'[:dim])}); the header names "
                          f"{', '.join('xyz'[:len(cols)])}")
    what = "x and y" if len(cols) == 2 else "x, y and z"
    out = []
    for line, row in rows[1:]:
        if len(row) != len(header):
            raise MrpgenError(f"{path}:{line}: {len(row)} fields, the header has {len(header)}")
        p = []
        for i in cols:  # spaces and tabs around a field stripped, as in a measurement CSV
            try:
                p.append(parse_number(row[i].strip(" \t")))
            except NotFinite:
                raise MrpgenError(f"{path}:{line}: column {'xyz'[cols.index(i)]}: {what} must "
                                  f"be finite, got {row[i].strip()[:40]!r}") from None
            except ValueError:
                raise MrpgenError(f"{path}:{line}: column {'xyz'[cols.index(i)]}: {what} must "
                                  f"be plain decimal numbers, got {row[i].strip()[:40]!r}"
                                  ) from None
        out.append(tuple(p))
    if not out:
        raise MrpgenError(f"{path}: no points after the header")
    return np.array(out)


# ----------------------------------------------------------------------------- design

def scheme_index(pkg: ModuleType, scheme: int | str) -> int:
    """Index into ``pkg.SCHEMES`` of a scheme given by index or by label."""
    labels = [s.label for s in pkg.SCHEMES]
    if isinstance(scheme, str):
        if scheme not in labels:
            raise ValueError(f"no scheme {scheme!r} (schemes: {'; '.join(labels)})")
        return labels.index(scheme)
    if not 0 <= int(scheme) < len(labels):
        raise ValueError(f"scheme {scheme} outside 0..{len(labels) - 1}")
    return int(scheme)


def design_point(pkg: ModuleType, robot: d.RobotDescription, scheme: int | str,
                 P: Sequence[float], params: Sequence[float] | None = None,
                 guess: Sequence[float] | None = None, *, k: int = 0, dx: float = DESIGN_DX,
                 margin: float = MARGIN, min_driver_indicator: float = MIN_DRIVER_INDICATOR,
                 max_length: float = 4.0) -> DesignPoint | Rejected:
    """The locked values for which the model at ``params`` (default nominal) has an MRP of
    passive actuator ``SCHEMES[scheme].passive[k]`` with its platform point at ``P``.

    ``guess`` (default ``pkg.HOME``) selects the assembly branch: the MRP pose nearest to it,
    which must have the platform inside the base polygon. ``dx`` (the encoder resolution the
    point must serve), ``margin`` and ``min_driver_indicator`` set the acceptance tests (module
    docstring); ``max_length`` bounds the platform motion traced for the clearance (m).
    Returns a :class:`DesignPoint` or a :class:`Rejected`.
    """
    return design_points(pkg, robot, scheme, [P], params, guess, k=k, dx=dx, margin=margin,
                         min_driver_indicator=min_driver_indicator, max_length=max_length)[0]


def design_points(pkg: ModuleType, robot: d.RobotDescription, scheme: int | str,
                  Ps: Sequence[Sequence[float]], params: Sequence[float] | None = None,
                  guess: Sequence[float] | None = None, *, k: int = 0, dx: float = DESIGN_DX,
                  margin: float = MARGIN, min_driver_indicator: float = MIN_DRIVER_INDICATOR,
                  max_length: float = 4.0) -> list[DesignPoint | Rejected]:
    """:func:`design_point` of every point of ``Ps`` (same scheme and options), one result
    per point: the same tests point by point, the clearance traces of all the points that
    reach that test at once (:func:`_clearances`, vectorised over the points)."""
    idx = scheme_index(pkg, scheme)
    sc = pkg.SCHEMES[idx]
    p = np.asarray(pkg.NOMINAL if params is None else params, dtype=float)
    pre = [_design_before_clearance(pkg, robot, idx, P, p, guess, k, dx, min_driver_indicator)
           for P in Ps]
    todo = [j for j, r in enumerate(pre) if isinstance(r, _Pending)]
    found = _clearances(pkg, sc, sc.passive[k], sc.indicators[k], [pre[j].x for j in todo],
                        p, pre[todo[0]].scale if todo else None, max_length=max_length)
    for j, (clearance, limit) in zip(todo, found):
        pre[j] = _accept(pkg, robot, pre[j], clearance, limit, dx, margin)
    return pre


@dataclass(frozen=True)
class _Pending:
    """A design point that passed every test but the clearance (:func:`_accept`)."""

    scheme: int
    k: int
    P: np.ndarray
    x: np.ndarray
    theta: np.ndarray
    p: np.ndarray
    kappa: float
    eta: float
    reject: object  # reason -> Rejected
    scale: np.ndarray  # _Geometry.scale at p


def _design_before_clearance(pkg: ModuleType, robot: d.RobotDescription, idx: int,
                             P: Sequence[float], p: np.ndarray, guess, k: int, dx: float,
                             min_driver_indicator: float) -> _Pending | Rejected:
    """Every test of :func:`design_point` before the clearance."""
    sc = pkg.SCHEMES[idx]
    passive, subset, driver = sc.passive[k], sc.indicators[k], sc.driver
    P = np.asarray(P, dtype=float)
    if P.shape != (robot.dim,) or not np.all(np.isfinite(P)) or not dx >= 0:
        raise ValueError(f"P must be a finite point ({', '.join('xyz'[:robot.dim])}) and "
                         f"dx >= 0, got P = {P}, dx = {dx}")
    g = np.asarray(pkg.HOME if guess is None else guess, dtype=float)
    here = f"{robot.actuator_names[passive]} at P = {_point_text(P)}"

    def reject(reason: str) -> Rejected:
        return Rejected(P, f"{here}: {reason}")

    geo = _Geometry(robot, p)
    b = robot.platform_point(robot.legs[passive].platform, p)
    if geo.planar_frame:
        roots = _poses_at(pkg, subset, P, b, p, g[2])
    else:
        roots = _poses_near(pkg, robot, subset, P, b, p, g, geo.scale)
    if not roots:
        legs = "+".join(robot.actuator_names[q] for q in pkg.SUBSETS[subset])
        if robot.platform_type == "point":
            return reject(f"no pose near P with F({legs}) = 0 (Newton from P did not "
                          "converge)")
        where = "over a full turn" if geo.planar_frame else "near the guess orientation"
        return reject(f"no pose with {robot.legs[passive].platform} = P and F({legs}) = 0 "
                      f"(no root {where}, or Newton did not converge)")
    roots = [x for x in roots if geo.lock_regular(pkg, sc, x) > 1e-8]  # else F = 0 by the lock
    if not roots:
        return reject("F = 0 only where the locked legs are singular")
    x = min(roots, key=lambda x: geo.distance(x, g))
    if not geo.inside(x):
        return reject(f"off the assembly branch: the MRP pose nearest the guess, "
                      f"{np.array2string(x, precision=4)}, has the platform outside the base "
                      f"polygon ({len(roots)} MRP pose(s) in all)")
    theta = pkg.ik(x, p)
    bad = _out_of_strokes(pkg, robot, theta)
    if bad:
        return reject(bad)
    eta = geo.driver_indicator(pkg, sc, x)
    if eta < min_driver_indicator:
        return reject(f"driver {robot.actuator_names[driver]} near its own reversal or a "
                      f"singularity: normalised indicator {eta:.3g} < {min_driver_indicator:g}")
    res = pkg.mrp(idx, theta, guess=x, params=p, k=k)
    if not res.ok or np.max(np.abs(res.x - x)) > 1e-9 or abs(res.theta[passive]
                                                              - theta[passive]) > 1e-9:
        what = pkg.STATUS[res.status] if not res.ok else f"converged to {np.round(res.x, 9)}"
        return reject(f"not a simple MRP: pkg.mrp from the design pose: {what}")
    kappa = _curvature(pkg, sc, passive, x, theta, p)
    if not math.isfinite(kappa):
        return reject(f"fk of the locked legs + driver {robot.actuator_names[driver]} fails "
                      "within +-0.1 mm of driver travel from the MRP (driver at a reversal)")
    if not abs(kappa) > 1e-6:
        return reject(f"not a simple MRP: d2 {robot.actuator_names[passive]} / d "
                      f"{robot.actuator_names[driver]}^2 = {kappa:.3g}")
    return _Pending(idx, k, P, np.asarray(x), theta, p, kappa, eta, reject, geo.scale)


def _out_of_strokes(pkg: ModuleType, robot: d.RobotDescription, theta) -> str:
    """The stroke test's rejection text ('' when every reading is inside its stroke)."""
    bad = [f"{robot.actuator_names[q]} = {theta[q]:.6g} outside [{lo:g}, {hi:g}]"
           for q, (lo, hi) in enumerate(pkg.STROKES) if not lo <= theta[q] <= hi]
    return "stroke: " + "; ".join(bad) if bad else ""


def _with_clearance(pkg, robot, scheme: int, k: int, P, x, theta, p, scale_cols, kappa: float,
                    eta: float, dx: float, margin: float, max_length: float, reject
                    ) -> DesignPoint | Rejected:
    """The last acceptance test of one design point (:func:`_accept`)."""
    sc = pkg.SCHEMES[scheme]
    (clearance, limit), = _clearances(pkg, sc, sc.passive[k], sc.indicators[k], [x], p,
                                      scale_cols, max_length=max_length)
    return _accept(pkg, robot, _Pending(scheme, k, P, x, theta, p, kappa, eta, reject,
                                        scale_cols), clearance, limit, dx, margin)


def _accept(pkg, robot, pt: _Pending, clearance: float, limit: str, dx: float,
            margin: float) -> DesignPoint | Rejected:
    """The last acceptance test of every design point, room for the sweep (the driver's
    clearance along the locked curve against the plateau at dx plus two margins), and the
    accepted point."""
    sc = pkg.SCHEMES[pt.scheme]
    passive, driver = sc.passive[pt.k], sc.driver
    scale, unit = _driver_scale(robot, driver, pt.p)
    need = math.sqrt(2.0 * dx / abs(pt.kappa)) + 2.0 * margin * scale
    if clearance < need:
        return pt.reject(f"driver {robot.actuator_names[driver]} too close to a limit: "
                         f"{clearance * 1e3:.3g} {unit} of travel to {limit}, a sweep at dx = "
                         f"{dx:g} needs {need * 1e3:.3g} {unit} (plateau + 2 x margin)")
    theta = pt.theta
    return DesignPoint(P=pt.P, scheme=pt.scheme, label=sc.label, driver=driver,
                       passive=passive, pose=pt.x, theta=theta,
                       locked={q: float(theta[q]) for q in sc.locked},
                       kind="min" if pt.kappa > 0 else "max", curvature=pt.kappa,
                       driver_indicator=pt.eta, clearance=clearance, clearance_limit=limit,
                       margin_scale=scale)


def _driver_scale(robot: d.RobotDescription, driver: int, p: np.ndarray) -> tuple[float, str]:
    """(driver units per m of margin, unit of 1e-3 driver units): a crank driver's margin is
    travel of its elbow, 1 / |crank| rad per m."""
    leg = robot.legs[driver]
    if leg.kind != "crank":
        return 1.0, "mm"
    env = robot.values(p)
    return 1.0 / math.hypot(*(ex.evaluate(c, env) for c in leg.crank)), "mrad"


class _Geometry:
    """Base polygon (planar robots), platform points and the length scale L_c at params;
    ``scale`` divides the pose columns so that all are lengths (angles times L_c)."""

    def __init__(self, robot: d.RobotDescription, params: np.ndarray):
        self.robot = robot
        self.params = params
        self.planar_frame = robot.space == "planar" and robot.platform_type == "frame"
        self.platform = np.array([robot.platform_point(n, params) for n in robot.platform_points])
        self.length = float(max(np.linalg.norm(self.platform, axis=1).max(), 1e-9))
        npose, dim = len(robot.pose_names), robot.dim
        self.scale = np.array([1.0] * dim + [self.length] * (npose - dim))
        self.hull = (_convex_hull(np.array([robot.base_point(n, params)
                                            for n in robot.base_points]))
                     if robot.space == "planar" else np.zeros((0, 2)))

    def points(self, x: np.ndarray) -> np.ndarray:
        """All platform points in the base frame at pose x."""
        rot = d.platform_rotation(self.robot, x)
        return x[:self.robot.dim] + self.platform @ rot.T

    def margin(self, x: np.ndarray) -> float:
        """Smallest distance of a platform point inside the base hull (negative: outside;
        +inf when the base points span no polygon, and for spatial robots: no hull test)."""
        h = self.hull
        if len(h) < 3:
            return math.inf
        edges = np.roll(h, -1, axis=0) - h
        normals = np.column_stack([-edges[:, 1], edges[:, 0]])  # inward for a CCW hull
        normals /= np.linalg.norm(normals, axis=1)[:, None]
        dist = self.points(x) @ normals.T - np.sum(h * normals, axis=1)
        return float(dist.min())

    def inside(self, x: np.ndarray) -> bool:
        return self.margin(x) > 0.0

    def distance(self, x: np.ndarray, g: np.ndarray) -> float:
        """Pose distance with the angle differences (wrapped) times L_c."""
        dim = self.robot.dim
        dang = (x[dim:] - g[dim:] + math.pi) % (2.0 * math.pi) - math.pi
        return float(np.linalg.norm(np.append(x[:dim] - g[:dim], self.length * dang)))

    def _rows(self, pkg: ModuleType, x: np.ndarray, rows: list[int]) -> np.ndarray:
        """The rows of legs ``rows`` and every passive constraint row (lower mobility)."""
        jac = np.asarray(pkg.jacobian_pose(x, pkg.ik(x, self.params), self.params))
        return jac.reshape(-1, pkg.NPOSE)[with_passive(pkg, rows)] / self.scale

    def lock_regular(self, pkg: ModuleType, sc, x: np.ndarray) -> float:
        """Smallest / largest singular value of the locked rows (scaled as below): 0 where the
        locked legs alone are singular (then every F_{l+i} vanishes, with no MRP)."""
        sv = np.linalg.svd(self._rows(pkg, x, list(sc.locked)), compute_uv=False)
        return float(sv[-1] / sv[0]) if sv[0] > 0 else 0.0

    def driver_indicator(self, pkg: ModuleType, sc, x: np.ndarray) -> float:
        """Hadamard ratio of the locked + driver rows, phi column divided by L_c."""
        jac = self._rows(pkg, x, list(pkg.SUBSETS[sc.driver_subset]))
        return float(abs(np.linalg.det(jac)) / np.prod(np.linalg.norm(jac, axis=1)))


def _convex_hull(pts: np.ndarray) -> np.ndarray:
    """Counter-clockwise convex hull (Andrew's monotone chain) of 2-D points."""
    pts = sorted(map(tuple, pts))
    if len(pts) < 3:
        return np.array(pts)

    def half(seq):
        out: list = []
        for q in seq:
            while len(out) >= 2 and ((out[-1][0] - out[-2][0]) * (q[1] - out[-2][1])
                                     - (out[-1][1] - out[-2][1]) * (q[0] - out[-2][0])) <= 0:
                out.pop()
            out.append(q)
        return out[:-1]

    return np.array(half(pts) + half(list(reversed(pts))))


def _rot(phi: float, b: np.ndarray) -> np.ndarray:
    c, s = math.cos(phi), math.sin(phi)
    return np.array([c * b[0] - s * b[1], s * b[0] + c * b[1]])


def _nan_rows(a: np.ndarray) -> np.ndarray:
    """Rows of a batch kernel's output with a non-finite entry: the scalar kernel gives all
    nan there (a math error), so the batch paths set them all nan."""
    return ~np.all(np.isfinite(a), axis=1)


def _scan(pkg: ModuleType, subset: int, P: np.ndarray, b: np.ndarray, p: np.ndarray,
          phis: np.ndarray) -> list[float]:
    """F_subset at the poses C = P - R(phi) b of every phi: all at once by the package's batch
    kernel when it has one (the scalar kernel's numbers, row by row), else one by one."""
    cos, sin = np.cos(phis), np.sin(phis)  # as _rot, entry by entry
    poses = np.column_stack([P[0] - (cos * b[0] - sin * b[1]),
                             P[1] - (sin * b[0] + cos * b[1]), phis])
    batch = getattr(getattr(pkg, "MODEL", None), "indicators_batch", None)
    if not callable(batch):
        return [float(pkg.indicators(x, p)[subset]) for x in poses]
    with np.errstate(all="ignore"):
        F = np.asarray(batch(poses, np.asarray(p, dtype=float)[None]), dtype=float)
    F[_nan_rows(F)] = np.nan
    return F[:, subset].tolist()


def _poses_at(pkg: ModuleType, subset: int, P: np.ndarray, b: np.ndarray, p: np.ndarray,
              phi0: float, samples: int = 360) -> list[np.ndarray]:
    """All poses with C + R(phi) b = P and F_subset = 0: sign changes of F over a full turn of
    phi (from phi0 - pi), bisected, then Newton on the 3 equations. Unconverged roots are
    dropped."""

    def pose(phi: float) -> np.ndarray:
        return np.array([*(P - _rot(phi, b)), phi])

    def f(phi: float) -> float:
        return float(pkg.indicators(pose(phi), p)[subset])

    phis = phi0 + np.linspace(-math.pi, math.pi, samples + 1)
    vals = _scan(pkg, subset, P, b, p, phis)
    roots = []
    for a, fa, c, fc in zip(phis[:-1], vals[:-1], phis[1:], vals[1:]):
        if fa == 0.0:
            roots.append(a)
            continue
        if not fa * fc < 0.0:  # no sign change (or a leg cannot reach: NaN)
            continue
        for _ in range(60):
            mid = 0.5 * (a + c)
            fm = f(mid)
            if fm == 0.0 or mid in (a, c):
                a = c = mid
                break
            a, fa, c = (mid, fm, c) if fa * fm > 0 else (a, fa, mid)
        roots.append(0.5 * (a + c))
    out = []
    for phi in roots:
        x = pose(phi)
        for _ in range(10):
            F, dFdx, _ = pkg.indicators_gradient(subset, x, p)
            rb = _rot(x[2], b)
            res = np.array([x[0] + rb[0] - P[0], x[1] + rb[1] - P[1], F[subset]])
            jac = np.array([[1.0, 0.0, -rb[1]], [0.0, 1.0, rb[0]], dFdx])
            try:
                step = np.linalg.solve(jac, -res)
            except np.linalg.LinAlgError:
                break
            x = x + step
            if np.max(np.abs(step)) <= 1e-15 * max(1.0, np.max(np.abs(x))):
                out.append(x)
                break
    return out


def _point_text(P: np.ndarray) -> str:
    return "(" + ", ".join(f"{v:.6g}" for v in P) + ")"


def _poses_near(pkg: ModuleType, robot: d.RobotDescription, subset: int, P: np.ndarray,
                b: np.ndarray, p: np.ndarray, guess: np.ndarray, scale: np.ndarray,
                max_iter: int = 40) -> list[np.ndarray]:
    """The MRP pose near the guess (robots other than planar frames): minimum-norm Newton
    (columns scaled by ``scale``) from the guess moved so that the passive platform point is
    at P, on {C + R b - P = 0, F_subset = 0} for a frame platform (orientation free: 4
    equations in 6 unknowns, the solution nearest the guess's orientation), on {F_subset = 0}
    alone for a point platform (its pose is fixed by P, so P is only the start: the MRP is the
    zero of F nearest P). Returns [pose] or [] when Newton does not converge."""
    dim = robot.dim
    frame = robot.platform_type == "frame"
    x = np.array(guess, dtype=float)
    x[:dim] = P - d.platform_rotation(robot, x) @ b

    def equations(x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        F, dFdx, _ = pkg.indicators_gradient(subset, x, p)
        if robot.npassive:  # lower mobility: P only starts Newton on {F = 0, h = 0}
            th = pkg.ik(x, p)
            h = np.asarray(pkg.closure(x, th, p))[robot.m:]
            H = np.asarray(pkg.jacobian_pose(x, th, p)).reshape(-1, len(x))[robot.m:]
            return np.append(F[subset], h), np.vstack([dFdx, H])
        if not frame:
            return np.array([F[subset]]), np.asarray(dFdx)[None, :]
        rows = [np.hstack([np.eye(dim), np.zeros((dim, len(x) - dim))])]
        for j in range(dim, len(x)):  # d(R b)/d(angle j) by central differences
            e = np.zeros(len(x))
            e[j] = 1e-7
            rows[0][:, j] = (d.platform_rotation(robot, x + e)
                             - d.platform_rotation(robot, x - e)) @ b / 2e-7
        res = np.append(x[:dim] + d.platform_rotation(robot, x) @ b - P, F[subset])
        return res, np.vstack([rows[0], dFdx])

    step = np.full(len(x), np.inf)
    for _ in range(max_iter):
        res, jac = equations(x)
        if not np.all(np.isfinite(res)) or not np.all(np.isfinite(jac)):
            return []
        step = -np.linalg.lstsq(jac / scale, res, rcond=None)[0] / scale
        x = x + step
        if np.max(np.abs(step)) <= 1e-15 * max(1.0, np.max(np.abs(x))):
            return [x]
    # rounding may keep the last steps above 1e-15 relative: accept a settled iterate
    return [x] if np.max(np.abs(step)) <= 1e-12 * max(1.0, np.max(np.abs(x))) else []


def _curvature(pkg: ModuleType, sc, passive: int, x: np.ndarray, theta: np.ndarray,
               p: np.ndarray, tau: float = 1e-4) -> float:
    """d2 theta_passive / d theta_driver^2 at the MRP, central difference of +-tau in the
    driver (fk of locked + driver from x); nan when fk fails."""
    select = sorted([*sc.locked, sc.driver])
    vals = []
    for t in (-tau, tau):
        th = np.array(theta, dtype=float)
        th[sc.driver] += t
        res = pkg.fk(th, select, x, p)
        if not res.ok:
            return math.nan
        vals.append(pkg.ik(res.x, p)[passive])
    return (vals[0] + vals[1] - 2.0 * theta[passive]) / tau**2


#: _clearances: from this many points on, the package's batch kernels (pkg.MODEL), below it a
#: loop over its scalar functions (numpy's per-call cost; both give the same numbers)
CLEARANCE_BATCH_MIN = 8


class _CurveKernels:
    """What the clearance trace evaluates, for many poses at once (rows): the locked rows'
    residual and Jacobian, the readings and the indicators. From the package's batch kernels
    (``pkg.MODEL``) when it has them and the rows are many, else row by row from its scalar
    functions (the C-backed package, chain legs). A batch row with a non-finite entry is all
    nan, as a scalar kernel's math error is."""

    def __init__(self, pkg: ModuleType, p: np.ndarray, rows: int, sel: list[int],
                 scale: np.ndarray):
        model = getattr(pkg, "MODEL", None)
        self.batch = (rows >= CLEARANCE_BATCH_MIN and model is not None
                      and all(callable(getattr(model, n, None)) for n in
                              ("closure_and_jacobian_batch", "ik_batch", "indicators_batch")))
        self.pkg, self.model, self.p, self.scale = pkg, model, p, scale
        self.sel = np.asarray(sel, dtype=int)

    def locked_rows(self, X: np.ndarray, T: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(g (B, nl), scaled Jacobian (B, nl, npose)) of the locked rows at poses X."""
        npose, B = self.pkg.NPOSE, len(X)
        if self.batch:
            with np.errstate(all="ignore"):
                g, J = self.model.closure_and_jacobian_batch(X, T, self.p[None])
            g = np.asarray(g, dtype=float).reshape(B, -1)
            J = np.asarray(J, dtype=float).reshape(B, -1)
            bad = _nan_rows(g) | _nan_rows(J)
            g[bad], J[bad] = np.nan, np.nan
        elif B == 1:
            g, J = self.pkg.closure_and_jacobian(X[0], T[0], self.p)
            g, J = np.asarray(g, dtype=float)[None], np.asarray(J, dtype=float)[None]
        else:
            out = [self.pkg.closure_and_jacobian(x, t, self.p) for x, t in zip(X, T)]
            g = np.array([o[0] for o in out], dtype=float).reshape(B, -1)
            J = np.array([o[1] for o in out], dtype=float).reshape(B, -1)
        return g[:, self.sel], J.reshape(B, -1, npose)[:, self.sel] / self.scale

    def ik(self, X: np.ndarray) -> np.ndarray:
        if not len(X):
            return np.zeros((0, self.pkg.M))
        if self.batch:
            with np.errstate(all="ignore"):
                th = np.asarray(self.model.ik_batch(X, self.p[None]), dtype=float)
            th = th.reshape(len(X), -1)
            th[_nan_rows(th)] = np.nan
            return th
        return np.array([self.pkg.ik(x, self.p) for x in X], dtype=float).reshape(len(X), -1)

    def indicators(self, X: np.ndarray) -> np.ndarray:
        """Every indicator at every row (B, n_subsets)."""
        if not len(X):
            return np.zeros((0, len(self.pkg.SUBSETS)))
        if self.batch:
            with np.errstate(all="ignore"):
                F = np.asarray(self.model.indicators_batch(X, self.p[None]), dtype=float)
            F = F.reshape(len(X), -1)
            F[_nan_rows(F)] = np.nan
            return F
        return np.array([self.pkg.indicators(x, self.p) for x in X],
                        dtype=float).reshape(len(X), -1)


def _min_norm_steps(a: np.ndarray, g: np.ndarray) -> np.ndarray:
    """Row by row the minimum-norm Newton step -a^T (a a^T)^-1 g (the locked rows have full
    rank off a lock; where a a^T is singular, -pinv(a) g by least squares)."""
    aT = a.transpose(0, 2, 1)
    try:
        return -(aT @ np.linalg.solve(a @ aT, g[..., None]))[..., 0]
    except np.linalg.LinAlgError:
        out = np.empty((len(a), a.shape[2]))
        for r in range(len(a)):
            try:
                y = np.linalg.solve(a[r:r + 1] @ np.swapaxes(a[r:r + 1], 1, 2),
                                    g[r:r + 1, :, None])
                out[r] = -(np.swapaxes(a[r:r + 1], 1, 2) @ y)[0, :, 0]
            except np.linalg.LinAlgError:
                out[r] = -np.linalg.lstsq(a[r], g[r], rcond=None)[0]
        return out


def _clearances(pkg: ModuleType, sc, passive: int, subset: int, X0, p: np.ndarray,
                scale: np.ndarray, h: float = 2e-3, max_length: float = 4.0
                ) -> list[tuple[float, str]]:
    """Per MRP x0 of ``X0``: the driver travel from x0 to the nearest limit along the locked
    curve, and the limit.

    The curve {g_l = 0} is traced both ways by predictor (tangent = null vector of the locked
    rows in coordinates (position, L_c times angles)) and minimum-norm Newton corrector, steps
    of ``h``, up to ``max_length``. A side ends where the driver indicator changes sign (the
    driver's own reversal, located by bisection), where the passive indicator changes sign
    again (another reversal of the passive), or before a sample with an actuator outside its
    stroke. Every point's two sides are traced at once, vectorised over the points (each row
    takes the steps it would take alone).
    """
    X0 = np.asarray(X0, dtype=float).reshape(-1, pkg.NPOSE)
    n = len(X0)
    if not n:
        return []
    names = pkg.ACTUATORS
    j, drv = sc.driver, sc.driver_subset
    lo, hi = np.asarray(pkg.STROKES, dtype=float).T
    kern = _CurveKernels(pkg, p, 2 * n, with_passive(pkg, list(sc.locked)), scale)
    theta0 = kern.ik(X0)

    def project(X, T):
        """(X on the curve, the scaled locked rows at each row's last iterate, converged)
        by minimum-norm Newton, row by row (a converged row takes no further step)."""
        A = None  # the first iteration has every row: X and A are then its own arrays
        ok = np.zeros(len(X), bool)
        act = np.arange(len(X))
        for _ in range(30):
            whole = len(act) == len(X)  # every row still iterating: no gather / scatter
            Xa, Ta = (X, T) if whole else (X[act], T[act])
            g, a = kern.locked_rows(Xa, Ta)
            step = _min_norm_steps(a, g) / scale
            Xa = Xa + step
            conv = (np.abs(step).max(axis=1)
                    <= 1e-14 * np.maximum(1.0, np.abs(Xa).max(axis=1)))
            if whole:
                X, A = Xa, a
            else:
                X[act], A[act] = Xa, a
            if conv.all():
                ok[act] = True
                break
            ok[act[conv]] = True
            act = act[~conv]
        return X, A, ok

    def tangent(a):
        return np.linalg.svd(a)[2][:, -1, :]

    def bisect(XA, XB, T, which):
        """Row by row the point between two curve samples where the indicator ``which[r]``
        changes sign (50 halvings, or fewer where the projection fails)."""
        def F(X, w):
            return kern.indicators(X)[np.arange(len(X)), w]

        XA, XB = XA.copy(), XB.copy()
        fa = F(XA, which)
        act = np.arange(len(XA))
        for _ in range(50):
            if not len(act):
                break
            xm, _, ok = project(0.5 * (XA[act] + XB[act]), T[act])
            act, xm = act[ok], xm[ok]
            fm = F(xm, which[act])
            up = fa[act] * fm > 0
            XA[act[up]], fa[act[up]] = xm[up], fm[up]
            XB[act[~up]] = xm[~up]
        return 0.5 * (XA + XB)

    a0 = kern.locked_rows(X0, theta0)[1]
    t0 = tangent(a0)
    travel = np.zeros(2 * n)
    limits = [""] * (2 * n)
    # the state of the rows still tracing, compacted when some end: rows 0..n-1 trace one
    # side, n..2n-1 the other
    act = np.arange(2 * n)
    X, A, T, Tprev = np.vstack([X0, X0]), np.vstack([a0, a0]), np.vstack([theta0, theta0]), \
        np.vstack([t0, -t0])
    # f_pas: the passive indicator at each row's last sample, nan before the first step (no
    # sign change to see then: nan * F < 0 is false)
    f_drv, f_pas = np.tile(kern.indicators(X0)[:, drv], 2), np.full(2 * n, np.nan)
    trav, th0j = np.zeros(2 * n), T[:, j].copy()
    pending = []  # (rows, x before, x after, indicator) of the sign changes, bisected at the end
    for _ in range(int(max_length / h)):
        if not len(act):
            break
        t = tangent(A)
        flip = np.sum(t * Tprev, axis=1) < 0
        if flip.any():
            t[flip] = -t[flip]
        xn, an, ok = project(X + h * t / scale, T)
        th, F = kern.ik(xn), kern.indicators(xn)
        out = ~((lo <= th) & (th <= hi))
        stroke = out.any(axis=1)
        rev_d = ~stroke & (F[:, drv] * f_drv < 0)
        rev_p = ~stroke & ~rev_d & (F[:, subset] * f_pas < 0)
        end = ~ok | stroke | rev_d | rev_p
        if end.any():
            for i in np.flatnonzero(end):
                r = int(act[i])
                travel[r] = trav[i]
                if not ok[i]:
                    limits[r] = "a failure of the curve continuation"
                elif stroke[i]:
                    limits[r] = f"the stroke of {names[int(np.argmax(out[i]))]}"
                else:
                    which, limits[r] = ((drv, f"the reversal of the driver {names[j]}")
                                        if rev_d[i] else
                                        (subset, f"another reversal of {names[passive]}"))
                    pending.append((r, X[i], xn[i], which))
            go = ~end
            act, xn, an, t, th, F = act[go], xn[go], an[go], t[go], th[go], F[go]
            T, f_drv, trav, th0j = T[go], f_drv[go], trav[go], th0j[go]
        f_pas = F[:, subset]
        X, A, Tprev = xn, an, t
        trav = np.maximum(trav, np.abs(th[:, j] - th0j))
    for i, r in enumerate(act):
        travel[r] = trav[i]
        limits[r] = f"the end of the trace ({max_length:g} m of platform motion)"
    if pending:
        rows = np.array([q[0] for q in pending])
        xb = bisect(np.array([q[1] for q in pending]), np.array([q[2] for q in pending]),
                    theta0[rows % n], np.array([q[3] for q in pending]))
        travel[rows] = np.abs(kern.ik(xb)[:, j] - theta0[rows % n, j])
    return [min((float(travel[i]), limits[i]), (float(travel[i + n]), limits[i + n]))
            for i in range(n)]


# ----------------------------------------------------------------------------- any robot

#: Defaults of :func:`designs_near_home` (docs/experiment-design.md, "mrpgen simulate").
HOME_POSITION_BOX = 0.25  # +- this fraction of the base size R_b around HOME (positions)
HOME_ANGLE_BOX = 0.3  # +- rad around HOME (orientation coordinates)
SPATIAL_MIN_DRIVER_INDICATOR = 0.05  # 6 rows: as identify's spatial candidates
HOME_TRIES = 40  # random poses tried per requested MRP before giving up on a scheme
HOME_MAX_LENGTH = 0.25  # m of platform motion traced for the clearance


class _FastPackage:
    """``pkg`` with its kinematic functions taken from the compiled C library (the same
    functions; 10-50x faster from numpy), the Python module's behaviour kept: a C status
    (e.g. a crank leg that cannot reach) gives NaN outputs where Python gives NaN."""

    _NAN_ON_ERROR = ("ik", "indicators", "closure", "jacobian_pose", "closure_and_jacobian",
                     "indicators_gradient")

    def __init__(self, pkg: ModuleType, lib):
        self._pkg, self._lib = pkg, lib

    def fit_pose(self, theta):
        """The C library's pose fit to all readings: (x, status)."""
        return self._lib.fit_pose(theta)

    def __getattr__(self, name: str):
        if name in ("mrp", "fk"):
            return getattr(self._lib, name)
        if name not in self._NAN_ON_ERROR:
            return getattr(self._pkg, name)
        c_fn, pkg = getattr(self._lib, name), self._pkg

        def call(*args, **kwargs):
            try:
                return c_fn(*args, **kwargs)
            except RuntimeError:
                rows = pkg.M + getattr(pkg, "NPASSIVE", 0)
                nan = np.full(len(pkg.SUBSETS) if name.startswith("indicators") else
                              pkg.M if name == "ik" else rows, np.nan)
                if name == "jacobian_pose":
                    return np.full(rows * pkg.NPOSE, np.nan)
                if name == "closure_and_jacobian":
                    return nan, np.full(rows * pkg.NPOSE, np.nan)
                if name == "indicators_gradient":
                    return nan, np.full(pkg.NPOSE, np.nan), np.full(pkg.NPARAMS, np.nan)
                return nan
        return call


class _WithoutBatch:
    """``pkg`` without its batch kernels (``MODEL``): what uses them falls back to the scalar
    functions, one pose at a time (the reference of the vectorised paths in tests and
    bench/bench_candidates.py)."""

    def __init__(self, pkg: ModuleType):
        self._pkg = pkg

    def __getattr__(self, name: str):
        if name == "MODEL":
            raise AttributeError(name)
        return getattr(self._pkg, name)


def without_batch(pkg: ModuleType) -> ModuleType:
    """``pkg`` seen without its batch kernels (:class:`_WithoutBatch`)."""
    return _WithoutBatch(pkg)  # type: ignore[return-value]


def fast_package(pkg: ModuleType) -> ModuleType:
    """``pkg`` backed by its compiled C library when that builds (else ``pkg`` itself)."""
    try:
        return _FastPackage(pkg, pkg.c_library())  # type: ignore[return-value]
    except (RuntimeError, OSError):
        return pkg


def base_size(robot: d.RobotDescription) -> float:
    """R_b: the largest distance of a base point from the base points' centroid (m)."""
    base = np.array([robot.base_point(n) for n in robot.base_points])
    return float(max(np.linalg.norm(base - base.mean(axis=0), axis=1).max(), 1e-9))


def designs_near_home(pkg: ModuleType, robot: d.RobotDescription,
                      pairs: Sequence[tuple[int, int]], n: int, seed: int = 0, *,
                      dx: float = DESIGN_DX, margin: float = MARGIN,
                      min_driver_indicator: float | None = None, tries: int = HOME_TRIES,
                      stream: int | None = None) -> tuple[list[DesignPoint], list[str]]:
    """``n`` design points for any robot, spread round robin over ``pairs`` (scheme index,
    k: the k-th watched actuator), at the nominal parameters: the default point set of
    ``mrpgen simulate``.

    Each try draws a pose uniformly in HOME +- (HOME_POSITION_BOX R_b in position,
    HOME_ANGLE_BOX rad in every orientation coordinate) from ``default_rng([seed, scheme, k])``
    and designs the point P = the watched leg's platform point at that pose with that pose as
    the guess (:func:`design_point`: every acceptance test, the clearance traced over at most
    HOME_MAX_LENGTH of platform motion; spatial robots accept a normalised driver indicator
    >= 0.05 by default, planar ones 0.1); ``stream`` (default none; >= 1, since numpy pads
    a seed sequence with zeros) appended to that seed draws another sequence for the same
    ``seed``. An accepted MRP must also be found again from its
    readings alone, as the calibration driver does (``calibration.fit_pose`` then ``mrp``: the
    same pose), and differ from the MRPs already taken. A pair with no accepted point after
    ``tries`` draws for one MRP is dropped (named in the returned notes); the others go on
    until ``n`` MRPs are designed or every pair is dropped. Returns (designs, notes)."""
    if stream is not None and not stream >= 1:
        raise ValueError(f"designs_near_home: stream must be >= 1, got {stream}")  # 0 = none
    if min_driver_indicator is None:
        min_driver_indicator = (SPATIAL_MIN_DRIVER_INDICATOR if robot.space == "spatial"
                                else MIN_DRIVER_INDICATOR)
    fast = fast_package(pkg)
    home = np.asarray(pkg.HOME, dtype=float)
    dim, npose = robot.dim, len(home)
    box = np.r_[np.full(dim, HOME_POSITION_BOX * base_size(robot)),
                np.full(npose - dim, HOME_ANGLE_BOX)]
    rngs = {pair: np.random.default_rng([seed, *pair] + ([] if stream is None else [stream]))
            for pair in pairs}
    live = list(pairs)
    designs: list[DesignPoint] = []
    notes: list[str] = []
    while len(designs) < n and live:
        for pair in list(live):
            if len(designs) >= n:
                break
            s, k = pair
            got = None
            for _ in range(tries):
                if robot.chains:  # a configuration z on a locked curve, not any pose
                    start = chain_start(fast, pkg, robot, s, rngs[pair])
                    if start is None:
                        continue
                    dp = chain_design_point(fast, pkg, robot, s, *start, k, dx, margin,
                                            min_driver_indicator, HOME_MAX_LENGTH)
                else:
                    x = home + rngs[pair].uniform(-1.0, 1.0, npose) * box
                    P = _platform_point(robot, pkg.SCHEMES[s].passive[k], x)
                    dp = design_point(fast, robot, s, P, guess=x, k=k, dx=dx, margin=margin,
                                      min_driver_indicator=min_driver_indicator,
                                      max_length=HOME_MAX_LENGTH)
                if dp.ok and _found_again(fast, pkg, dp, k) and not any(
                        o.scheme == s and o.passive == dp.passive
                        and np.abs(o.pose - dp.pose).max() < 1e-6 for o in designs):
                    got = dp
                    break
            if got is None:
                live.remove(pair)
                sc = pkg.SCHEMES[s]
                taken = sum(o.scheme == s and o.passive == sc.passive[k] for o in designs)
                notes.append(f"scheme {s} ({sc.label}), watched {pkg.ACTUATORS[sc.passive[k]]}: "
                             f"after {taken} MRP(s), no further design point accepted in "
                             f"{tries} poses near home")
            else:
                designs.append(got)
    return designs, notes


CHECK_POOL = 3  # check points: the quietest 1 in CHECK_POOL of the MRPs designed near home
CHECK_STREAM = 1  # their own random stream: never the training designs of the same seed


def reading_noise(pkg: ModuleType, designs: Sequence[DesignPoint]) -> np.ndarray:
    """Per design point v = 1 + sum_l (d theta0_i / d theta_l)^2 at the nominal parameters:
    the variance of its predicted passive reading, in units of one reading's variance, when
    every reading (passive and locked) carries the same independent noise (docs/identify.md;
    ``identify.locked_sensitivity``)."""
    from mrpgen import identify

    pts = [(dp.scheme, pkg.SCHEMES[dp.scheme].passive.index(dp.passive), dp.theta, dp.pose, j)
           for j, dp in enumerate(designs)]
    rec = identify._from_points(pkg, pts, None, "check points")
    if rec.excluded:
        raise MrpgenError(f"design point {rec.excluded[0][0]}: {rec.excluded[0][1]}")
    return identify.reading_variance(pkg, rec)


def check_designs(pkg: ModuleType, robot: d.RobotDescription,
                  pairs: Sequence[tuple[int, int]], n: int, seed: int = 1, *,
                  dx: float = DESIGN_DX, pool: int = CHECK_POOL
                  ) -> tuple[list[DesignPoint], list[str]]:
    """``n`` check points for held-out validation (``calibrate --validate``): ``pool`` * n
    MRPs designed near home (:func:`designs_near_home`, ``seed``, CHECK_STREAM), of which
    the n whose predicted passive reading is least sensitive to the readings' own noise
    (:func:`reading_noise`; ties by design order). A held-out record's prediction error is
    its own readings' noise through the model MRP plus the calibrated model's error; quiet
    records show the second. Chosen by their noise at the nominal parameters only, not by
    the calibration's data or estimate."""
    many, notes = designs_near_home(pkg, robot, pairs, pool * n, seed, dx=dx,
                                    stream=CHECK_STREAM)
    if len(many) < pool * n:
        notes.append(f"check points: {len(many)} MRPs designed near home of the {pool * n} "
                     f"asked; the {min(n, len(many))} quietest of them taken")
    if not many:
        return [], notes
    v = np.nan_to_num(reading_noise(pkg, many), nan=np.inf)
    picked = sorted(sorted(range(len(many)), key=lambda j: (v[j], j))[:n])
    return [many[j] for j in picked], notes


def _platform_point(robot: d.RobotDescription, leg: int, x: np.ndarray) -> np.ndarray:
    """Position of leg ``leg``'s platform point at pose x (the pose itself for a point
    platform)."""
    if robot.platform_type == "point":
        return np.array(x[:robot.dim], dtype=float)
    b = robot.platform_point(robot.legs[leg].platform)
    return x[:robot.dim] + d.platform_rotation(robot, x) @ b


def _found_again(fast, pkg: ModuleType, dp: DesignPoint, k: int) -> bool:
    """The calibration driver's way to the MRP from the readings alone (fit_pose, then mrp)
    ends at the design pose. The pose fit is the C library's when ``fast`` is backed by it
    (the same algorithm as the Python runtime's, which the calibration engines share)."""
    if isinstance(fast, _FastPackage):
        guess, _ = fast.fit_pose(dp.theta)
    else:
        cal = __import__(pkg.__name__ + ".calibration", fromlist=["fit_pose"])
        guess, _ = cal.fit_pose(dp.theta)
    res = fast.mrp(dp.scheme, dp.theta, guess, None, k)
    return bool(res.status == pkg.OK and np.abs(res.x - dp.pose).max() <= 1e-9)


# ----------------------------------------------------------------------------- plant data

def default_step(dx: float) -> float:
    """Driver step of a sweep: 1e-5 m for exact encoders (the plant then refines the extremum
    by golden section), else dx / 10 (the record is the plateau level whatever the step)."""
    return 1e-5 if dx <= 0 else max(1e-5, dx / 10.0)


def simulate_dataset(robot: d.RobotDescription, pkg: ModuleType, true_params: Sequence[float],
                     points: Sequence[Sequence[float]], scheme: int | str,
                     encoder: Encoder | None = None, rng: np.random.Generator | None = None, *,
                     params: Sequence[float] | None = None, span: float | None = None,
                     step: float | None = None, margin: float = MARGIN,
                     min_driver_indicator: float = MIN_DRIVER_INDICATOR, method: str = "sweep",
                     snap_locked: bool = False, k: int = 0
                     ) -> tuple[list[MrpRecord], list[Rejected]]:
    """Design every point with the model at ``params`` (default nominal) and measure its MRP
    on the plant (Pinocchio at ``true_params``, readings through ``encoder``).

    Each sweep locks the legs at the designed (nominal) values as true joint values, starts at
    the nominal design pose and drives +-``span`` (default :meth:`DesignPoint.span` for the
    encoder's dx) in steps of ``step`` (default :func:`default_step`): ``Plant.sweep_mrp``.
    ``method='events'`` uses ``Plant.mrp_events`` instead (the limit of an infinitely fine
    sweep, ~200 fk solves a record; noise-free encoders only; ``step`` unused). Points are
    designed for ``dx = encoder.dx``. ``snap_locked`` locks at the nearest encoder count
    instead (as a controller holding a count would; the locked readings are then exact rather
    than quantised). ``rng``, when given, replaces the encoder's noise generator. ``k``: which
    watched actuator of the scheme (rho >= 2).
    Returns (records, rejections): every point gives exactly one of the two; a rejection says
    whether the design or the plant measurement failed, and why.
    """
    enc = encoder if encoder is not None else Encoder()
    if rng is not None:
        enc = dataclasses.replace(enc, rng=rng)
    pts = np.asarray(points, dtype=float)
    if pts.ndim != 2 or pts.shape[1] != robot.dim:
        cols = ", ".join("xyz"[:robot.dim])
        raise MrpgenError(f"points of a {robot.space} robot are rows ({cols}); got "
                          f"{pts.shape[1] if pts.ndim == 2 else pts.ndim} coordinates per point"
                          + (" (give a column z)" if robot.dim == 3 else ""))
    designs, rejections = [], []
    for dp in design_points(pkg, robot, scheme, pts, params, k=k, dx=enc.dx, margin=margin,
                            min_driver_indicator=min_driver_indicator):
        (designs if dp.ok else rejections).append(dp)
    records, failed = measure_designs(robot, pkg, true_params, designs, enc, method=method,
                                      span=span, step=step, margin=margin,
                                      snap_locked=snap_locked)
    return records, rejections + failed


def measure_designs(robot: d.RobotDescription, pkg: ModuleType, true_params: Sequence[float],
                    designs: Sequence[DesignPoint], encoder: Encoder, *, method: str = "sweep",
                    span: float | None = None, step: float | None = None,
                    margin: float = MARGIN, snap_locked: bool = False
                    ) -> tuple[list[MrpRecord], list[Rejected]]:
    """Measure accepted design points on the plant (Pinocchio at ``true_params``); the
    measurement half of :func:`simulate_dataset` (same options), for designs made once and
    measured many times. A record whose kind (min/max) differs from the design is rejected.
    A sweep of the default span that finds no reversal (the true MRP farther from the nominal
    one than the margin) is repeated once over the design's clearance less the margin."""
    if method not in ("sweep", "events"):
        raise ValueError(f"method must be 'sweep' or 'events', got {method!r}")
    enc = encoder
    plant = Plant(robot, true_params, enc)
    records: list[MrpRecord] = []
    rejections: list[Rejected] = []
    for dp in designs:
        P = dp.P
        locked = dict(dp.locked)
        if snap_locked and enc.dx > 0:
            phase = np.broadcast_to(np.asarray(enc.phase, dtype=float), (len(dp.theta),))
            locked = {q: round((v + phase[q]) / enc.dx) * enc.dx - phase[q]
                      for q, v in locked.items()}
        half = span if span is not None else dp.span(enc.dx, margin)

        def measure(half, dp=dp, locked=locked):
            if method == "events":
                return plant.mrp_events(locked, dp.driver, dp.passive, dp.pose, half)
            return plant.sweep_mrp(locked, dp.driver, dp.passive, dp.pose, half,
                                   step if step is not None else default_step(enc.dx))
        res = measure(half)
        wide = dp.clearance - margin * dp.margin_scale
        if span is None and not res.ok and res.status == "no_reversal" and wide > half:
            # the true MRP is farther from the nominal one than the margin: sweep up to the
            # design's clearance (no other reversal nor a stroke limit within it, nominally)
            res = measure(wide)
        here = f"{pkg.ACTUATORS[dp.passive]} at P = {_point_text(P)}"
        if not res.ok:
            rejections.append(Rejected(P, f"{here}: plant {res.status}: {res.reason}", "plant"))
        elif res.kind != dp.kind:
            rejections.append(Rejected(P, f"{here}: plant measured a {res.kind} of the passive "
                                       f"reading, the design predicts a {dp.kind}", "plant"))
        else:
            records.append(res)
    return records, rejections


# ----------------------------------------------------------------------------- chain robots

#: chain robots: readings drawn within this fraction of each stroke around the home readings
#: (+-0.05 without a stroke), then the locked curve through that configuration is traced for
#: the watched actuator's reversals
CHAIN_READING_BOX = 0.15
CHAIN_TRACE_LENGTH = 1.5  # arc length traced each way (configuration coordinates)
CHAIN_TRACE_STEP = 0.01


def _chain_mrps(fast, sc_index: int, k: int, theta: np.ndarray, z: np.ndarray):
    """MRPs of watched actuator k on the locked curve through z: sign changes of its
    indicator along the C trace, refined by mrp (nearest first)."""
    found = []
    for direction in (1.0, -1.0):
        curve = fast._lib.trace(sc_index, theta, z, None, CHAIN_TRACE_STEP,
                                int(CHAIN_TRACE_LENGTH / CHAIN_TRACE_STEP), direction)
        f = curve.indicators[:, k]
        for j in range(len(f) - 1):
            if f[j] == 0.0 or f[j] * f[j + 1] < 0.0:
                res = fast.mrp(sc_index, curve.theta[j], curve.poses[j], None, k,
                               4 * CHAIN_TRACE_STEP)
                if res.ok and not any(np.abs(res.x - q.x).max() < 1e-9 for _, q in found):
                    found.append((j, res))
    return [r for _, r in sorted(found, key=lambda t: t[0])]


def chain_design_point(fast, pkg: ModuleType, robot: d.RobotDescription, scheme: int,
                       theta: np.ndarray, z: np.ndarray, k: int, dx: float, margin: float,
                       min_driver_indicator: float, max_length: float
                       ) -> DesignPoint | Rejected:
    """A design point of a chain robot from a configuration z on the locked curve of
    ``scheme`` (readings theta): the nearest MRP of its k-th watched actuator along the curve,
    with the acceptance tests of :func:`design_point` (strokes, driver indicator, simple MRP,
    curvature, clearance)."""
    sc = pkg.SCHEMES[scheme]
    passive, driver = sc.passive[k], sc.driver
    p = np.asarray(pkg.NOMINAL, dtype=float)
    P = _platform_point(robot, passive, z)
    here = f"{robot.actuator_names[passive]} near P = {_point_text(P)}"

    def reject(reason: str) -> Rejected:
        return Rejected(P, f"{here}: {reason}")

    mrps = _chain_mrps(fast, scheme, k, theta, z)
    if not mrps:
        return reject(f"no reversal within {CHAIN_TRACE_LENGTH:g} of the locked curve")
    res = mrps[0]
    x, th = np.asarray(res.x), np.asarray(res.theta)
    P = _platform_point(robot, passive, x)
    geo = _Geometry(robot, p)
    if geo.lock_regular(fast, sc, x) <= 1e-8:
        return reject("F = 0 only where the locked legs are singular")
    bad = _out_of_strokes(pkg, robot, th)
    if bad:
        return reject(bad)
    eta = chain_driver_indicator(fast, robot, sc, x, p, geo.scale)
    if eta < min_driver_indicator:
        return reject(f"driver {robot.actuator_names[driver]} near its own reversal or a "
                      f"singularity: normalised indicator {eta:.3g} < {min_driver_indicator:g}")
    kappa = _curvature(fast, sc, passive, x, th, p)
    if not (math.isfinite(kappa) and abs(kappa) > 1e-6):
        return reject(f"not a simple MRP: d2 {robot.actuator_names[passive]} / d "
                      f"{robot.actuator_names[driver]}^2 = {kappa:.3g}")
    return _with_clearance(fast, robot, scheme, k, P, x, th, p, geo.scale, kappa, eta, dx,
                           margin, max_length, reject)


def chain_driver_indicator(pkg: ModuleType, robot: d.RobotDescription, sc, z: np.ndarray,
                           p: np.ndarray, scale: np.ndarray) -> float:
    """The distance path's driver indicator for a chain robot: the Hadamard ratio of the
    locked + driver readings' rows on the motion manifold, in an orthonormal basis of its
    scaled platform coordinates (angles times L_c). For legs whose joints eliminate, these are
    the distance rows up to a factor per row: the same value."""
    npl, m = robot.nplatform, pkg.M
    jac = np.asarray(pkg.jacobian_pose(z, pkg.ik(z, p), p)).reshape(-1, pkg.NPOSE)
    phi_z = jac[m:]
    basis = np.linalg.svd(phi_z)[2][len(phi_z):].T  # null space of Phi_z: n_z x dof
    plat = basis[:npl] * scale[:npl, None]
    u, sv, vt = np.linalg.svd(plat, full_matrices=False)
    if sv[-1] <= 1e-12 * sv[0]:
        return 0.0
    ortho = basis @ (vt.T / sv) @ vt  # platform part orthonormal: (M^T M)^(-1/2)
    rows = jac[list(pkg.SUBSETS[sc.driver_subset])] @ ortho
    return float(abs(np.linalg.det(rows)) / np.prod(np.linalg.norm(rows, axis=1)))


def chain_start(fast, pkg: ModuleType, robot: d.RobotDescription, scheme: int,
                rng: np.random.Generator):
    """(readings, z): a random configuration near home on a locked curve of ``scheme`` (FK of
    the locked + driver readings drawn around the home readings), or None."""
    sc = pkg.SCHEMES[scheme]
    th0 = np.asarray(robot.home_theta, dtype=float)
    width = np.array([CHAIN_READING_BOX * (hi - lo) if np.isfinite(hi - lo) else 0.05
                      for lo, hi in pkg.STROKES])
    theta = th0 + rng.uniform(-1.0, 1.0, len(th0)) * width
    res = fast.fk(theta, list(pkg.SUBSETS[sc.driver_subset]), pkg.HOME, None)
    if not res.ok:
        return None
    return np.asarray(fast.ik(res.x, None)), np.asarray(res.x)
