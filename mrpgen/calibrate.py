"""``mrpgen calibrate``: measurement CSV -> generated calibration driver -> report (and plot)."""

from __future__ import annotations

import json
import math
from types import SimpleNamespace

import numpy as np

from .data import read_measurements
from .errors import MrpgenError
from .limits import MAX_ITER, MAX_NOISE, MIN_NOISE, parse_number
from .package import c_library

KINDS = ("locked", "driver", "passive")
OUTLIER_THRESHOLD = 4.0  # |normalised residual| above which a record is an outlier
OUTLIER_SHARE = 0.25  # at most this share of the records is excluded as outliers
MAD_SCALE = 1.4826  # median |t| of a standard normal times this is 1
RELOCATE_ROUNDS = 3  # at most this many re-runs of the driver from its own estimate
RELOCATE_TOL = 1e-9  # an estimate moved by less (relative, max over parameters) is unchanged




def parse_noise(text: str) -> dict:
    """``--noise``: one standard deviation [m] for every reading (``2e-5``), or ``kind=value``
    items for the kinds locked, driver, passive, comma-separated, optionally with a plain
    value as the default of the kinds not named (``1e-5,passive=3e-5``)."""
    out, default = {}, None
    for item in (t.strip(" \t") for t in str(text).split(",")):
        kind, eq, value = item.partition("=")
        kind = kind.strip() if eq else None
        value = value if eq else item
        if kind is not None and kind not in KINDS:
            raise MrpgenError(f"--noise: unknown reading kind {kind[:40]!r} "
                              f"(kinds: {', '.join(KINDS)})")
        try:  # plain ASCII decimal only (float() takes '1_0', ' 3', '\u0663', 'infinity')
            v = parse_number(value.strip(" \t"))
        except ValueError:
            v = float("nan")
        if not np.isfinite(v) or v < 0:
            raise MrpgenError(f"--noise: {item[:40]!r}: expected a finite number >= 0 [m] "
                              "or kind=value")
        if kind is None:
            if default is not None:
                raise MrpgenError("--noise: more than one plain value")
            default = v
        elif kind in out:
            raise MrpgenError(f"--noise: {kind} given twice")
        else:
            out[kind] = v
        if v > MAX_NOISE:
            raise MrpgenError(f"--noise: {item[:40]!r}: larger than {MAX_NOISE:g} [m]")
        if 0.0 < v < MIN_NOISE:
            raise MrpgenError(f"--noise: {item[:40]!r}: neither 0 nor at least "
                              f"{MIN_NOISE:g} [m]")
    return {k: out.get(k, default) for k in KINDS}


def noise_model(noise=None, dx: float | None = None) -> dict | None:
    """The reading noise model: {"sigma": {kind: metres or None}, "text": ...}; ``noise`` a
    number, a ``--noise`` text or a {kind: sigma} dict; else the quantisation step ``dx``
    (sigma = dx / sqrt(12) for every reading); None when neither is given."""
    if noise is not None:
        if isinstance(noise, dict):
            sig = {k: (None if noise.get(k) is None else float(noise[k])) for k in KINDS}
        elif isinstance(noise, str):
            sig = parse_noise(noise)
        else:
            sig = {k: float(noise) for k in KINDS}
        text = "noise " + ", ".join(f"{k} {'not given' if v is None else f'{v:g} m'}"
                                    for k, v in sig.items())
        return {"sigma": sig, "text": text}
    if dx:
        s = float(dx) / np.sqrt(12.0)
        return {"sigma": dict.fromkeys(KINDS, s),
                "text": f"quantisation dx = {dx:g} m on every reading: sigma = dx/sqrt(12) "
                        f"= {s:.3g} m"}
    return None


def _subset(meas, idx):
    """The records ``idx`` of a Measurements (what the drivers and identify read of it)."""
    idx = np.asarray(idx, dtype=int)
    return SimpleNamespace(schemes=np.asarray(meas.schemes)[idx],
                           passive=np.asarray(meas.passive)[idx],
                           readings=np.asarray(meas.readings)[idx],
                           weights=np.asarray(meas.weights)[idx],
                           rows=[meas.rows[j] for j in idx])


def run(robot, pkg, csv_path: str, use_driver: bool = False, names: list[str] | None = None,
        engine: str = "python", max_iter: int = MAX_ITER, dx: float | None = None,
        gauge_fix: bool = True, noise=None, outlier_threshold: float | None = None,
        outlier_test: bool = True, validate: str | None = None) -> dict:
    """Calibrate from a measurement file; the result as a JSON-ready dict.

    On a rank-deficient parameter set (``gauge_fix``) the identifiable part is estimated: the
    parameters outside the base set that ``mrpgen identify`` chooses for these records (at the
    start values) are held at their start values and the base set is calibrated; ``held``
    says which and why (docs/calibration.md, "Gauge fixing"). Not when the records would fit
    the base set exactly (no more residuals than base parameters): then it stays
    ``rank_deficient``.

    Noise model (``noise``: metres, ``kind=value`` text or dict; else ``dx``: dx/sqrt(12)):
    sigma of the estimate propagated from the readings (locked ones through the model MRP's
    sensitivity to them), and the outlier test (``outlier_test``; threshold default
    OUTLIER_THRESHOLD with a noise model, off without one unless ``outlier_threshold`` is
    given): the record of the largest normalised residual beyond the threshold is excluded and
    the fit repeated, at most OUTLIER_SHARE of the records (docs/calibration.md, "Outliers").
    ``validate``: a second measurement file predicted with the estimate."""
    meas = read_measurements(csv_path, robot)
    if names:
        unknown = [n for n in names if n not in robot.parameter_names]
        if unknown:
            raise MrpgenError(f"--calibrate: unknown parameter(s) {', '.join(unknown)} "
                              f"(parameters: {', '.join(robot.parameter_names)})")
    model = noise_model(noise, dx)
    if model:
        need = ["locked", "passive"] + (["driver"] if use_driver else [])
        missing = [k for k in need if model["sigma"][k] is None]
        if missing:
            raise MrpgenError(f"--noise: no value for the {' and '.join(missing)} readings "
                              "(give kind=value or a plain default)")
    threshold = None
    if outlier_test:
        threshold = (float(outlier_threshold) if outlier_threshold is not None
                     else OUTLIER_THRESHOLD if model else None)
    keep = list(range(len(meas.rows)))
    out = _fit(robot, pkg, meas, keep, use_driver, names, engine, max_iter, gauge_fix)
    flagged = []
    most = int(OUTLIER_SHARE * len(keep))
    stats = None
    readmitted = False
    for _ in range(4 * most + 4):  # bounded: each pass excludes one record or re-admits
        if model is None and threshold is None:
            break  # nothing to propagate (and no per-record cost for the plain driver)
        stats = _propagate(robot, pkg, _subset(meas, keep), out, model, use_driver)
        if threshold is None:
            break
        line = None
        if stats is not None and len(stats["t"]) and (out["status"] == "converged"):
            worst = int(np.argmax(np.abs(stats["t"])))
            t = float(stats["t"][worst])
            if abs(t) > threshold:
                line, scheme = stats["lines"][worst], stats["schemes"][worst]
        elif out["status"] != "rank_deficient" and out.get("_residuals"):
            # no usable fit (not converged, or its model MRPs not found from the readings at
            # the estimate): the record of the largest residual, when it stands out of the
            # others' (beyond the threshold times their robust scale), is excluded
            # provisionally; kept only if the fit then converges, and re-tested held out
            res = np.abs([r["residual"] for r in out["_residuals"]])
            worst = out["_residuals"][int(np.argmax(res))]
            if res.max() > threshold * MAD_SCALE * np.median(res):
                line, scheme, t = worst["line"], worst["scheme"], float("nan")
        if line is None:
            # held-out test of the excluded records at this estimate: re-admit those that fit
            back = [] if readmitted or not flagged or stats is None else [
                f for f, th in zip(flagged, _held_out(robot, pkg, meas, flagged, out, stats,
                                                      model, use_driver))
                if np.isfinite(th) and abs(th) <= threshold]
            if not back:
                break
            readmitted = True
            flagged = [f for f in flagged if f not in back]
            keep = sorted(keep + [meas.rows.index(f["line"]) for f in back])
            out = _fit(robot, pkg, meas, keep, use_driver, names, engine, max_iter, gauge_fix)
            continue
        if len(flagged) >= most:
            out["outlier_message"] = (f"stopped after {len(flagged)} outliers (at most "
                                      f"{OUTLIER_SHARE:.0%} of the records): line {line} "
                                      f"still at {t:+.3g}")
            break
        if len(keep) - 1 <= len(out["sigma"]):
            out["outlier_message"] = (f"line {line} at {t:+.3g} kept: excluding it would "
                                      f"leave no redundancy")
            break
        flagged.append({"line": line, "scheme": scheme, "normalised": t,
                        "round": len(flagged) + 1,
                        "fit": "converged" if np.isfinite(t) else out["status"]})
        keep.remove(meas.rows.index(line))
        out = _fit(robot, pkg, meas, keep, use_driver, names, engine, max_iter, gauge_fix)
    provisional = [f for f in flagged if not np.isfinite(f["normalised"])]
    if provisional and out["status"] != "converged":
        # excluding the records of largest residual did not give a converged fit: keep them
        flagged = [f for f in flagged if f not in provisional]
        keep = sorted(keep + [meas.rows.index(f["line"]) for f in provisional])
        out = _fit(robot, pkg, meas, keep, use_driver, names, engine, max_iter, gauge_fix)
        stats = _propagate(robot, pkg, _subset(meas, keep), out, model, use_driver)
        out["outlier_message"] = (f"the fit does not converge; excluding the record(s) of "
                                  f"largest residual (line(s) "
                                  f"{', '.join(str(f['line']) for f in provisional)}) did not "
                                  f"help: kept")
    if flagged and stats is not None:
        for f, th in zip(flagged, _held_out(robot, pkg, meas, flagged, out, stats, model,
                                            use_driver)):
            f["held_out"] = th
    out["records"] = len(meas.rows)
    out["noise_model"] = model and model["text"]
    out["outlier_threshold"] = threshold
    out.setdefault("outlier_message", "")
    out["sigma_residual"] = dict(out["sigma"])  # the driver's: s^2 (J^T J)^-1, s^2 = SSR/(n-p)
    if model and stats is not None and out["status"] == "converged":
        out["sigma"] = dict(zip(stats["names"], map(float, stats["sigma"])))
        out["sigma_source"] = "noise model, propagated (locked readings included)"
    else:
        out["sigma_source"] = "residuals (s^2 = SSR/(n - p))"
    unit = dx or 1.0
    est = np.array([out["parameters"][q] for q in pkg.PARAMETERS])
    # the flagged records at the final estimate (NaN where their model MRP is not found)
    if flagged:
        pred = predict(robot, pkg, _subset(meas, [meas.rows.index(f["line"]) for f in flagged]),
                       est, use_driver)
        at = {r["line"]: r for r in pred["records"]}
        for f in flagged:
            r = at.get(f["line"])
            f["residual"] = r["error"] / unit if r else float("nan")
            f["reason"] = (f"normalised residual {f['normalised']:+.3g} beyond "
                           f"{threshold:g} (round {f['round']})" if np.isfinite(f["normalised"])
                           else f"largest residual of a fit that ended {f['fit']} "
                           f"(round {f['round']})")
            if np.isfinite(f.get("held_out", np.nan)):
                f["reason"] += f"; held out at the final estimate {f['held_out']:+.3g}"
    out["outliers"] = flagged
    norm = dict(zip(stats["lines"], stats["t"])) if stats is not None else {}
    out["residual_unit"] = "dx" if dx else "m"
    out["dx"] = dx
    out["record_residuals"] = [
        dict(r, residual=r["residual"] / unit,
             **({"driver_residual": r["driver_residual"] / unit}
                if "driver_residual" in r else {}),
             **({"normalised": float(norm[r["line"]])} if r["line"] in norm else {}))
        for r in out.pop("_residuals")]
    out["file"] = str(csv_path)
    out["validation"] = None
    if validate is not None:
        vm = read_measurements(validate, robot)
        v = predict(robot, pkg, vm, est, use_driver,
                    stats if model and out["status"] == "converged" else None)
        for r in v["records"]:
            r["error"] /= unit
            if "expected_sd" in r:
                r["expected_sd"] /= unit
            if "driver_error" in r:
                r["driver_error"] /= unit
        v["rms"] = v["rms"] / unit
        if v["expected_rms"] is not None:
            v["expected_rms"] /= unit
        v["max"] = v["max"] / unit
        v["file"] = str(validate)
        out["validation"] = v
    return out


def _fit(robot, pkg, meas, keep, use_driver, names, engine, max_iter, gauge_fix) -> dict:
    """The driver on the records ``keep`` of ``meas``, with the gauge fixing of ``run``."""
    meas = _subset(meas, keep)
    out = _relocated(pkg, meas, use_driver, names, engine, max_iter)
    out["held"] = None
    if gauge_fix and out["status"] == "rank_deficient":
        from . import identify

        calibrated = names or [q for q, f in zip(pkg.PARAMETERS, pkg.CALIBRATE) if f]
        rec = identify.records_from_measurements(robot, pkg, meas)
        ana = identify.analyse(robot, pkg, rec, calibrated, use_driver=use_driver)
        rows = ana["records"] * (2 if use_driver else 1)
        if ana["held"] and ana["base"] and rows <= len(ana["base"]):
            out["message"] = ((out["message"] or out["unidentifiable"]) + f"; not gauge-fixed: "
                              f"{rows} residuals for the {len(ana['base'])} parameters of the "
                              f"base set leave no redundancy")
        elif ana["held"] and ana["base"]:
            first = out
            out = _relocated(pkg, meas, use_driver, ana["base"], engine, max_iter)
            gauges = [g["name"] for g in ana["gauges"] if g["status"] == "gauge"]
            why = (f"rank {ana['rank']} < {len(calibrated)}: these records cannot identify "
                   f"them; held at their start values, the base set of `mrpgen identify` "
                   f"calibrated")
            if gauges:
                why += f" (gauge freedoms: {', '.join(gauges)}"
                why += (f"; {len(ana['unexplained'])} more unidentified combination(s))"
                        if ana["unexplained"] else ")")
            out["held"] = {"parameters": ana["held"], "reason": why,
                           "rank": ana["rank"], "gauges": gauges,
                           "unidentified": ana["unexplained"],
                           "first_attempt": first["message"] or first["unidentifiable"]}
    return out


def _model_readings(pkg, rec, params) -> np.ndarray:
    """(n, M) the model readings at each record's model MRP pose."""
    return np.array([pkg.ik(x, params) for x in rec.poses]).reshape(len(rec.poses), pkg.M)


def predict(robot, pkg, meas, params, use_driver=False, stats=None) -> dict:
    """Every record of ``meas`` predicted at ``params``: the model MRP located from its
    locked readings (the driver's screening and fit_pose guess), the predicted passive reading
    against the measured one. Gauge-invariant (readings only). Errors in metres. With the
    ``stats`` of a fit under a noise model (``_propagate``) also the expected standard
    deviation of each error, sqrt(var(e) + J C J^T) (the record held out), and its rms."""
    from . import identify

    p = np.asarray(params, dtype=float)
    rec = identify.records_from_measurements(robot, pkg, meas, params=p)
    theta0 = _model_readings(pkg, rec, p)
    sd = None
    if stats is not None and len(rec.schemes):
        J, _, a, _, _, _ = _rows(pkg, rec, p, stats["names"], stats["sig"], False)
        sd = np.sqrt(a + np.einsum("ij,jk,ik->i", J, stats["cov"], J)) * stats["robust"]
    rows = []
    for j, (s, k, t) in enumerate(zip(rec.schemes, rec.passive, rec.readings)):
        sc = pkg.SCHEMES[s]
        i = sc.passive[k]
        item = {"line": rec.lines[j], "scheme": sc.label, "passive": pkg.ACTUATORS[i],
                "measured": float(t[i]), "predicted": float(theta0[j, i]),
                "error": float(t[i] - theta0[j, i])}
        if use_driver:
            item["driver_error"] = float(t[sc.driver] - theta0[j, sc.driver])
        if sd is not None:
            item["expected_sd"] = float(sd[j])
        rows.append(item)
    err = np.array([r["error"] for r in rows])
    return {"records": rows, "records_total": len(meas.rows),
            "expected_rms": (float(np.sqrt(np.mean(sd**2))) if sd is not None and len(sd)
                             else None),
            "records_excluded": [{"line": ln, "reason": why} for ln, why in rec.excluded],
            "rms": float(np.sqrt(np.mean(err**2))) if len(err) else float("nan"),
            "max": float(np.abs(err).max()) if len(err) else float("nan")}


def _propagate(robot, pkg, meas, out, model, use_driver) -> dict | None:
    """At the estimate of ``out``, for the records it used: the residuals normalised by their
    predicted standard deviation and the covariance of the estimate, both from the noise
    ``model`` (unit noise on every reading without one; the normalised residuals then divided
    by a robust scale, MAD_SCALE x their median |t|).

    Residual rows e (passive; + driver with ``use_driver``) of record r depend on the readings
    through de/dtheta = +1 at the row's own reading and -d theta0/d theta_l at the locked ones
    (``identify.locked_sensitivity``), so var(e) = s_own^2 + sum_l (d theta0/d theta_l)^2 s_l^2
    and the two rows of a record covary by sum_l (d theta0_i/d theta_l)(d theta0_j/d theta_l)
    s_l^2. With weighted, column-scaled rows A = U S V^T (the driver's least squares), the
    covariance of the estimate is A^+ V A^+^T (identify's sandwich, here with the pair terms)
    and the residual covariance (I - H) V (I - H), H = U U^T, whose diagonal gives the
    normalisation: r_k / (sigma_k sqrt(1 - h_kk)) when V = sigma^2 I."""
    from . import identify

    names = list(out["sigma"])
    est = np.array([out["parameters"][q] for q in pkg.PARAMETERS])
    if out["status"] == "rank_deficient" or not names or not np.all(np.isfinite(est)):
        return None
    used = {r["line"] for r in out.get("_residuals", [])}
    keep = [j for j, ln in enumerate(meas.rows) if ln in used]
    if len(keep) <= len(names):
        return None
    rec = identify.records_from_measurements(robot, pkg, _subset(meas, keep), params=est)
    n = len(rec.schemes)
    if n <= len(names):
        return None
    sig = dict.fromkeys(KINDS, 1.0) if model is None else model["sigma"]
    J, e, a, c, lines, schemes = _rows(pkg, rec, est, names, sig, use_driver)
    w = rec.weights / rec.weights.max()
    if use_driver:
        c = w * c
        w = np.concatenate([w, w])
    if not np.all(np.isfinite(J)):
        return None
    a_own = a  # unweighted
    a = w * a
    Jw = J * np.sqrt(w)[:, None]
    scale = np.linalg.norm(Jw, axis=0)
    scale[scale == 0] = 1.0
    U, sv, Vt = np.linalg.svd(Jw / scale, full_matrices=False)
    if sv[-1] <= 0:
        return None
    M = U.T @ (U * a[:, None])  # U^T V U
    hv = np.sum(U**2, axis=1) * a  # diag(H V)
    if c is not None:
        cross = U[:n].T @ (U[n:] * c[:, None])
        M = M + cross + cross.T
        hkk2 = np.sum(U[:n] * U[n:], axis=1) * c  # H_kk' V_k'k
        hv = hv + np.concatenate([hkk2, hkk2])
    var_e = a - 2 * hv + np.einsum("ij,jk,ik->i", U, M, U)
    # sd of the unweighted residual; a row of weight 0 (underflow of weight / largest) has no
    # leverage: its own variance
    pos = w > 0
    sd = np.sqrt(a_own)
    sd[pos] = np.sqrt(np.maximum(var_e[pos], 0.0) / w[pos])
    with np.errstate(divide="ignore", invalid="ignore"):
        t = np.where(sd > 0, e / np.where(sd > 0, sd, 1.0), 0.0)
    cov = (Vt.T / sv) @ M @ (Vt / sv[:, None])
    sigma = np.sqrt(np.maximum(np.diag(cov), 0.0)) / scale
    if use_driver:  # a record is as bad as the worse of its two residuals
        t = np.where(np.abs(t[:n]) >= np.abs(t[n:]), t[:n], t[n:])
    robust = 1.0
    if model is None:
        med = np.median(np.abs(t))
        robust = MAD_SCALE * med if med > 0 else 1.0
    return {"t": t / robust, "lines": lines, "schemes": schemes, "names": names,
            "sd": robust * sd,
            "sigma": sigma, "cov": cov / np.outer(scale, scale), "robust": robust, "sig": sig,
            "est": est}


def _rows(pkg, rec, est, names, sig, use_driver):
    """Residual rows of located records at ``est``: J (rows, p) in ``names``, e, the variance
    a of every row from the noise ``sig`` and the covariance c of a record's passive and
    driver rows (None without ``use_driver``); passive rows first, then driver rows."""
    from . import identify

    n = len(rec.schemes)
    cols = [list(pkg.PARAMETERS).index(q) for q in names]
    sch = [pkg.SCHEMES[s] for s in rec.schemes]
    pas = np.array([sc.passive[k] for sc, k in zip(sch, rec.passive)], dtype=int)
    drv = np.array([sc.driver for sc in sch], dtype=int)
    ar = np.arange(n)
    theta0 = _model_readings(pkg, rec, est)
    locked = np.zeros((n, pkg.M), dtype=bool)
    for r, sc in enumerate(sch):
        locked[r, list(sc.locked)] = True
    s_l2 = np.where(locked, sig["locked"] ** 2, 0.0)
    dl = identify.locked_sensitivity(pkg, rec)
    J = rec.sens[ar, pas][:, cols]
    e = rec.readings[ar, pas] - theta0[ar, pas]
    a = sig["passive"] ** 2 + np.sum(dl**2 * s_l2, axis=1)
    c = None
    if use_driver:
        dd = identify.locked_sensitivity(pkg, rec, driver=True)
        J = np.concatenate([J, rec.sens[ar, drv][:, cols]])
        e = np.concatenate([e, rec.readings[ar, drv] - theta0[ar, drv]])
        a = np.concatenate([a, sig["driver"] ** 2 + np.sum(dd**2 * s_l2, axis=1)])
        c = np.sum(dl * dd * s_l2, axis=1)
    return J, e, a, c, list(rec.lines), [sc.label for sc in sch]


def _held_out(robot, pkg, meas, flagged, out, stats, model, use_driver) -> list:
    """Normalised prediction errors of the ``flagged`` (excluded) records at the estimate of
    ``stats``: e / sqrt(var(e) + J C J^T) (the record not in the fit), NaN where its model
    MRP is not found."""
    from . import identify

    idx = [meas.rows.index(f["line"]) for f in flagged]
    rec = identify.records_from_measurements(robot, pkg, _subset(meas, idx), params=stats["est"])
    if not len(rec.schemes):
        return [float("nan")] * len(flagged)
    J, e, a, _, lines, _ = _rows(pkg, rec, stats["est"], stats["names"], stats["sig"],
                                 use_driver)
    t = e / np.sqrt(a + np.einsum("ij,jk,ik->i", J, stats["cov"], J)) / stats["robust"]
    n = len(lines)
    if use_driver:
        t = np.where(np.abs(t[:n]) >= np.abs(t[n:]), t[:n], t[n:])
    got = dict(zip(lines, map(float, t)))
    return [got.get(f["line"], float("nan")) for f in flagged]


def _relocated(pkg, meas, use_driver, names, engine, max_iter) -> dict:
    """The driver from the nominal parameters, then again from its own estimate until the
    estimate and the records it uses stop changing (at most RELOCATE_ROUNDS re-runs).

    The driver locates each record's model MRP once, at its start values, and then follows it
    as the parameters move. Far from home, at nominal parameters that miss the readings by
    centimetres, that first location can land on another motion reversal of the same 1-DOF
    curve, or find none: the record is then fitted to the wrong reversal (the fit stops in a
    spurious minimum), or it loses its MRP on the way and holds every step back (the fit ends
    ``no_convergence``), or it is left out. A re-run from the estimate, or from the last
    iterate of a fit held back so, locates every record afresh where the model is closer
    (docs/calibration.md, "Re-location at the estimate"). A re-run that changes nothing is
    dropped, so the estimate is the first run's bit for bit then."""
    out = _drive(pkg, meas, use_driver, names, engine, max_iter)
    first = {"records_used_first": out["records_used"], "first_status": out["status"]}
    rounds, moved = 0, 0.0
    while rounds < RELOCATE_ROUNDS and _relocatable(out):
        p = np.array([out["parameters"][q] for q in pkg.PARAMETERS])
        again = _drive(pkg, meas, use_driver, names, engine, max_iter, params0=p)
        if again["status"] != "converged" and not (
                out["status"] != "converged" and _relocatable(again)
                and again["iterations"][-1]["rms"] < out["iterations"][-1]["rms"]):
            break  # a converged estimate is kept; a held-back fit only for a better one
        q = np.array([again["parameters"][n] for n in pkg.PARAMETERS])
        step = float(np.max(np.abs(q - p) / np.maximum(1.0, np.abs(p))))
        if (out["status"] == "converged" and step <= RELOCATE_TOL
                and again["records_used"] == out["records_used"]):
            break
        rounds += 1
        moved = max(moved, float(np.max(np.abs(q - p))))
        n0 = len(out["iterations"])
        again["iterations"] = out["iterations"] + [
            dict(h, iteration=n0 + i) for i, h in enumerate(again["iterations"][1:])]
        out = again
    out["relocation"] = dict(first, rounds=rounds, records_used=out["records_used"],
                             largest_change=moved)
    return out


def _relocatable(out: dict) -> bool:
    """A fit worth re-running from its estimate: converged, or held back by a record whose
    model MRP was no longer found (a branch lost on the way; not a model MRP that left a
    stroke, which is reported as it is, nor a fit that ran out of iterations or diverged)."""
    if out["status"] == "converged":
        return True
    last = out["iterations"][-1] if out["iterations"] else None
    lost = out.get("record_lost") or {}
    return (out["status"] == "no_convergence"
            and str(lost.get("reason", "")).startswith("no model MRP")
            and last is not None and np.isfinite(last["rms"])
            and all(np.isfinite(v) for v in last["parameters"].values())
            and len(out["iterations"]) > 1 and last["rms"] < out["iterations"][0]["rms"])


def _drive(pkg, meas, use_driver, names, engine, max_iter, params0=None) -> dict:
    """One run of the generated driver (``engine``) on the measurements, from ``params0``
    (default the nominal parameters)."""
    cal = __import__(pkg.__name__ + ".calibration", fromlist=["calibrate"])
    if engine == "c":
        c = c_library(pkg).calibrate(meas.schemes, meas.readings, meas.passive, meas.weights,
                                      params0=params0, calibrate=names,
                                      use_driver=use_driver, max_iter=max_iter)
        calibrated = names or [q for q, f in zip(pkg.PARAMETERS, pkg.CALIBRATE) if f]
        excluded = c["records_excluded"]  # the reasons of the Python driver (record_reason)
        lost = c["record_lost"]
        status = {"ok": "converged"}.get(c["status"], c["status"])
        message = {"no_records": f"no usable records: all {len(meas.schemes)} excluded",
                   "no_convergence": (f"not converged in {max_iter} iterations"
                                      if len(c["history"]) == max_iter + 1
                                      else "no step decreased the residual")}.get(status, "")
        if status == "no_convergence" and lost:
            message += (f"; steps were cut back where record index {lost[0]} lost its model "
                        f"MRP ({lost[1]})")
        out = {"status": status, "message": message,
               "parameters": dict(zip(pkg.PARAMETERS, map(float, c["parameters"]))),
               "sigma": {q: float(c["sigma"][pkg.PARAMETERS.index(q)]) for q in calibrated},
               "iterations": [{"iteration": i, "parameters": dict(zip(pkg.PARAMETERS,
                                                                      map(float, h[:-1]))),
                               "rms": float(h[-1])} for i, h in enumerate(c["history"])],
               "rank": c["rank"], "condition": float(c["condition"]),
               "records_used": c["records_used"],
               "unidentifiable": " ".join(f"{v:+.3g}*{q}" for q, v in
                                          zip(pkg.PARAMETERS, c["null_vector"]) if abs(v) > 1e-12)}
        used = np.flatnonzero(np.asarray(c["record_status"]) == 0)
        resid = np.asarray(c["residuals"])[used]
    else:
        res = cal.calibrate(meas.schemes, meas.readings, meas.passive, meas.weights,
                            params0=params0, calibrate=names, use_driver=use_driver,
                            max_iter=max_iter)
        excluded, lost = res.records_excluded, res.record_lost
        out = {"status": res.status, "parameters": res.parameters, "sigma": res.sigma,
               "iterations": res.iterations, "rank": res.rank, "condition": res.condition,
               "records_used": res.records_used, "unidentifiable": res.unidentifiable,
               "message": res.message}
        used = np.flatnonzero(np.asarray(res.record_status) == 0)
        resid = np.asarray(res.residuals).reshape(len(used), -1) if len(used) else \
            np.zeros((0, 1))
    if out["status"] == "no_convergence":
        out["message"] += _still_falling(out["iterations"], max_iter)
    # per used record: its CSV line, scheme, residual (reading - model MRP) at the estimate
    out["_residuals"] = []
    if len(resid) == len(used):
        for r, e in zip(used, resid):
            sc = pkg.SCHEMES[meas.schemes[r]]
            item = {"line": meas.rows[r], "scheme": sc.label,
                    "passive": pkg.ACTUATORS[sc.passive[meas.passive[r]]],
                    "residual": float(e[0])}
            if use_driver:
                item["driver_residual"] = float(e[1])
            out["_residuals"].append(item)
    out["records_excluded"] = [{"line": meas.rows[r], "reason": why} for r, why in excluded]
    # a used record whose model MRP was lost (or left a stroke) at the last rejected step
    out["record_lost"] = lost and {"line": meas.rows[lost[0]], "reason": lost[1]}
    out["records"] = len(meas.schemes)
    out["engine"] = engine
    return out


def _still_falling(iterations, max_iter: int) -> str:
    """A hint for a fit stopped by the iteration limit while its residual still falls (a
    weakly identified direction: Gauss-Newton then converges slowly), else ''."""
    rms = [it.get("rms") for it in iterations or [] if isinstance(it, dict)]
    if len(rms) < 3 or len(rms) != max_iter + 1 or not all(
            isinstance(r, float) and math.isfinite(r) for r in rms[-2:]):
        return ""
    if not rms[-1] < rms[-2] * (1.0 - 1e-9):
        return ""
    return (f"; the residual still falls (rms {rms[-2]:.6g} -> {rms[-1]:.6g} in the last "
            "iteration): more --max-iter may converge (a weakly identified direction "
            "converges slowly)")


def summary(out: dict) -> str:
    it = out["iterations"]
    rms0 = it[0]["rms"] if it else float("nan")
    rms1 = it[-1]["rms"] if it else float("nan")
    head = (f"{len(out['sigma'])} parameters" if out["status"] == "converged"
            else f"{out['status']}: {len(out['sigma'])} parameters NOT estimated")
    if out.get("held"):
        head += f" ({len(out['held']['parameters'])} held)"
    if out.get("outliers"):
        head += f" ({len(out['outliers'])} outlier(s) excluded)"
    return (f"{head} from {out['records_used']} MRPs, rms residual before {rms0:.3g} after "
            f"{rms1:.3g}, condition {out['condition']:.3g}")


def print_report(out: dict) -> None:
    names = list(out["sigma"])
    print(f"{out['file']}: {out['records']} records, {out['records_used']} used "
          f"({out['engine']} driver)")
    for e in out["records_excluded"]:
        print(f"  line {e['line']} excluded: {e['reason']}")
    print("  iter " + " ".join(f"{n:>14s}" for n in names) + f" {'rms residual':>14s}")
    for h in out["iterations"]:
        print(f"  {h['iteration']:4d} " + " ".join(f"{h['parameters'][n]:14.9f}" for n in names)
              + f" {h['rms']:14.3e}")
    print("  sigma" + " ".join(f"{out['sigma'][n]:14.2e}" for n in names)
          + f"  ({out.get('noise_model') or 'from the residuals'})")
    if out.get("sigma_source", "").startswith("noise"):
        print("  s.res" + " ".join(f"{out['sigma_residual'].get(n, float('nan')):14.2e}"
                                   for n in names) + "  (from the residuals, s^2 = SSR/(n-p))")
    if out.get("record_lost"):
        print(f"  line {out['record_lost']['line']}: model MRP lost at a rejected step: "
              f"{out['record_lost']['reason']}")
    if out["status"] != "converged":
        print(f"  {out['status']}: {out.get('message') or out['unidentifiable']}")
    if out.get("held"):
        print(f"  held: {', '.join(out['held']['parameters'])}: {out['held']['reason']}")
    rel = out.get("relocation") or {}
    if rel.get("rounds"):
        print(f"  model MRPs re-located at the estimate ({rel['rounds']} re-run(s) of the "
              f"driver): {rel['records_used']} records used ({rel['records_used_first']} at "
              f"the nominal start), parameters moved by up to {rel['largest_change']:.3g}")
    _print_residuals(out)
    _print_outliers(out)
    _print_validation(out)
    print(summary(out))


def _print_outliers(out: dict) -> None:
    th = out.get("outlier_threshold")
    if th is None:
        print("  outlier test: off" + ("" if out.get("noise_model") else
                                        " (give --dx or --noise, or --outlier-threshold)"))
        return
    unit = out.get("residual_unit", "m")
    fl = out.get("outliers") or []
    print(f"  outlier test (|normalised residual| > {th:g}, re-fit): "
          + (f"{len(fl)} record(s) excluded" if fl else "no outlier"))
    for f in fl:
        res = "n/a" if not np.isfinite(f["residual"]) else f"{f['residual']:+.4g} {unit}"
        print(f"    line {f['line']:>6}  residual {res}  {f['scheme']}: {f['reason']}")
    if out.get("outlier_message"):
        print(f"    {out['outlier_message']}")


def _print_validation(out: dict) -> None:
    v = out.get("validation")
    if not v:
        return
    unit = out.get("residual_unit", "m")
    fmt = "{:+10.3f}" if unit == "dx" else "{:+12.3e}"
    print(f"  validation on {v['file']}: {len(v['records'])} of {v['records_total']} records "
          f"predicted, measured - predicted passive reading ({unit}):")
    for e in v["records_excluded"]:
        print(f"    line {e['line']:>6}  not predicted: {e['reason']}")
    rows = v["records"]
    shown = rows if len(rows) <= RESIDUAL_ROWS else sorted(
        rows, key=lambda r: -abs(r["error"]))[:20]
    for r in shown:
        print(f"    line {r['line']:>6}  {fmt.format(r['error'])}  {r['scheme']}")
    exp = (f"; expected from the noise model {v['expected_rms']:.4g} {unit}"
           if v.get("expected_rms") is not None else "")
    print(f"  validation rms {v['rms']:.4g} {unit}, max {v['max']:.4g} {unit} "
          f"({len(rows)} records{exp})")


RESIDUAL_ROWS = 100  # the table lists every record up to this many, else the largest 20


def _print_residuals(out: dict) -> None:
    rows = out.get("record_residuals") or []
    if not rows:
        return
    unit = "dx" if out.get("residual_unit") == "dx" else "m"
    fmt = "{:+10.3f}" if unit == "dx" else "{:+12.3e}"
    shown = rows
    if len(rows) > RESIDUAL_ROWS:
        shown = sorted(rows, key=lambda r: -abs(r["residual"]))[:20]
        print(f"  residuals at the final parameters ({unit}): the 20 largest of {len(rows)} "
              "(all in --json)")
    else:
        print(f"  residuals at the final parameters, reading - model MRP ({unit}"
              + (f", dx = {out['dx']:g} m" if unit == "dx" else "") + "):")
    for r in shown:
        drv = (f"  driver {fmt.format(r['driver_residual'])}" if "driver_residual" in r
               else "")
        print(f"    line {r['line']:>6}  {fmt.format(r['residual'])}{drv}  {r['scheme']}")


def plot(out: dict, path: str) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    names = list(out["sigma"])
    it = out["iterations"]
    fig, (a, b) = plt.subplots(1, 2, figsize=(10, 4))
    x = [h["iteration"] for h in it]
    a.semilogy(x, [max(h["rms"], 1e-18) for h in it], "o-")
    a.set_xlabel("iteration")
    a.set_ylabel("rms MRP residual [m]")
    p0 = it[0]["parameters"]
    for n in names:
        b.plot(x, [h["parameters"][n] - p0[n] for h in it], "o-", label=n)
    b.set_xlabel("iteration")
    b.set_ylabel("change from the start value")
    b.legend()
    fig.suptitle(summary(out), fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def dump(out: dict) -> str:
    def clean(v):
        if isinstance(v, float) and not np.isfinite(v):
            return None
        if isinstance(v, dict):
            return {k: clean(x) for k, x in v.items()}
        if isinstance(v, (list, tuple)):
            return [clean(x) for x in v]
        return v

    return json.dumps(clean(out), indent=2)
