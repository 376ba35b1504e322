"""Study: planned designs (`mrpgen plan`) against the paper grid, the all-schemes heuristic and
random feasible designs, achieved on the Pinocchio plant with quantised encoders (docs/plan.md).

    .venv/bin/python bench/study_plan.py --trials 100 -o out/plan_study.json

Cases: the 4RPR with its 5 parameters (plant pi0 + (1, -1, -1, -1, 1) mm; plans of 32 and 96
MRPs, the paper grid of 32, the all-schemes heuristic of 96) and fourrpr20 (built into the
output folder) with the 14 parameters identifiable from its candidates (plant: nominal + 1 mm
of seeded sign on those 14; plan and heuristic of 96). Every reading quantised at dx with random
encoder phases (one per actuator and trial); each design measured by the plant's event sweep
and calibrated by the generated driver from the nominal parameters (the plan's weights for
planned and random designs, unit weights for the paper grid and the heuristic). Figure of
merit: final mean |pi - pi_true| over the calibrated parameters. Random designs: a fresh
random subset of the planner's feasible candidates per trial. "repeat": the first half of a
plan, each point measured twice in the same trial (the same encoder phases). Predicted: p95 of
mean |e| for a Gaussian estimate with the design's own covariance (identify's noise model; for
the random designs the median over the trials' designs). Trial t draws from
default_rng([seed, t]), and results are gathered in trial order, so the figures do not depend
on --processes (default: every core).
"""

from __future__ import annotations

import argparse
import json
import multiprocessing
import os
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
from mrpgen.package import load_generated  # noqa: E402

STATE: dict = {}
COUNTS = {"4rpr": (32, 96), "fourrpr20": (96,)}
FK_CACHE_SIZE = 2_000_000  # entries (about 0.5 kB each)


def _memo_fk():
    """Memoise the plant's reference FK in this process. The plant is the same in every trial
    (only the encoder phases change), and the part of a record's sweep before the encoder is
    read (the coarse scan, the golden section, the rate zero) calls FK with the same arguments
    for the same design point in every trial: those calls are answered from the cache. FK is a
    pure function of (robot, parameters, readings, legs, guess, tol, max_iter), the key, so the
    records are bit-identical to uncached ones. The cache stops growing at FK_CACHE_SIZE."""
    from mrpgen.reference.pinocchio_ref import PinocchioReference as R

    if getattr(R.fk, "memo", None) is not None:
        return
    fk, memo = R.fk, {}

    def cached(self, theta, actuators, guess, tol=1e-13, max_iter=50):
        key = (self.robot.name, self.params.tobytes(), np.asarray(theta, float).tobytes(),
               tuple(actuators), np.asarray(guess, float).tobytes(), tol, max_iter)
        hit = memo.get(key)
        if hit is None:
            hit = fk(self, theta, actuators, guess, tol, max_iter)
            if len(memo) < FK_CACHE_SIZE:
                memo[key] = hit
        return hit[0].copy(), hit[1]
    cached.memo = memo
    R.fk = cached


def _error(case, dps, weights, enc):
    robot, pkg, names, true = (case[k] for k in ("robot", "pkg", "names", "true"))
    recs, rej = D.measure_designs(robot, pkg, true, dps, enc, method="events")
    kept = _weights_of(pkg, recs, dps, weights)
    if not recs:
        return float("nan"), len(rej), "no records"
    sch = [scheme_of(robot, r.locked, r.driver, r.passive) for r in recs]
    T = np.array([[r.readings[n] for n in pkg.ACTUATORS] for r in recs])
    w = np.array(kept) if kept is not None else None
    cal = __import__(pkg.__name__ + ".calibration", fromlist=["calibrate"])
    res = cal.calibrate([s for s, _ in sch], T, passive=[k for _, k in sch], weights=w,
                        calibrate=names, max_iter=8)
    if res.status != "converged":
        return float("nan"), len(rej), res.status
    cols = [list(pkg.PARAMETERS).index(q) for q in names]
    est = np.array([res.parameters[q] for q in names])
    return float(np.mean(np.abs(est - true[cols]))), len(rej), "converged"


def _weights_of(pkg, recs, dps, weights):
    """The weights of the designs the records come from: the records are in design order,
    a rejected design has none, and a record's true locked values are its design's."""
    if weights is None:
        return None
    names, out, j = pkg.ACTUATORS, [], 0
    for r in recs:
        while not (r.driver == names[dps[j].driver] and r.passive == names[dps[j].passive]
                   and all(abs(r.theta_true[names[q]] - v) <= 1e-9
                           for q, v in dps[j].locked.items())):
            j += 1  # design j was rejected (IndexError: a record of no design, a bug)
        out.append(weights[j])
        j += 1
    return out


def _trial(t):
    dx, seed = STATE["dx"], STATE["seed"]
    rng = np.random.default_rng([seed, t])
    out = {}
    for cname, case in STATE["cases"].items():
        enc = Encoder(dx=dx, phase=rng.uniform(0.0, dx, case["robot"].m))
        for name, (dps, w) in case["designs"].items():
            out[name] = _error(case, dps, w, enc)
        cand = case["cand"]
        for n in COUNTS[cname]:
            idx = rng.choice(len(cand.points), size=n, replace=False)
            w = list(1.0 / cand.v[idx])
            key = f"{cname} random {n}"
            out[key] = _error(case, [cand.points[j] for j in idx], w, enc)
            cov = PL.covariance(cand, idx, dx)
            out[key + " predicted"] = PL.predicted_mean_abs(cov, 4000, t)["p95"]
    return out


def _plan(robot_file, n, args, out_dir, gen=None):
    """`mrpgen plan` itself, timed (process start included): (plan dict, seconds)."""
    path = out_dir / f"plan_{Path(robot_file).stem}_{n}.json"
    cmd = [sys.executable, "-m", "mrpgen.cli", "plan", str(robot_file), "--mrps", str(n),
           "--dx", str(args.dx), "--criterion", args.criterion, "-o", str(path)]
    t = time.perf_counter()
    subprocess.run(cmd + (["-g", str(gen)] if gen else []), check=True, cwd=ROOT,
                   stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    return json.loads(path.read_text()), time.perf_counter() - t, path


def _case(cname, robot_file, gen, args, out_dir, timing, predicted):
    robot = description.load(robot_file)
    pkg = load_generated(robot, str(gen))
    designs, cand = {}, None
    for n in COUNTS[cname]:
        plan, timing[f"{cname} {n}"], path = _plan(robot_file, n, args, out_dir, gen)
        dps, _, ws = PL.read(robot, pkg, path)
        designs[f"{cname} plan {n}"] = (dps, ws)
        predicted[f"{cname} plan {n}"] = plan["predicted_mean_abs_error"]["p95"]
    names = plan["parameters"]
    designs.update(_extras(cname, robot, pkg, names, dps, ws, args, predicted)
                   if args.extras else {})
    heur = fig4.all_scheme_designs(robot, pkg, dx=args.dx)
    designs[f"{cname} heuristic {len(heur)}"] = (heur, None)
    c = PL.from_design_points(pkg, heur, names)
    predicted[f"{cname} heuristic {len(heur)}"] = PL.predicted_mean_abs(
        PL.covariance(c, range(len(heur)), args.dx, weighted=False))["p95"]
    cand = PL.restrict(PL.candidates(robot, pkg, dx=args.dx), names)
    if cname == "4rpr":
        true = paper_plant_params(robot)
    else:  # 1 mm of seeded sign on the planned (identifiable) parameters only
        true = np.asarray(pkg.NOMINAL, dtype=float).copy()
        signs = np.random.default_rng(args.seed).choice([-1.0, 1.0], len(names))
        for q, sg in zip(names, signs):
            true[list(pkg.PARAMETERS).index(q)] += 1e-3 * sg
    return {"robot": robot, "pkg": pkg, "names": names, "true": true, "designs": designs,
            "cand": cand}


def _extras(cname, robot, pkg, names, dps, ws, args, predicted):
    """The paper grid (4RPR) and the last plan's first half measured twice."""
    designs = {}
    half = len(dps) // 2  # the 96-MRP plan's best half, every point twice
    designs[f"{cname} repeat {half}x2"] = (dps[:half] * 2, ws[:half] * 2)
    c = PL.from_design_points(pkg, dps[:half] * 2, names, [_k(pkg, dp) for dp in dps[:half]] * 2)
    predicted[f"{cname} repeat {half}x2"] = PL.predicted_mean_abs(
        PL.covariance(c, range(2 * half), args.dx))["p95"]
    if cname == "4rpr":
        grid = fig4.designs(robot, pkg, "grid")
        designs["4rpr paper grid 32"] = (grid, None)
        c = PL.from_design_points(pkg, grid, names)
        predicted["4rpr paper grid 32"] = PL.predicted_mean_abs(
            PL.covariance(c, range(len(grid)), args.dx, weighted=False))["p95"]
    return designs


def _k(pkg, dp) -> int:
    return list(pkg.SCHEMES[dp.scheme].passive).index(dp.passive)


def predict(args) -> int:
    """Predicted p95 of the 4RPR's discrete plans (select, no refinement) against the median
    of 20 random designs of the same size, per candidate grid and criterion; and the
    information per point: the plan's trace of M / n against the candidates' mean."""
    robot = description.load(ROOT / "robots" / "4rpr.yaml")
    pkg = load_generated(robot, str(ROOT / "generated" / "fourrpr"))
    dx = args.dx
    print("| grid | candidates | seconds | MRPs | criterion | plan p95 | random p95 | "
          "random / plan | info per point, plan / mean |")
    print("|---|---|---|---|---|---|---|---|---|")
    for grid in (9, 15, 21):
        t = time.perf_counter()
        c = PL.candidates(robot, pkg, dx=dx, grid=grid)
        sec = time.perf_counter() - t
        A, _ = PL._rows(c)
        mean_info = float(np.mean(np.sum(A**2, axis=1)))
        rng = np.random.default_rng([args.seed, grid])
        for n in (32, 96):
            rand = np.median([PL.predicted_mean_abs(PL.covariance(
                c, rng.choice(len(c.J), n, replace=False), dx))["p95"] for _ in range(20)])
            for kind in ("D", "A"):
                idx = PL.select(c, n, kind)
                p95 = PL.predicted_mean_abs(PL.covariance(c, idx, dx))["p95"]
                info = float(np.mean(np.sum(A[idx]**2, axis=1))) / mean_info
                print(f"| {grid} | {len(c.J)} | {sec:.0f} | {n} | {kind} | {p95 / dx:.3f} dx | "
                      f"{rand / dx:.3f} dx | {rand / p95:.2f} | {info:.2f} |", flush=True)
    return 0


def _progress(done, total, t0):
    if not sys.stderr.isatty():  # a log file: one line per trial
        print(f"  {done}/{total} trials, {time.perf_counter() - t0:.0f} s", file=sys.stderr,
              flush=True)
        return
    w = 30
    f = int(w * done / total)
    sys.stderr.write(f"\r  [{'#' * f}{'.' * (w - f)}] {done}/{total} trials, "
                     f"{time.perf_counter() - t0:.0f} s")
    if done == total:
        sys.stderr.write("\n")
    sys.stderr.flush()


def parser() -> argparse.ArgumentParser:
    """The command line: every option with its help and default (tests/test_cli_help.py)."""
    ap = argparse.ArgumentParser(description=" ".join(__doc__.split("\n\n")[0].split()))
    ap.add_argument("--trials", type=int, default=100, help="Monte Carlo trials: random "
                    "encoder phases, each design measured on the plant and calibrated "
                    "(default 100)")
    ap.add_argument("--processes", type=int, default=os.cpu_count() or 1, help="worker "
                    "processes for the trials (default: every core; 1: in this process; the "
                    "figures do not depend on it)")
    ap.add_argument("--dx", type=float, default=1e-4, help="encoder resolution [m] of the "
                    "plans and the plant's quantised readings (default 1e-4)")
    ap.add_argument("--seed", type=int, default=0, help="seed of the plant's signs, the "
                    "encoder phases and the random designs: trial t draws from "
                    "default_rng([seed, t]) (default 0)")
    ap.add_argument("--criterion", default="A", choices=("D", "A", "E"), help="the plans' "
                    "optimality criterion, as `mrpgen plan --criterion` (default A)")
    ap.add_argument("--cases", default="4rpr,fourrpr20", help="comma-separated robots to "
                    "study, of 4rpr and fourrpr20 (default 4rpr,fourrpr20)")
    ap.add_argument("--no-extras", dest="extras", action="store_false",
                    help="skip the paper grid and the repeated-points design (default: "
                    "include them)")
    ap.add_argument("--no-fk-cache", action="store_true", help="solve every plant FK again "
                    "(the same figures, about twice the time)")
    ap.add_argument("-o", "--output", default="out/plan_study.json", help="results JSON "
                    "(partial results every 5 trials; plans and fourrpr20's package beside "
                    "it; default out/plan_study.json)")
    ap.add_argument("--predict", action="store_true", help="predictions only (no plant): "
                    "the 4RPR's discrete plan against random designs per candidate grid and "
                    "criterion")
    ap.add_argument("--table", metavar="JSON", help="print the table of an earlier (or "
                    "partial) run's JSON and exit")
    return ap


def main() -> int:
    args = parser().parse_args()
    if args.table:
        print_table(json.loads(Path(args.table).read_text()))
        return 0
    if args.predict:
        return predict(args)
    out_dir = Path(args.output).parent
    out_dir.mkdir(parents=True, exist_ok=True)
    timing, predicted, cases = {}, {}, {}
    for cname in args.cases.split(","):
        if cname == "4rpr":
            rf, gen = ROOT / "robots" / "4rpr.yaml", ROOT / "generated" / "fourrpr"
        else:
            rf, gen = ROOT / "tests" / "data" / "fourrpr20.yaml", out_dir / "fourrpr20"
            subprocess.run([sys.executable, "-m", "mrpgen.cli", "build", str(rf), "-o",
                            str(gen)], check=True, cwd=ROOT, stdout=subprocess.DEVNULL)
        cases[cname] = _case(cname, rf, gen, args, out_dir, timing, predicted)
    STATE.update(cases=cases, dx=args.dx, seed=args.seed)
    if not args.no_fk_cache:
        _memo_fk()
    t0 = time.perf_counter()
    rows = []
    pool = (multiprocessing.get_context("fork").Pool(args.processes)
            if args.processes > 1 else None)  # one: in this process (no fork, profilable)
    trials = pool.imap(_trial, range(args.trials)) if pool else map(_trial, range(args.trials))
    for r in trials:  # in trial order: worker-independent
        rows.append(r)
        _progress(len(rows), args.trials, t0)
        if len(rows) % 5 == 0 and len(rows) < args.trials:  # partial results, to -o
            _report(args, rows, predicted, timing, cases, t0, quiet=True)
    if pool:
        pool.close()
    _report(args, rows, predicted, timing, cases, t0)
    return 0


def _report(args, rows, predicted, timing, cases, t0, quiet=False):
    dx = args.dx
    res = {"dx": dx, "trials": len(rows), "seed": args.seed, "criterion": args.criterion,
           "plan_seconds": timing, "monte_carlo_seconds": time.perf_counter() - t0,
           "parameters": {c: v["names"] for c, v in cases.items()}, "designs": {}}
    for name in rows[0]:
        if name.endswith("predicted"):
            continue
        f = np.array([r[name][0] for r in rows])
        pred = predicted.get(name)
        if pred is None:
            pred = float(np.median([r[f"{name} predicted"] for r in rows]))
        fails = sorted({r[name][2] for r in rows} - {"converged"})
        res["designs"][name] = {"median_dx": float(np.nanmedian(f) / dx),
                                "p95_dx": float(np.nanpercentile(f, 95) / dx),
                                "predicted_p95_dx": pred / dx,
                                "achieved_over_predicted": float(np.nanpercentile(f, 95) / pred),
                                "rejected_points": int(sum(r[name][1] for r in rows)),
                                "failed_calibrations": int(np.sum(~np.isfinite(f))),
                                "failure_statuses": fails}
    D_ = res["designs"]
    for name, r in D_.items():
        cname, rest = name.split(" ", 1)
        n = rest.rsplit(" ", 1)[-1].split("x")[0]
        rnd = D_.get(f"{cname} random {n}")
        heur = next((v for k, v in D_.items() if k.startswith(f"{cname} heuristic {n}")), None)
        r["random_over_this"] = rnd["p95_dx"] / r["p95_dx"] if rnd else None
        r["heuristic_over_this"] = heur["p95_dx"] / r["p95_dx"] if heur else None
    res["partial"] = quiet
    Path(args.output).write_text(json.dumps(res, indent=1) + "\n")
    if not quiet:
        print_table(res, cases)


def print_table(res, cases=None):
    """The study's table (markdown) from its JSON result."""
    D_, dx = res["designs"], res["dx"]
    rows = res["trials"]
    print(f"{rows} trials, dx = {dx:g}, criterion {res['criterion']}, "
          f"{res['monte_carlo_seconds']:.0f} s; mrpgen plan: "
          + ", ".join(f"{n} MRPs {s:.1f} s" for n, s in res["plan_seconds"].items()))
    for c, names in res["parameters"].items():
        print(f"  {c}: {len(names)} parameters ({', '.join(names)})")
    print("| design | predicted p95 | achieved median | achieved p95 | random / this | "
          "heuristic / this | achieved / predicted | rejected | failed |")
    print("|---|---|---|---|---|---|---|---|---|")

    def fmt(v):
        return f"{v:.2f}" if v is not None else "-"
    for name, r in D_.items():
        print(f"| {name} | {r['predicted_p95_dx']:.3g} dx | {r['median_dx']:.3g} dx | "
              f"{r['p95_dx']:.3g} dx | {fmt(r['random_over_this'])} | "
              f"{fmt(r['heuristic_over_this'])} | {r['achieved_over_predicted']:.2f} | "
              f"{r['rejected_points']} | {r['failed_calibrations']} |")
    print("ratios of achieved medians (robust to a few bad trials):")
    for name, r in D_.items():
        cname, rest = name.split(" ", 1)
        if not rest.startswith("plan"):
            continue
        n = rest.rsplit(" ", 1)[-1]
        others = [(k.split(" ")[1], v) for k, v in D_.items() if k.startswith(cname)
                  and k.split(" ")[1] in ("random", "heuristic") and k.endswith(f" {n}")]
        print(f"  {name}: " + ", ".join(f"{kind} / this {v['median_dx'] / r['median_dx']:.2f}"
                                        for kind, v in others))


if __name__ == "__main__":
    sys.exit(main())
