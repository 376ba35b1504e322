"""Study: self-calibration of a spatial robot (default hexapod7) on the Pinocchio plant.

    python bench/study_spatial_calibration.py [--robot hexapod7] [--trials 30] [--mrps 120]

MRPs designed once near home (`mrpgen simulate`'s default points, seed 0), then per trial t a
plant nominal + 1 mm / 1 mrad of seeded signs (seed t) on every calibrated parameter, encoders
of dx = 1e-5 with random phases (seed t), measured with `--method events`; the first 3/4 of the
records calibrated (`mrpgen calibrate --engine c --dx`, gauge fixed automatically), the last
quarter predicted from its readings (`--validate`). Printed:

* one exact-data run (dx = 0): the largest held-out prediction error after calibration;
* over the trials: the held-out rms (dx), and per parameter the rms over trials of the error
  after rigid alignment -- the plant's base and platform points moved by the rigid motions
  that put its held coordinates on the estimate's (the gauge of the estimate) -- divided by
  the median predicted sigma of that parameter (calibrate's noise-model sigma: the design's
  prediction at the estimate); the median and largest of these ratios;
* the same study's fit of all records of trial 0 (rms residual in dx).
"""

from __future__ import annotations

import argparse
import math
import statistics
import sys
import tempfile
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from mrpgen import calibrate, description  # noqa: E402
from mrpgen.experiments import design, simulate  # noqa: E402
from mrpgen.experiments.plant import Encoder, in_gauge, perturbed_params, write_csv  # noqa: E402
from mrpgen.package import load_package  # noqa: E402

FOLDERS = {"hexapod7": "hexapod7", "octapod8": "octapod8"}


def trial(robot, pkg, designs, t: int, dx: float, folder: Path) -> dict:
    """Measure the designs on plant t, calibrate 3/4, predict the rest."""
    true = perturbed_params(robot, simulate.PLANT_SCALE, t)
    rng = np.random.default_rng([t, 7])
    enc = Encoder(dx=dx, phase=rng.uniform(0.0, dx, robot.m) if dx else 0.0)
    recs, _ = design.measure_designs(robot, pkg, true, designs, enc, method="events")
    cut = 3 * len(recs) // 4
    train, held = folder / f"train{t}.csv", folder / f"held{t}.csv"
    write_csv(recs[:cut], train, robot)
    write_csv(recs[cut:], held, robot)
    out = calibrate.run(robot, pkg, str(train), engine="c", dx=dx or None, validate=str(held))
    out["_true"], out["_all"] = true, recs
    if dx and out["status"] == "converged":
        out["_held"] = held_quantisation(robot, pkg, held, true, dx)
    return out


def held_quantisation(robot, pkg, held: Path, true, dx: float) -> dict:
    """The held-out records' own quantisation, apart from the estimate's error: each record
    predicted at the plant's true parameters (calibrate.predict: the error is then its
    readings' quantisation alone), against its expected sd from the noise model re-derived
    here: every reading (passive and locked) off by U(-dx/2, dx/2), sd dx/sqrt(12), the
    locked ones through d theta0_i / d theta_l by central differences of the generated `mrp`
    (h = 1e-6, re-solved from the record's model MRP pose). Returns rms and expected rms
    (both in dx) over the records."""
    from mrpgen.data import read_measurements
    from mrpgen.identify import records_from_measurements

    meas = read_measurements(str(held), robot)
    p = np.asarray(true, dtype=float)
    err = np.array([r["error"] for r in calibrate.predict(robot, pkg, meas, p)["records"]])
    rec = records_from_measurements(robot, pkg, meas, params=p)
    v, h = [], 1e-6
    for s, k, t, x in zip(rec.schemes, rec.passive, rec.readings, rec.poses):
        sc = pkg.SCHEMES[s]
        i, grad = sc.passive[k], []
        for q in sc.locked:
            ends = []
            for sgn in (1.0, -1.0):
                th = np.array(t, dtype=float)
                th[q] += sgn * h
                res = pkg.mrp(s, th, x, p, k)
                ends.append(res.theta[i] if res.status == pkg.OK else np.nan)
            grad.append((ends[0] - ends[1]) / (2 * h))
        v.append(1.0 + float(np.sum(np.square(grad))))
    return {"rms": float(np.sqrt(np.mean(err**2))) / dx,
            "expected": float(np.sqrt(np.mean(v) / 12.0)), "records": len(err)}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--robot", default="hexapod7", choices=sorted(FOLDERS))
    ap.add_argument("--trials", type=int, default=30)
    ap.add_argument("--mrps", type=int, default=120)
    ap.add_argument("--dx", type=float, default=1e-5)
    a = ap.parse_args()
    robot = description.load(ROOT / "robots" / f"{a.robot}.yaml")
    pkg = load_package(ROOT / "generated" / FOLDERS[a.robot])
    todo = simulate.pairs(robot, pkg, None, None)
    designs, _ = design.designs_near_home(pkg, robot, todo, a.mrps, 0, dx=a.dx)
    names = list(robot.parameter_names)
    print(f"{a.robot}: {len(designs)} MRPs designed near home over {len(todo)} schemes")
    with tempfile.TemporaryDirectory() as tmp:
        ex0 = trial(robot, pkg, designs, 0, 0.0, Path(tmp))
        v = ex0["validation"]
        print(f"exact data: {ex0['status']}, {ex0['records_used']} MRPs, rank {ex0['rank']}; "
              f"{len(v['records'])} held out predicted to max {v['max']:.2e} m")
        rms, exp, errs, sig, status, used, quant = [], [], [], [], [], [], []
        for t in range(a.trials):
            out = trial(robot, pkg, designs, t, a.dx, Path(tmp))
            status.append(out["status"])
            if out["status"] != "converged":
                continue
            est = np.array([out["parameters"][n] for n in names])
            held = (out["held"] or {}).get("parameters", [])
            true = in_gauge(robot, out["_true"], est, held, ("base", "platform"))
            cal = list(out["sigma"])
            errs.append([est[names.index(n)] - true[names.index(n)] for n in cal])
            sig.append([out["sigma"][n] for n in cal])
            used.append((out["records_used"], out["records"], len(out["validation"]["records"]),
                         out["validation"]["records_total"]))
            rms.append(out["validation"]["rms"])
            exp.append(out["validation"]["expected_rms"])
            quant.append(out["_held"])
        if errs:
            ratios = np.sqrt(np.mean(np.square(errs), axis=0)) / np.median(sig, axis=0)
        ok = status.count("converged")
        print(f"{a.trials} trials (dx = {a.dx:g}, random phases): {ok} converged "
              f"({', '.join(sorted(set(status)))})")
        if not ok:
            return
        u = np.array(used).sum(axis=0)
        print(f"records: {u[0]} of {u[1]} calibrated, {u[2]} of {u[3]} held out predicted "
              "(the others: no model MRP found from their readings)")
        print(f"held-out rms: median {statistics.median(rms):.3f} dx, max {max(rms):.3f} dx "
              f"(expected from the noise model: median {statistics.median(exp):.3f} dx)")
        ratio = np.array(rms) / np.array(exp)
        pooled = math.sqrt(np.mean(np.square(rms)) / np.mean(np.square(exp)))
        print(f"held-out rms / expected (calibrate's noise model, per trial): median "
              f"{np.median(ratio):.3f}, max {ratio.max():.3f}; pooled over trials {pooled:.3f}")
        qr = np.array([q["rms"] for q in quant])
        qe = np.array([q["expected"] for q in quant])
        print(f"  quantisation alone (held-out predicted at the true parameters): rms median "
              f"{np.median(qr):.3f} dx, expected (finite differences of mrp) median "
              f"{np.median(qe):.3f} dx, pooled ratio "
              f"{math.sqrt(np.mean(qr**2) / np.mean(qe**2)):.3f}; the estimate's share, "
              f"sqrt(rms^2 - quantisation^2): achieved "
              f"{math.sqrt(max(np.mean(np.square(rms)) - np.mean(qr**2), 0)):.3f} dx, "
              f"expected {math.sqrt(max(np.mean(np.square(exp)) - np.mean(qe**2), 0)):.3f} dx")
        worst = int(np.argmax(ratios))
        print(f"error after rigid alignment / predicted sigma, rms over trials, "
              f"{len(ratios)} parameters: median {np.median(ratios):.2f}, max "
              f"{ratios[worst]:.2f} ({cal[worst]}); all errors / sigma rms "
              f"{np.sqrt(np.mean(np.square(np.array(errs) / np.array(sig)))):.2f}")
        allp = Path(tmp) / "all0.csv"
        true0 = perturbed_params(robot, simulate.PLANT_SCALE, 0)
        enc = Encoder(dx=a.dx, phase=np.random.default_rng([0, 7]).uniform(0.0, a.dx, robot.m))
        recs, _ = design.measure_designs(robot, pkg, true0, designs, enc, method="events")
        write_csv(recs, allp, robot)
        full = calibrate.run(robot, pkg, str(allp), engine="c", dx=a.dx)
        r = np.array([x["residual"] for x in full["record_residuals"]])
        print(f"all {len(recs)} records of trial 0: {full['status']}, {full['records_used']} "
              f"used, rms residual {np.sqrt(np.mean(r**2)):.3f} dx, max {np.abs(r).max():.2f} dx"
              f", {len(full['outliers'])} outlier(s)")


if __name__ == "__main__":
    main()
