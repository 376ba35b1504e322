"""Study: planned designs (`mrpgen plan`) against the paper grid, the all-schemes heuristic and
random feasible designs, on the Pinocchio plant with quantised encoders (docs/plan.md).

    .venv/bin/python bench/study_plan.py --trials 100 --processes 2 -o out/plan_study.json

4RPR, its 5 parameters, plant pi0 + (1, -1, -1, -1, 1) mm, every reading quantised at dx with
random encoder phases (one per actuator and trial, seeded by the trial); each design measured by
the plant's event sweep (`Plant.mrp_events`) and calibrated by the generated driver from pi0 (the
plan's weights for planned and random designs, unit weights for the paper grid and the
heuristic, as today). Figure of merit: final mean |pi - pi_true|. Random designs: a fresh
random subset of the planner's feasible candidates per trial (with the plan's weights).
Predicted: p95 of mean |e| for a Gaussian estimate with the design's own covariance
(identify's noise model; for the random designs the median over the trials' designs).
"""

from __future__ import annotations

import argparse
import json
import multiprocessing
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from mrpgen import description  # noqa: E402
from mrpgen.data import scheme_of  # noqa: E402
from mrpgen.experiments import design as D  # noqa: E402
from mrpgen.experiments import fig4  # noqa: E402
from mrpgen.experiments import plan as PL  # noqa: E402
from mrpgen.experiments.plant import Encoder, paper_plant_params  # noqa: E402

STATE: dict = {}


def _error(robot, pkg, dps, weights, true, enc):
    recs, rej = D.measure_designs(robot, pkg, true, dps, enc, method="events")
    if not recs:
        return float("nan"), len(rej)
    sch = [scheme_of(robot, r.locked, r.driver, r.passive) for r in recs]
    T = np.array([[r.readings[n] for n in pkg.ACTUATORS] for r in recs])
    w = np.array(weights) if weights is not None and not rej else None  # rare: unweighted
    cal = __import__(pkg.__name__ + ".calibration", fromlist=["calibrate"])
    res = cal.calibrate([s for s, _ in sch], T, passive=[k for _, k in sch], weights=w,
                        max_iter=8)
    est = np.array(list(res.parameters.values()))
    return float(np.mean(np.abs(est - true))), len(rej)


def _trial(t):
    robot, pkg, designs, cand, dx, seed = (STATE[k] for k in
                                           ("robot", "pkg", "designs", "cand", "dx", "seed"))
    rng = np.random.default_rng([seed, t])
    enc = Encoder(dx=dx, phase=rng.uniform(0.0, dx, robot.m))
    true = paper_plant_params(robot)
    out = {}
    for name, (dps, w) in designs.items():
        out[name] = _error(robot, pkg, dps, w, true, enc)
    for n in (32, 96):
        idx = rng.choice(len(cand.points), size=n, replace=False)
        w = list(1.0 / cand.v[idx])
        out[f"random {n}"] = _error(robot, pkg, [cand.points[j] for j in idx], w, true, enc)
        cov = PL.covariance(cand, idx, dx)
        out[f"random {n} predicted"] = (PL.predicted_mean_abs(cov, 4000, t)["p95"], 0)
    return out


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--trials", type=int, default=100)
    ap.add_argument("--processes", type=int, default=2)
    ap.add_argument("--dx", type=float, default=1e-4)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--criterion", default="D")
    ap.add_argument("-o", "--output", default="out/plan_study.json")
    args = ap.parse_args()
    from mrpgen.package import load_generated

    robot = description.load(ROOT / "robots" / "4rpr.yaml")
    pkg = load_generated(robot, str(ROOT / "generated" / "fourrpr"))
    out_dir = Path(args.output).parent
    out_dir.mkdir(parents=True, exist_ok=True)
    plans, timing = {}, {}
    for n in (32, 96):  # the CLI itself, timed (process start included)
        path = out_dir / f"plan{n}.json"
        t = time.perf_counter()
        subprocess.run([sys.executable, "-m", "mrpgen.cli", "plan", str(ROOT / "robots" /
                        "4rpr.yaml"), "--mrps", str(n), "--dx", str(args.dx), "--criterion",
                        args.criterion, "-o", str(path)], check=True, cwd=ROOT,
                       stdout=subprocess.DEVNULL)
        timing[n] = time.perf_counter() - t
        plans[n] = json.loads(path.read_text())
    designs, predicted = {}, {}
    for n in (32, 96):
        dps, _, ws = PL.read(robot, pkg, out_dir / f"plan{n}.json")
        designs[f"plan {n}"] = (dps, ws)
        predicted[f"plan {n}"] = plans[n]["predicted_mean_abs_error"]["p95"]
    grid = fig4.designs(robot, pkg, "grid")
    heur = fig4.all_scheme_designs(robot, pkg, dx=args.dx)
    designs["paper grid 32"] = (grid, None)
    designs["heuristic 96"] = (heur, None)
    for name, dps in (("paper grid 32", grid), ("heuristic 96", heur)):
        c = PL.from_design_points(pkg, dps)
        predicted[name] = PL.predicted_mean_abs(PL.covariance(c, range(len(dps)), args.dx,
                                                              weighted=False))["p95"]
    cand = PL.candidates(robot, pkg, dx=args.dx)
    STATE.update(robot=robot, pkg=pkg, designs=designs, cand=cand, dx=args.dx, seed=args.seed)
    t0 = time.perf_counter()
    rows = []
    with multiprocessing.get_context("fork").Pool(max(1, args.processes)) as pool:
        for r in pool.imap(_trial, range(args.trials)):  # in trial order: worker-independent
            rows.append(r)
            if len(rows) % 10 == 0:
                print(f"  {len(rows)}/{args.trials} trials", file=sys.stderr, flush=True)
                _report(args, rows, predicted, timing, t0, partial=True)
    _report(args, rows, predicted, timing, t0)
    return 0


def _report(args, rows, predicted, timing, t0, partial=False):
    dx = args.dx
    res = {"dx": dx, "trials": len(rows), "partial": partial, "seed": args.seed,
           "criterion": args.criterion,
           "plan_seconds": timing, "monte_carlo_seconds": time.perf_counter() - t0,
           "designs": {}}
    for name in rows[0]:
        if name.endswith("predicted"):
            continue
        f = np.array([r[name][0] for r in rows])
        rej = int(sum(r[name][1] for r in rows))
        pred = predicted.get(name)
        if pred is None:
            pred = float(np.median([r[f"{name} predicted"][0] for r in rows]))
        res["designs"][name] = {"median_dx": float(np.nanmedian(f) / dx),
                                "p95_dx": float(np.nanpercentile(f, 95) / dx),
                                "predicted_p95_dx": pred / dx,
                                "achieved_over_predicted": float(np.nanpercentile(f, 95) / pred),
                                "rejected_points": rej}
    Path(args.output).write_text(json.dumps(res, indent=1) + "\n")
    if partial:
        return
    print(f"{len(rows)} trials, dx = {dx:g}, criterion {args.criterion}; mrpgen plan: "
          + ", ".join(f"{n} MRPs {s:.1f} s" for n, s in timing.items()))
    print("| design | median | p95 | predicted p95 | achieved / predicted | rejected |")
    print("|---|---|---|---|---|---|")
    for name, r in res["designs"].items():
        print(f"| {name} | {r['median_dx']:.3g} dx | {r['p95_dx']:.3g} dx | "
              f"{r['predicted_p95_dx']:.3g} dx | {r['achieved_over_predicted']:.2f} | "
              f"{r['rejected_points']} |")


if __name__ == "__main__":
    sys.exit(main())
