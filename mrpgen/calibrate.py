"""``mrpgen calibrate``: measurement CSV -> generated calibration driver -> report (and plot)."""

from __future__ import annotations

import json

import numpy as np

from .data import read_measurements
from .errors import MrpgenError
from .package import c_library


def run(robot, pkg, csv_path: str, use_driver: bool = False, names: list[str] | None = None,
        engine: str = "python", max_iter: int = 20, dx: float | None = None,
        gauge_fix: bool = True) -> dict:
    """Calibrate from a measurement file; the result as a JSON-ready dict.

    On a rank-deficient parameter set (``gauge_fix``) the identifiable part is estimated: the
    parameters outside the base set that ``mrpgen identify`` chooses for these records (at the
    start values) are held at their start values and the base set is calibrated; ``held``
    says which and why (docs/calibration.md, "Gauge fixing"). Not when the records would fit
    the base set exactly (no more residuals than base parameters): then it stays
    ``rank_deficient``."""
    meas = read_measurements(csv_path, robot)
    if names:
        unknown = [n for n in names if n not in robot.parameter_names]
        if unknown:
            raise MrpgenError(f"--calibrate: unknown parameter(s) {', '.join(unknown)} "
                              f"(parameters: {', '.join(robot.parameter_names)})")
    out = _drive(pkg, meas, use_driver, names, engine, max_iter)
    out["held"] = None
    if gauge_fix and out["status"] == "rank_deficient":
        from . import identify

        calibrated = names or [q for q, f in zip(pkg.PARAMETERS, pkg.CALIBRATE) if f]
        rec = identify.records_from_measurements(robot, pkg, meas, source=str(csv_path))
        ana = identify.analyse(robot, pkg, rec, calibrated, use_driver=use_driver)
        rows = ana["records"] * (2 if use_driver else 1)
        if ana["held"] and ana["base"] and rows <= len(ana["base"]):
            out["message"] = ((out["message"] or out["unidentifiable"]) + f"; not gauge-fixed: "
                              f"{rows} residuals for the {len(ana['base'])} parameters of the "
                              f"base set leave no redundancy")
        elif ana["held"] and ana["base"]:
            first = out
            out = _drive(pkg, meas, use_driver, ana["base"], engine, max_iter)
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
    out["residual_unit"] = "dx" if dx else "m"
    out["dx"] = dx
    out["record_residuals"] = [
        dict(r, residual=r["residual"] / dx if dx else r["residual"],
             **({"driver_residual": r["driver_residual"] / dx if dx else r["driver_residual"]}
                if "driver_residual" in r else {}))
        for r in out.pop("_residuals")]
    out["file"] = str(csv_path)
    return out


def _drive(pkg, meas, use_driver, names, engine, max_iter) -> dict:
    """One run of the generated driver (``engine``) on the measurements."""
    cal = __import__(pkg.__name__ + ".calibration", fromlist=["calibrate"])
    if engine == "c":
        c = c_library(pkg).calibrate(meas.schemes, meas.readings, meas.passive, meas.weights,
                                      calibrate=names, use_driver=use_driver, max_iter=max_iter)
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
                            calibrate=names, use_driver=use_driver, max_iter=max_iter)
        excluded, lost = res.records_excluded, res.record_lost
        out = {"status": res.status, "parameters": res.parameters, "sigma": res.sigma,
               "iterations": res.iterations, "rank": res.rank, "condition": res.condition,
               "records_used": res.records_used, "unidentifiable": res.unidentifiable,
               "message": res.message}
        used = np.flatnonzero(np.asarray(res.record_status) == 0)
        resid = np.asarray(res.residuals).reshape(len(used), -1) if len(used) else \
            np.zeros((0, 1))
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


def summary(out: dict) -> str:
    it = out["iterations"]
    rms0 = it[0]["rms"] if it else float("nan")
    rms1 = it[-1]["rms"] if it else float("nan")
    head = (f"{len(out['sigma'])} parameters" if out["status"] == "converged"
            else f"{out['status']}: {len(out['sigma'])} parameters NOT estimated")
    if out.get("held"):
        head += f" ({len(out['held']['parameters'])} held)"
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
    print("  sigma" + " ".join(f"{out['sigma'][n]:14.2e}" for n in names))
    if out.get("record_lost"):
        print(f"  line {out['record_lost']['line']}: model MRP lost at a rejected step: "
              f"{out['record_lost']['reason']}")
    if out["status"] != "converged":
        print(f"  {out['status']}: {out.get('message') or out['unidentifiable']}")
    if out.get("held"):
        print(f"  held: {', '.join(out['held']['parameters'])}: {out['held']['reason']}")
    _print_residuals(out)
    print(summary(out))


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
