"""``mrpgen calibrate``: measurement CSV -> generated calibration driver -> report (and plot)."""

from __future__ import annotations

import json

import numpy as np

from .data import read_measurements
from .errors import MrpgenError
from .package import c_library


def run(robot, pkg, csv_path: str, use_driver: bool = False, names: list[str] | None = None,
        engine: str = "python", max_iter: int = 20) -> dict:
    """Calibrate from a measurement file; the result as a JSON-ready dict."""
    meas = read_measurements(csv_path, robot)
    if names:
        unknown = [n for n in names if n not in robot.parameter_names]
        if unknown:
            raise MrpgenError(f"--calibrate: unknown parameter(s) {', '.join(unknown)} "
                              f"(parameters: {', '.join(robot.parameter_names)})")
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
    else:
        res = cal.calibrate(meas.schemes, meas.readings, meas.passive, meas.weights,
                            calibrate=names, use_driver=use_driver, max_iter=max_iter)
        excluded, lost = res.records_excluded, res.record_lost
        out = {"status": res.status, "parameters": res.parameters, "sigma": res.sigma,
               "iterations": res.iterations, "rank": res.rank, "condition": res.condition,
               "records_used": res.records_used, "unidentifiable": res.unidentifiable,
               "message": res.message}
    out["records_excluded"] = [{"line": meas.rows[r], "reason": why} for r, why in excluded]
    # a used record whose model MRP was lost (or left a stroke) at the last rejected step
    out["record_lost"] = lost and {"line": meas.rows[lost[0]], "reason": lost[1]}
    out["records"] = len(meas.schemes)
    out["engine"] = engine
    out["file"] = str(csv_path)
    return out


def summary(out: dict) -> str:
    it = out["iterations"]
    rms0 = it[0]["rms"] if it else float("nan")
    rms1 = it[-1]["rms"] if it else float("nan")
    head = (f"{len(out['sigma'])} parameters" if out["status"] == "converged"
            else f"{out['status']}: {len(out['sigma'])} parameters NOT estimated")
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
    print(summary(out))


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
