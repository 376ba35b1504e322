"""``mrpgen identify``: what a set of MRPs can identify (docs/identify.md).

The identification Jacobian J (record r, parameter a) = d theta0_i / d pi_a of the model MRP
reading of record r's passive actuator, at the nominal parameters, comes from the GENERATED
package (``pkg.mrp``'s implicit-differentiation sensitivities; no sympy at run time). From J:

* column scaling: every column divided by its Euclidean norm (the calibration driver's scaling:
  singular values free of units and of the size of a parameter); a zero column keeps scale 1;
* numerical rank: singular values of the scaled J above ``rank_tol`` times the largest
  (default the driver's ``RANK_TOL``, 1e-9), so ``identify`` and ``calibrate`` agree;
* a base parameter set: column-pivoted QR (Businger-Golub) of the scaled J, written here on
  numpy; a column whose residual norm is within ``TIE_TOL`` (relative) of the largest counts as
  tied and the tie goes to the first name in natural name order (``a2x`` before ``a10x``), so
  the set depends on the names, not on the order of the parameters in the robot file;
* gauge freedoms named by their meaning, from the robot description (:func:`gauge_candidates`):
  rigid motions of the base frame acting on the base points, of the platform frame acting on
  the platform points, and trades (directions that change no point and no offset at all), each
  a parameter-space direction found by differentiating the description's expressions
  numerically; a candidate is reported as a gauge only when J maps it to (numerically) zero;
* observability indices of the nonzero scaled singular values: O1 = (s_1 ... s_r)^(1/r) / sqrt(n),
  O2 = s_r / s_1 (inverse condition number), O3 = s_r, O4 = s_r^2 / s_1;
* predicted sigma of every base parameter (the others held at their values) for a noise model:
  independent reading noise of standard deviation ``noise`` (or a quantisation step dx:
  dx / sqrt(12)) on the passive reading AND on the locked readings, which move the model MRP
  through d theta0_i / d theta_l; var(e_r) = s_i^2 + sum_l (d theta0_i / d theta_l)^2 s_l^2 and
  the covariance of the (weighted) least-squares estimate the driver computes is the sandwich
  (J^T W J)^-1 J^T W V W J (J^T W J)^-1.
"""

from __future__ import annotations

import json
import math
import re
from dataclasses import dataclass, field
from pathlib import Path
from types import SimpleNamespace

import numpy as np

from .errors import MrpgenError, NumericalFailure, one_line
from .model.schemes import with_passive

TIE_TOL = 1e-8  # relative: pivot candidates this close to the largest norm are tied
GAUGE_FIT_TOL = 1e-8  # relative residual of a rigid motion fitted by the parameters
TRADE_TOL = 1e-10  # relative singular value of the geometry Jacobian counted as zero
FD_STEP = 1e-6
SPATIAL_MIN_DRIVER = 0.05  # normalised driver indicator of a spatial candidate (6 rows)
PLANAR_MIN_DRIVER = 0.1  # the same for a planar one (design.py's default)


def natural_key(name: str):
    """Sort key: digit runs compared as numbers (a2x < a10x), then the plain text."""
    return ([int(t) if t.isdigit() else t for t in re.split(r"(\d+)", name)], name)


def _calibration(pkg):
    return __import__(pkg.__name__ + ".calibration", fromlist=["calibrate"])


# ----------------------------------------------------------------------------- records


@dataclass
class Records:
    """MRPs of the model at ``params``: one row per record."""
    schemes: np.ndarray  # (n,) scheme index
    passive: np.ndarray  # (n,) which passive actuator of the scheme (0-based k)
    readings: np.ndarray  # (n, M) readings (measured, or of the designed MRP)
    poses: np.ndarray  # (n, NPOSE) model MRP poses at params
    sens: np.ndarray  # (n, M, NPARAMS) d readings / d params at the model MRP
    weights: np.ndarray  # (n,) relative weights (1 without a CSV column)
    lines: list  # CSV line of each record, or the design point's index
    source: str
    excluded: list = field(default_factory=list)  # (line, reason)
    params: np.ndarray | None = None  # where the model MRPs were located (None: nominal)


def records_from_csv(robot, pkg, path, params=None) -> Records:
    """The records of a measurement CSV (see records_from_measurements)."""
    from .data import read_measurements

    return records_from_measurements(robot, pkg, read_measurements(path, robot), params,
                                     str(path))


def records_from_measurements(robot, pkg, meas, params=None, source="") -> Records:
    """Measurements screened as the calibration driver screens them (the same checks and
    reasons); model MRPs at ``params`` (default nominal) from the readings (fit_pose, then
    mrp), a model reading outside a stroke excluded."""
    cal = _calibration(pkg)
    p = np.array(pkg.NOMINAL if params is None else params, dtype=float)
    sch = np.asarray(meas.schemes, dtype=np.int64)
    ks = np.asarray(meas.passive, dtype=np.int64)
    T = np.asarray(meas.readings, dtype=float)
    w = np.asarray(meas.weights, dtype=float)
    lo, hi = pkg.STROKES.T
    with np.errstate(all="ignore"):
        code = np.array(cal.screen_records(sch, ks, T, w, p))
        ok = np.flatnonzero(code == pkg.OK)
        X = np.full((len(T), pkg.NPOSE), np.nan)
        S = np.full((len(T), pkg.M, pkg.NPARAMS), np.nan)
        if len(ok):
            fits = cal.fit_pose_batch(T[ok], params=p)
            for s, k in sorted(set(zip(sch[ok].tolist(), ks[ok].tolist()))):
                idx = ok[(sch[ok] == s) & (ks[ok] == k)]
                found = cal.mrp_batch(s, T[idx], fits[np.searchsorted(ok, idx)], p, k)
                for r, res in zip(idx, found):
                    out = ~((res.theta >= lo) & (res.theta <= hi))
                    if res.status != pkg.OK:
                        code[r] = res.status
                    elif out.any():
                        code[r] = cal.RECORD_MODEL_OUTSIDE_STROKE + int(np.argmax(out))
                    else:
                        X[r], S[r] = res.x, res.dtheta_dparams
    keep = np.flatnonzero(code == pkg.OK)
    excluded = [(meas.rows[r], cal.record_reason(code[r], T[r]))
                for r in np.flatnonzero(code != pkg.OK)]
    return Records(sch[keep], ks[keep], T[keep], X[keep], S[keep], w[keep],
                   [meas.rows[r] for r in keep], source, excluded, p)


def _from_points(pkg, points, params, source) -> Records:
    """points: (scheme, k, readings, guess pose or None, label); model MRPs at params."""
    p = np.array(pkg.NOMINAL if params is None else params, dtype=float)
    rows, excluded = [], []
    for s, k, theta, guess, label in points:
        res = pkg.mrp(s, theta, guess, p, k) if guess is not None else (
            (pkg.find_mrps(s, theta, None, p, k) or [pkg.mrp(s, theta, None, p, k)])[0])
        if res.status != pkg.OK:
            excluded.append((label, f"no model MRP: {pkg.STATUS[res.status]}"))
            continue
        rows.append((s, k, res.theta, res.x, res.dtheta_dparams, label))
    if not rows:
        return Records(np.zeros(0, int), np.zeros(0, int), np.zeros((0, pkg.M)),
                       np.zeros((0, pkg.NPOSE)), np.zeros((0, pkg.M, pkg.NPARAMS)),
                       np.zeros(0), [], source, excluded)
    s, k, th, x, sens, labels = zip(*rows)
    return Records(np.array(s), np.array(k), np.array(th), np.array(x), np.array(sens),
                   np.ones(len(rows)), list(labels), source, excluded, p)


def subset(rec: Records, idx) -> Records:
    """The records ``idx`` of ``rec``."""
    idx = np.asarray(idx, dtype=int)
    return Records(rec.schemes[idx], rec.passive[idx], rec.readings[idx], rec.poses[idx],
                   rec.sens[idx], rec.weights[idx], [rec.lines[j] for j in idx], rec.source,
                   list(rec.excluded), rec.params)


#: keys of a design-file point (docs/identify.md) and those a plan adds (docs/plan.md); any
#: other key is refused (a misspelt "wieght" would otherwise be a silent default)
DESIGN_KEYS = ("scheme", "passive", "locked", "guess")
PLAN_KEYS = ("scheme_index", "driver", "expected", "kind", "driver_from", "driver_to",
             "driver_direction", "weight", "curvature", "margin_scale", "point",
             "driver_indicator", "clearance")
MAX_DESIGN_POINTS = 100_000  # points of one list of a design or plan file, at most
MAX_DESIGN_BYTES = 256 << 20  # a design or plan file larger than this is refused unread
#: |pose coordinate| of a guess at most: beyond ~1e15 rad the MRP solver reports OK at a pose
#: that does not hold the locked readings (its steps vanish in the angle's rounding)
MAX_GUESS = 1e6


class _DuplicateKey(ValueError):
    pass


def _no_duplicates(pairs: list) -> dict:
    """json object hook: a key given twice is refused (json would keep the last silently)."""
    out: dict = {}
    for k, v in pairs:
        if k in out:
            raise _DuplicateKey(f"key {k[:80]!r} given twice in one object")
        out[k] = v
    return out


def _parse_int(text: str) -> int | float:
    """A JSON integer; one beyond Python's 4300 digits is an infinite number, refused with
    its place by the field's check, not by the parser without one."""
    try:
        return int(text)
    except ValueError:
        return -math.inf if text.startswith("-") else math.inf


def load_design_json(path):
    """The JSON document of a design or plan file (UTF-8, a byte-order mark allowed); one-line
    MrpgenError naming the file for a missing, unreadable, oversized or malformed one."""
    try:
        with open(path, "rb") as fh:
            data = fh.read(MAX_DESIGN_BYTES + 1)
    except OSError as exc:
        raise MrpgenError(f"{path}: {exc.strerror or exc}") from None
    except ValueError as exc:  # a NUL byte in the path
        raise MrpgenError(f"{path!r}: {exc}") from None
    if len(data) > MAX_DESIGN_BYTES:
        raise MrpgenError(f"{path}: larger than {MAX_DESIGN_BYTES} bytes: not a design file")
    try:
        return json.loads(data.decode("utf-8-sig"), object_pairs_hook=_no_duplicates,
                          parse_int=_parse_int)
    except UnicodeDecodeError as exc:
        line = data[:exc.start].count(b"\n") + 1
        col = exc.start - (data.rfind(b"\n", 0, exc.start) + 1) + 1
        raise MrpgenError(f"{path}:{line}:{col}: not a JSON design file (not UTF-8: byte "
                          f"{exc.start})") from None
    except _DuplicateKey as exc:
        raise MrpgenError(f"{path}: not a JSON design file ({exc})") from None
    except RecursionError:
        raise MrpgenError(f"{path}: not a JSON design file (nested too deeply)") from None
    except json.JSONDecodeError as exc:  # the place as file:line:column
        raise MrpgenError(f"{path}:{exc.lineno}:{exc.colno}: not a JSON design file "
                          f"({exc.msg[:200]})") from None
    except ValueError as exc:
        raise MrpgenError(f"{path}: not a JSON design file ({str(exc)[:200]})") from None


def finite_number(v) -> float | None:
    """``v`` as a float when it is a finite JSON number (not a bool), else None."""
    if isinstance(v, bool) or not isinstance(v, (int, float)):
        return None
    try:
        f = float(v)
    except OverflowError:  # an integer beyond the float range
        return None
    return f if math.isfinite(f) else None


def _text(v) -> str:
    """A user value for a message: its repr, at most 80 characters."""
    r = repr(v)
    return r if len(r) <= 80 else r[:77] + "..."


def read_design(robot, pkg, path, key: str = "points") -> list:
    """A design file (JSON, docs/identify.md): {"points": [{"scheme": label or index,
    "passive": name (optional), "locked": {actuator: reading}, "guess": [pose] (optional)}]}
    (``key``: another list of the same form, a plan's "check"). Bad files: one-line
    MrpgenError naming the file and the point."""
    return read_design_doc(robot, pkg, path, key)[1]


def read_design_doc(robot, pkg, path, key: str = "points") -> tuple[dict, list]:
    """(the JSON document, read_design's points) of a design or plan file, read once."""
    doc = load_design_json(path)
    if not isinstance(doc, dict):
        raise MrpgenError(f"{path}: expected an object with a non-empty list \"{key}\"")
    if "robot" in doc and doc["robot"] != robot.name:
        raise MrpgenError(f"{path}: robot: the file is for {_text(doc['robot'])}, not "
                          f"{robot.name!r}")
    pts = doc.get(key)
    if not isinstance(pts, list) or not pts:
        hint = " (`mrpgen plan --check N` writes one)" if key == "check" else ""
        raise MrpgenError(f"{path}: expected an object with a non-empty list \"{key}\"{hint}")
    if len(pts) > MAX_DESIGN_POINTS:
        raise MrpgenError(f"{path}: {key}: {len(pts)} points, at most {MAX_DESIGN_POINTS}")
    return doc, [_design_point(robot, pkg, pt, f"{path}: {key}[{j}]", j)
                 for j, pt in enumerate(pts)]


def _design_point(robot, pkg, pt, where: str, j: int) -> tuple:
    """(scheme, k, readings, guess or None, j) of one point; MrpgenError at ``where``."""
    from .data import SchemeError, scheme_of

    labels = [sc.label for sc in pkg.SCHEMES]
    names = list(pkg.ACTUATORS)
    if not isinstance(pt, dict) or "locked" not in pt:
        raise MrpgenError(f"{where}: expected an object with \"scheme\" and \"locked\"")
    if not isinstance(pt["locked"], dict):
        raise MrpgenError(f"{where}.locked: expected an object {{actuator: reading}}")
    unknown = [q for q in pt if q not in DESIGN_KEYS + PLAN_KEYS]
    if unknown:
        raise MrpgenError(f"{where}: unknown key {_text(unknown[0])} (a point has "
                          f"{', '.join(DESIGN_KEYS)}; a plan's also {', '.join(PLAN_KEYS)})")
    sc_id = pt.get("scheme")
    if isinstance(sc_id, bool) or not isinstance(sc_id, (int, str)):
        raise MrpgenError(f"{where}.scheme: expected a scheme label or index")
    if isinstance(sc_id, int):
        if not 0 <= sc_id < len(labels):
            raise MrpgenError(f"{where}.scheme: {_text(sc_id)} outside 0..{len(labels) - 1}")
        s = sc_id
    elif sc_id in labels:
        s = labels.index(sc_id)
    else:
        raise MrpgenError(f"{where}.scheme: no scheme {_text(sc_id)} (see `mrpgen schemes`)")
    sc = pkg.SCHEMES[s]
    if "scheme_index" in pt and (isinstance(pt["scheme_index"], bool)
                                 or pt["scheme_index"] != s):
        raise MrpgenError(f"{where}.scheme_index: {_text(pt['scheme_index'])} is not the "
                          f"index {s} of its scheme")
    if "driver" in pt and pt["driver"] != names[sc.driver]:
        raise MrpgenError(f"{where}.driver: {_text(pt['driver'])} is not the driver "
                          f"{names[sc.driver]} of its scheme")
    k = 0
    if "passive" in pt:
        if not isinstance(pt["passive"], str):
            raise MrpgenError(f"{where}.passive: expected an actuator name")
        try:
            _, k = scheme_of(robot, [names[q] for q in sc.locked], names[sc.driver],
                             pt["passive"][:200])
        except SchemeError as exc:
            raise MrpgenError(f"{where}.passive: {one_line(exc.problem)}") from None
    theta = np.zeros(pkg.M)
    want = {names[q] for q in sc.locked}
    if set(pt["locked"]) != want:
        raise MrpgenError(f"{where}.locked: expected the readings of "
                          f"{', '.join(sorted(want, key=natural_key))}")
    for n, v in pt["locked"].items():
        f = finite_number(v)
        if f is None:
            raise MrpgenError(f"{where}.locked.{n}: not a finite number")
        theta[names.index(n)] = f
    guess = pt.get("guess")
    if guess is not None:
        vals = ([finite_number(g) for g in guess] if isinstance(guess, list)
                and len(guess) == pkg.NPOSE else None)
        if vals is None or None in vals:
            raise MrpgenError(f"{where}.guess: expected {pkg.NPOSE} finite numbers "
                              f"({', '.join(pkg.POSE)})")
        if max(map(abs, vals)) > MAX_GUESS:
            raise MrpgenError(f"{where}.guess: a coordinate beyond {MAX_GUESS:g} (m or rad): "
                              "not a pose the solver can resolve")
        guess = np.array(vals, dtype=float)
    return s, k, theta, guess, j


def check_strokes(pkg, theta, where: str, which=None, what: str = "the model MRP") -> None:
    """One-line MrpgenError at ``where`` when a reading of ``theta`` (only the actuators
    ``which``, default every one) lies outside its actuator's stroke (closed), naming the
    first such actuator, its reading and the stroke. Shared by design and plan files."""
    lo, hi = np.asarray(pkg.STROKES, dtype=float).T
    names = list(pkg.ACTUATORS)
    for q in range(len(lo)) if which is None else which:
        if not lo[q] <= theta[q] <= hi[q]:
            raise MrpgenError(f"{where}: {what} has {names[q]} = {theta[q]:.6g}, outside its "
                              f"stroke [{lo[q]:g}, {hi[q]:g}]")


def records_from_design(robot, pkg, path, params=None) -> Records:
    """The MRPs of a design file (read_design) at ``params`` (default nominal). A point whose
    locked readings, or whose model MRP's readings, lie outside the strokes is refused (one
    line naming the file, the point and the actuator), as ``plan.read`` refuses it."""
    points = read_design(robot, pkg, path)
    for s, _, theta, _, j in points:
        check_strokes(pkg, theta, f"{path}: points[{j}]", pkg.SCHEMES[s].locked,
                      "the locked reading")
    rec = _from_points(pkg, points, params, str(path))
    for j, theta in zip(rec.lines, rec.readings):
        check_strokes(pkg, theta, f"{path}: points[{j}]")
    return rec


def write_design(pkg, rec: Records, path) -> None:
    """The records as a design file (read_design's format)."""
    pts = [{"scheme": pkg.SCHEMES[s].label, "passive": pkg.ACTUATORS[pkg.SCHEMES[s].passive[k]],
            "locked": {pkg.ACTUATORS[q]: float(t[q]) for q in pkg.SCHEMES[s].locked},
            "guess": [float(v) for v in x]}
           for s, k, t, x in zip(rec.schemes, rec.passive, rec.readings, rec.poses)]
    Path(path).write_text(json.dumps({"robot": pkg.NAME, "points": pts}, indent=1) + "\n")


def candidate_records(robot, pkg, per_scheme: int | None = None, seed: int = 0,
                      method: str | None = None) -> Records:
    """A dense candidate set over all schemes at the nominal parameters.

    Planar robots: the design points of ``mrpgen.experiments.design`` (every acceptance test
    of docs/experiment-design.md) for the passive platform point on a 7 x 7 grid over the inner
    60 % of the base points' bounding box (for the 4RPR [0.1, 0.4]^2 m, as
    ``fig4.all_scheme_designs``), every accepted point (or ``per_scheme`` spread evenly).
    Spatial robots (design.py is planar): seeded random poses near HOME moved onto the passive
    indicator's zero, kept when the MRP is confirmed by ``pkg.mrp``, every reading inside the
    strokes, the driver regular there (normalised indicator >= 0.05; planar 0.1) and the
    MRP found again from its readings alone as the calibration driver does; ``per_scheme``
    (default 4) per scheme (``method='random'`` uses this sampler for a planar robot too)."""
    if robot.chains:  # configurations are not any pose: design points traced near home
        from .experiments import design

        pairs = [(s, k) for s, sc in enumerate(pkg.SCHEMES) for k in range(len(sc.passive))]
        dps, _ = design.designs_near_home(pkg, robot, pairs, (per_scheme or 4) * len(pairs),
                                          seed, dx=1e-4)
        points = [(dp.scheme, pkg.SCHEMES[dp.scheme].passive.index(dp.passive), dp.theta,
                   dp.pose, f"{dp.scheme}:{j}") for j, dp in enumerate(dps)]
        return _from_points(pkg, points, None, "candidate design points traced near home "
                            "(design.py, chain legs)")
    if (method or ("design" if robot.space == "planar" else "random")) == "design":
        from .experiments import design

        base = np.array([robot.base_point(n) for n in robot.base_points])
        lo, hi = base.min(axis=0), base.max(axis=0)
        lo, hi = lo + 0.2 * (hi - lo), hi - 0.2 * (hi - lo)
        cand = [np.array([x, y]) for x in np.linspace(lo[0], hi[0], 7)
                for y in np.linspace(lo[1], hi[1], 7)]
        points = []
        for s, sc in enumerate(pkg.SCHEMES):
            for k in range(len(sc.passive)):
                acc = [dp for dp in design.design_points(pkg, robot, s, cand, k=k, dx=1e-4)
                       if dp.ok]
                if per_scheme and len(acc) > per_scheme:
                    pick = np.linspace(0, len(acc) - 1, per_scheme).round().astype(int)
                    acc = [acc[i] for i in sorted(set(pick))]
                points += [(s, k, dp.theta, dp.pose, f"{s}:{j}") for j, dp in enumerate(acc)]
        return _from_points(pkg, points, None, "candidate design points (design.py)")
    return random_candidates(robot, pkg, per_scheme or 4, seed)


def _hadamard(rows: np.ndarray) -> float:
    norms = np.prod(np.linalg.norm(rows, axis=1))
    return abs(np.linalg.det(rows)) / norms if norms > 0 else 0.0


def random_candidates(robot, pkg, per_scheme=4, seed=0, tries=100) -> Records:
    """MRPs from seeded random poses near HOME (candidate_records), any robot."""
    try:  # the compiled C library when it can be built (the same functions, 50x faster)
        lib = pkg.c_library()
    except RuntimeError:
        lib = pkg
    p = pkg.NOMINAL
    lc = max(np.linalg.norm(robot.platform_point(n)) for n in robot.platform_points) or 1.0
    colscale = np.r_[np.ones(robot.dim), np.full(pkg.NPOSE - robot.dim, 1.0 / lc)]
    lo, hi = pkg.STROKES.T
    min_driver = SPATIAL_MIN_DRIVER if robot.space == "spatial" else PLANAR_MIN_DRIVER
    points = []
    for s, sc in enumerate(pkg.SCHEMES):
        rng = np.random.default_rng([seed, s])
        for k, ind in enumerate(sc.indicators):
            got = 0
            for _ in range(tries):
                x = pkg.HOME + np.r_[rng.uniform(-0.15, 0.15, robot.dim),
                                     rng.uniform(-0.6, 0.6, pkg.NPOSE - robot.dim)]
                for _ in range(40):
                    F, gx, _ = lib.indicators_gradient(ind, x, p)
                    if not np.all(np.isfinite(gx)) or gx @ gx == 0:
                        break
                    x = x - F[ind] * gx / (gx @ gx)
                theta = lib.ik(x, p)
                if not np.all(np.isfinite(theta)) or np.any((theta < lo) | (theta > hi)):
                    continue
                jac = lib.jacobian_pose(x, theta, p).reshape(-1, pkg.NPOSE) * colscale
                if _hadamard(jac[with_passive(pkg, [*sc.locked, sc.driver])]) < min_driver:
                    continue
                res = lib.mrp(s, theta, x, p, k)
                if res.status != pkg.OK or np.abs(res.x - x).max() > 1e-9:
                    continue
                points.append((s, k, res.theta, res.x, f"{s}:{got}"))
                got += 1
                if got == per_scheme:
                    break
    rec = _from_points(pkg, points, None, "candidate MRPs (random poses near home)")
    # keep the MRPs the calibration driver finds again from their readings alone (fit_pose,
    # then mrp): the same pose, not another branch
    meas = SimpleNamespace(schemes=rec.schemes, passive=rec.passive, readings=rec.readings,
                           weights=rec.weights, rows=list(range(len(rec.schemes))))
    again = records_from_measurements(robot, pkg, meas)
    same = [j for j, x in zip(again.lines, again.poses)
            if np.abs(x - rec.poses[j]).max() <= 1e-9]
    out = subset(rec, same)
    out.lines = [rec.lines[j] for j in same]
    return out


def reading_variance(pkg, rec: Records) -> np.ndarray:
    """Per record v = 1 + sum_l (d theta0_i / d theta_l)^2: the variance of its residual in
    units of one reading's variance when every reading carries the same independent noise."""
    return 1.0 + np.sum(locked_sensitivity(pkg, rec) ** 2, axis=1)


def locked_sensitivity(pkg, rec: Records, params=None, driver: bool = False) -> np.ndarray:
    """(n, M) at ``params`` (default: where the records were located): d theta0_i / d theta_a
    of each record's model MRP reading with respect to its locked readings a (0 for the
    others), by implicit differentiation of {g_l = 0, F = 0}:
    dx/dtheta_l = -A^-1 [dg_l/dtheta_l; 0], A = [dg_l/dx; dF/dx]; theta_i from g_i = 0.
    ``driver``: the same for the driver's model reading theta0_j (``calibrate --use-driver``)."""
    if params is None:
        params = rec.params
    p = np.array(pkg.NOMINAL if params is None else params, dtype=float)
    out = np.zeros((len(rec.schemes), pkg.M))
    for r, (s, k, x) in enumerate(zip(rec.schemes, rec.passive, rec.poses)):
        sc = pkg.SCHEMES[s]
        i, locked = (sc.driver if driver else sc.passive[k]), list(sc.locked)
        theta = pkg.ik(x, p)  # the model readings there (locked: as given)
        jx = pkg.jacobian_pose(x, theta, p).reshape(-1, pkg.NPOSE)  # legs, passive rows
        jt = np.asarray(pkg.jacobian_theta(x, theta, p)).reshape(pkg.M, pkg.M)
        _, gx, _ = pkg.indicators_gradient(sc.indicators[k], x, p)
        A = np.vstack([jx[with_passive(pkg, locked)], gx])
        rhs = np.zeros((pkg.NPOSE, len(locked)))
        rhs[: len(locked)] = jt[np.ix_(locked, locked)]
        dxdl = -np.linalg.solve(A, rhs)
        out[r, locked] = -(jx[i] @ dxdl + jt[i, locked]) / jt[i, i]
    return out


# ----------------------------------------------------------------------------- gauges


def _geometry(robot, values: dict) -> np.ndarray:
    from . import expr as ex

    parts = [ex.evaluate(e, values) for n in robot.base_points for e in robot.base_points[n]]
    parts += [ex.evaluate(e, values) for n in robot.platform_points
              for e in robot.platform_points[n]]
    parts += [ex.evaluate(leg.offset, values) for leg in robot.legs]
    return np.array(parts, dtype=float)


def geometry_jacobian(robot, names, params=None) -> np.ndarray:
    """d (base point coordinates, platform point coordinates, leg offsets) / d params[names],
    central differences of the description's expressions (docs/robot-format.md)."""
    base = robot.values(params)
    cols = []
    for n in names:
        h = FD_STEP * max(1.0, abs(base[n]))
        up, dn = dict(base), dict(base)
        up[n] += h
        dn[n] -= h
        cols.append((_geometry(robot, up) - _geometry(robot, dn)) / (2 * h))
    return np.array(cols).T


def _cross_generators(dim: int):
    """Infinitesimal rotations of points: planar about z; spatial about x, y, z."""
    if dim == 2:
        return [("rotation about z", lambda a: np.array([-a[1], a[0]]))]
    axes = np.eye(3)
    return [(f"rotation about {c}", lambda a, w=axes[j]: np.cross(w, a))
            for j, c in enumerate("xyz")]


def gauge_candidates(robot, names, params=None) -> list[dict]:
    """Rigid motions of the base frame (on the base points) and of the platform frame (on the
    platform points), and description-level trades, as directions in the space of the
    parameters ``names``: {name, kind, direction, fit} (fit: relative residual of the least-
    squares fit of the motion by the parameters; a motion the parameters cannot represent,
    fit > GAUGE_FIT_TOL, is a candidate that is not a parameter direction)."""
    D = geometry_jacobian(robot, names, params)
    dim = robot.dim
    nb = sum(len(v) for v in robot.base_points.values())
    out = []
    for frame, pts, start in (("base", robot.base_points, 0),
                              ("platform", robot.platform_points, nb)):
        getter = robot.base_point if frame == "base" else robot.platform_point
        coords = np.array([getter(n, params) for n in pts]).reshape(-1, dim)
        motions = [(f"translation {c}", lambda a, j=j: np.eye(dim)[j])
                   for j, c in enumerate("xyz"[:dim])] + _cross_generators(dim)
        for label, move in motions:
            target = np.zeros(D.shape[0])
            target[start:start + len(coords) * dim] = np.concatenate([move(a) for a in coords])
            d, *_ = np.linalg.lstsq(D, target, rcond=None)
            fit = float(np.linalg.norm(D @ d - target) / np.linalg.norm(target))
            out.append({"name": f"{frame} frame {label}", "kind": f"{frame} frame",
                        "direction": d, "fit": fit})
    # trades: parameter directions that move no point and change no offset
    if D.size:
        u, sv, vt = np.linalg.svd(D, full_matrices=True)
        big = sv[0] if sv.size and sv[0] > 0 else 1.0
        rank = int(np.sum(sv > TRADE_TOL * big))
        for v in vt[rank:]:
            v = v / np.abs(v).max()
            v = v * np.sign(v[np.argmax(np.abs(v))])
            label = combination(v, names)
            what = ("no effect on the geometry" if np.count_nonzero(np.abs(v) > 1e-9) == 1
                    else "trade")
            out.append({"name": f"{what}: {label}", "kind": "trade", "direction": v,
                        "fit": 0.0})
    return out


def combination(v: np.ndarray, names) -> str:
    """A direction as text: scaled to max 1, terms >= 1e-6 of it, to 4 digits, name order."""
    v = np.asarray(v, dtype=float)
    v = v / np.abs(v).max()
    terms = [(names[j], v[j]) for j in range(len(v)) if abs(v[j]) >= 1e-6]
    return " ".join(f"{c:+.4g}*{n}" for n, c in terms)


# ----------------------------------------------------------------------------- algebra


def pivoted_qr_base(Js: np.ndarray, names, rank: int) -> list[int]:
    """Indices of ``rank`` columns of Js chosen by column-pivoted QR (largest residual norm
    first), ties (within TIE_TOL relative) to the first name in natural order. Works on the
    triangular factor of an unpivoted QR (the residual norms are invariant under it)."""
    R = np.linalg.qr(Js, mode="r") if Js.shape[0] > Js.shape[1] else Js.copy()
    R = np.array(R, dtype=float)
    order = sorted(range(len(names)), key=lambda j: natural_key(names[j]))
    R = R[:, order]
    chosen = []
    free = list(range(R.shape[1]))
    for step in range(rank):
        norms = np.linalg.norm(R[step:, free], axis=0)
        top = norms.max()
        pick = free[next(j for j, nv in enumerate(norms) if nv >= top * (1 - TIE_TOL))]
        chosen.append(pick)
        free.remove(pick)
        # Householder reflection on the picked column, applied to all remaining columns
        x = R[step:, pick].copy()
        alpha = -math.copysign(np.linalg.norm(x), x[0] if x[0] != 0 else 1.0)
        v = x
        v[0] -= alpha
        vn = v @ v
        if vn > 0:
            R[step:, :] -= np.outer(v, (2.0 / vn) * (v @ R[step:, :]))
        # bring the picked column to position `step` of the triangle (column order aside)
    return [order[j] for j in chosen]


def _sandwich(Js: np.ndarray, var: np.ndarray) -> np.ndarray:
    """Covariance of the least-squares estimate of the scaled unknowns: (A^T A)^-1 A^T V A
    (A^T A)^-1 with V = diag(var), through the thin SVD of A."""
    u, sv, vt = np.linalg.svd(Js, full_matrices=False)
    if sv.size == 0 or sv[-1] <= 0:
        return np.full((Js.shape[1], Js.shape[1]), np.inf)
    G = (vt.T / sv) @ u.T  # pseudo-inverse
    return (G * var) @ G.T


def analyse(robot, pkg, rec: Records, names=None, noise: float | None = None,
            dx: float | None = None, rank_tol: float | None = None,
            use_driver: bool = False) -> dict:
    """The identification analysis of ``rec`` for the parameters ``names`` (default: those
    the robot file marks for calibration). A JSON-ready dict. ``use_driver`` adds the driver
    reading's row of every record (as ``calibrate --use-driver``) to the rank, base set and
    gauges; sigma is then not predicted (the two residuals of a record share its locked
    readings: correlated, not modelled here)."""
    cal = _calibration(pkg)
    allp = list(pkg.PARAMETERS)
    names = ([q for q, c in zip(allp, pkg.CALIBRATE) if c] if names is None
             else list(dict.fromkeys(names)))  # each once, as calibrate's names
    unknown = [q for q in names if q not in allp]
    if unknown:
        raise MrpgenError(f"--parameters: unknown parameter(s) {', '.join(unknown)} "
                          f"(parameters: {', '.join(allp)})")
    if not names:
        raise MrpgenError("no parameters to identify (none marked calibrate in the robot file)")
    tol = cal.RANK_TOL if rank_tol is None else float(rank_tol)
    n = len(rec.schemes)
    if n == 0:
        raise NumericalFailure("no_records", f"{rec.source}: no usable MRP "
                               f"({len(rec.excluded)} excluded)")
    cols = [allp.index(q) for q in names]
    pas = np.array([pkg.SCHEMES[s].passive[k] for s, k in zip(rec.schemes, rec.passive)])
    J = rec.sens[np.arange(n), pas][:, cols]
    w = rec.weights / rec.weights.max()
    if use_driver:
        drv = np.array([pkg.SCHEMES[s].driver for s in rec.schemes])
        J = np.concatenate([J, rec.sens[np.arange(n), drv][:, cols]])
        w = np.concatenate([w, w])
    if not np.all(np.isfinite(J)):
        raise NumericalFailure("singular", "an MRP sensitivity is not finite")
    Jw = J * np.sqrt(w)[:, None]
    scale = np.linalg.norm(Jw, axis=0)
    zero = [names[j] for j in range(len(names)) if scale[j] == 0]
    scale[scale == 0] = 1.0
    Js = Jw / scale
    full = np.linalg.svd(Js, full_matrices=len(Js) < len(names))
    sv_all, vt = full[1], full[2]
    sv = np.zeros(len(names))
    sv[: len(sv_all)] = sv_all
    rank = int(np.sum(sv > tol * sv[0])) if sv[0] > 0 else 0
    base_idx = sorted(pivoted_qr_base(Js, names, rank), key=lambda j: natural_key(names[j]))
    base = [names[j] for j in base_idx]
    held = sorted((q for q in names if q not in base), key=natural_key)
    if rank and np.linalg.svd(Js[:, base_idx], compute_uv=False)[-1] <= tol * sv[0]:
        raise NumericalFailure("singular", "the pivoted QR found no base set of full rank")
    # gauges: candidates from the description, verified against the null space of Js
    Vr = vt[:rank]
    accepted, gauges = [], []
    for g in gauge_candidates(robot, names):
        d = g["direction"]
        entry = {"name": g["name"], "kind": g["kind"], "fit": g["fit"],
                 "direction": dict(zip(names, map(float, d)))}
        if g["fit"] > GAUGE_FIT_TOL or not np.any(d):
            entry.update(status="not a parameter direction", gain=None, sine=None)
            gauges.append(entry)
            continue
        v = d * scale
        vn = np.linalg.norm(v)
        gain = float(np.linalg.norm(Js @ v) / (sv[0] * vn)) if sv[0] > 0 else 0.0
        sine = float(np.linalg.norm(Vr @ v) / vn)
        entry.update(gain=gain, sine=sine)
        if gain > tol:
            entry["status"] = "not in the null space"
        elif accepted and np.linalg.matrix_rank(np.array(accepted + [v / vn]),
                                                tol=1e-6) == len(accepted):
            entry["status"] = "dependent on the gauges above"
        else:
            entry["status"] = "gauge"
            accepted.append(v / vn)
        gauges.append(entry)
    null_dim = len(names) - rank
    unexplained = []
    if null_dim > len(accepted):
        N = vt[rank:].T  # scaled null space basis
        if accepted:
            Q = np.linalg.qr(np.array(accepted).T)[0]
            N = N - Q @ (Q.T @ N)
        u2, s2, _ = np.linalg.svd(N, full_matrices=False)
        for c in u2[:, : null_dim - len(accepted)].T:
            unexplained.append(combination(c / scale, names))
    # observability indices of the nonzero singular values
    nz = sv[:rank]
    obs = {"O1": float(np.exp(np.mean(np.log(nz))) / math.sqrt(len(Js))) if rank else 0.0,
           "O2": float(nz[-1] / nz[0]) if rank else 0.0,
           "O3": float(nz[-1]) if rank else 0.0,
           "O4": float(nz[-1] ** 2 / nz[0]) if rank else 0.0}
    # predicted sigma of the base parameters (the others held)
    if noise is not None:
        s_read, noise_model = float(noise), f"noise {noise:g} m on every reading"
    elif dx is not None:
        s_read, noise_model = float(dx) / math.sqrt(12.0), (
            f"quantisation dx = {dx:g} m on every reading: sigma = dx/sqrt(12)")
    else:
        s_read, noise_model = 1.0, "unit reading noise (sigma in metres per metre of noise)"
    dl = locked_sensitivity(pkg, rec)
    var_full = w[:n] * s_read**2 * (1.0 + np.sum(dl**2, axis=1))
    var_pass = w[:n] * s_read**2
    sigma, sigma_passive = {}, {}
    if use_driver:
        noise_model = "not predicted with the driver rows (correlated residuals)"
    elif base_idx and n > len(base_idx):
        Jb = Js[:, base_idx]
        for var, dest in ((var_full, sigma), (var_pass, sigma_passive)):
            cov = _sandwich(Jb, var)
            for a, j in enumerate(base_idx):
                dest[names[j]] = float(math.sqrt(max(cov[a, a], 0.0)) / scale[j])
    return {
        "robot": robot.name, "source": rec.source, "records": n,
        "records_excluded": [{"line": ln, "reason": why} for ln, why in rec.excluded],
        "parameters": names, "scaling": "columns divided by their Euclidean norm",
        "column_norms": dict(zip(names, map(float, scale))), "zero_columns": zero,
        "rank_tol": tol, "rank": rank, "singular_values": [float(v) for v in sv],
        "condition": float(nz[0] / nz[-1]) if rank else math.inf,
        "base": base, "held": held, "gauges": gauges,
        "gauge_count": len(accepted), "null_dim": null_dim, "unexplained": unexplained,
        "observability": obs, "noise_model": noise_model, "reading_sigma": s_read,
        "sigma": sigma, "sigma_passive_only": sigma_passive,
        "locked_gain_rms": float(np.sqrt(np.mean(np.sum(dl**2, axis=1)))),
    }


# ----------------------------------------------------------------------------- report


def print_report(out: dict) -> None:
    n, p = out["records"], len(out["parameters"])
    print(f"{out['robot']}: {n} MRPs from {out['source']}, {p} parameters")
    for e in out["records_excluded"][:10]:
        print(f"  line {e['line']} excluded: {e['reason']}")
    if len(out["records_excluded"]) > 10:
        print(f"  ({len(out['records_excluded']) - 10} more excluded)")
    sv = out["singular_values"]
    print(f"  scaled Jacobian ({out['scaling']}): rank {out['rank']} of {p} "
          f"(singular values > {out['rank_tol']:g} x largest), condition {out['condition']:.4g}")
    print("  singular values: " + " ".join(f"{v:.3g}" for v in sv))
    o = out["observability"]
    print(f"  observability: O1 {o['O1']:.4g}  O2 (1/condition) {o['O2']:.4g}  "
          f"O3 (smallest) {o['O3']:.4g}  O4 {o['O4']:.4g}")
    print(f"  base set ({len(out['base'])}): {', '.join(out['base'])}")
    if out["held"]:
        print(f"  held (outside the base set): {', '.join(out['held'])}")
    print(f"  gauge freedoms: {out['gauge_count']} of {out['null_dim']} null directions named")
    for g in out["gauges"]:
        if g["status"] == "gauge":
            print(f"    {g['name']:<40s} gauge (gain {g['gain']:.1e}, sin to null space "
                  f"{g['sine']:.1e})")
        elif g["status"] == "not a parameter direction":
            print(f"    {g['name']:<40s} not a parameter direction (fit residual "
                  f"{g['fit']:.2g})")
        else:
            print(f"    {g['name']:<40s} {g['status']} (gain {g['gain']:.1e})")
    for text in out["unexplained"]:
        print(f"    unidentified by these MRPs (no gauge): {text}")
    print(f"  predicted sigma ({out['noise_model']}; rms locked gain "
          f"{out['locked_gain_rms']:.3g}):")
    print(f"    {'parameter':<12s} {'sigma':>12s} {'passive only':>14s}")
    for q, s in out["sigma"].items():
        print(f"    {q:<12s} {s:12.3e} {out['sigma_passive_only'][q]:14.3e}")


def plot(out: dict, path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    sv = np.maximum(np.array(out["singular_values"]), 1e-18)
    fig, ax = plt.subplots(figsize=(6, 4))
    k = np.arange(1, len(sv) + 1)
    r = out["rank"]
    ax.semilogy(k[:r], sv[:r], "o", label=f"identifiable ({r})")
    if r < len(sv):
        ax.semilogy(k[r:], sv[r:], "x", label=f"null ({len(sv) - r})")
    ax.axhline(out["rank_tol"] * sv[0], ls="--", color="grey", label="rank tolerance")
    ax.set_xlabel("index")
    ax.set_ylabel("singular value (scaled columns)")
    ax.set_title(f"{out['robot']}: {out['records']} MRPs, rank {r}/{len(sv)}, "
                 f"O1 {out['observability']['O1']:.3g}", fontsize=9)
    ax.legend()
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def dump(out: dict) -> str:
    """JSON text (non-finite numbers as null), as ``mrpgen calibrate --json``."""
    from .calibrate import dump as calibrate_dump

    return calibrate_dump(out)
