"""Study: self-calibration of a spatial robot (default hexapod7) on the Pinocchio plant.

    python bench/study_spatial_calibration.py [--robot hexapod7] [--trials 30] [--mrps 120]
    python bench/study_spatial_calibration.py --plan 120 [--save plan.json] [--held 40]
    python bench/study_spatial_calibration.py --design plan.json [--held 40]

Per trial t a plant nominal + 1 mm / 1 mrad of seeded signs (seed t) on every calibrated
parameter, encoders of dx = 1e-5 with random phases (seed t, one phase per actuator for the
whole trial), every record measured with `--method events`, calibrated by `mrpgen calibrate
--engine c --dx` (gauge fixed automatically) and a held-out set predicted from its readings
(`--validate`). Two training sets:

* default: MRPs designed once near home (`mrpgen simulate`'s default points, seed 0); the
  first 3/4 of the records calibrated, the last quarter held out;
* `--plan N` / `--design plan.json`: the training records are the planned MRPs (`mrpgen plan
  --mrps N --dx`, A-optimal, run in-process, or a plan file), measured as `mrpgen simulate
  --design` does and calibrated with the plan's record weights (the CSV's weight column,
  1 / v_r). The held-out records are `--held` MRPs designed near home with another seed
  (`--held-seed`, default 1; seed 0 is the planner's own candidate stream), so they are
  neither chosen by the planner nor favoured by it: predicting a reading is gauge invariant,
  and these are the points a user would check with. The study also prints the plan's
  predicted sigma (identify's covariance, plan.covariance) against random feasible designs of
  the same size drawn from the planner's candidates (median of `--random` draws).
  `--baseline` repeats the trials with as many near-home MRPs (seed 0, unit weights) as the
  training set, against the same held-out MRPs, plants and phases (its CSVs in a folder
  ``baseline`` under ``--keep``). `--check N` predicts N check points (``mrpgen simulate
  --points check``: the quietest third of 3N MRPs designed near home from their own random
  stream, seed `--held-seed`) in every trial as well: their readings' own noise moves the
  prediction least, so their rms shows the calibrated model's error.

Printed:

* plan: the predicted held-out and check-point rms (the design's covariance carried to each
  record's reading, and the record's own quantisation) and the design size the held-out
  target rms <= dx would need;
* one exact-data run (dx = 0): the largest held-out prediction error after calibration;
* over the trials: the held-out rms (dx), and per parameter the rms over trials of the error
  after rigid alignment -- the plant's base and platform points moved by the rigid motions
  that put its held coordinates on the estimate's (the gauge of the estimate) -- divided by
  that trial's predicted sigma of that parameter (calibrate's noise-model sigma: the design's
  prediction at the estimate, from the records the trial used); the median and largest of
  these ratios;
* default mode: the same study's fit of all records of trial 0 (rms residual in dx).

The trials run in a fork pool of `--processes` workers (default every core); each is seeded
by its index, so the figures are the same for any number. Per trial a line on stderr: records
used, outliers, the weighted rms of the used records at the estimate and at the true
parameters (a fit above the truth on its own records stopped in a spurious minimum; the
summary is repeated without those trials), held-out rms.
"""

from __future__ import annotations

import argparse
import json
import math
import multiprocessing
import os
import sys
import tempfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from mrpgen import calibrate, description  # noqa: E402
from mrpgen.experiments import design, simulate  # noqa: E402
from mrpgen.experiments import plan as PL  # noqa: E402
from mrpgen.experiments.plant import Encoder, in_gauge, perturbed_params, write_csv  # noqa: E402
from mrpgen.limits import MAX_ITER  # noqa: E402
from mrpgen.package import load_package  # noqa: E402

FOLDERS = {"hexapod7": "hexapod7", "octapod8": "octapod8", "3rps4": "threerps4"}
SPURIOUS = 1.0  # a fit above the true parameters' weighted rms on its own records


@dataclass
class Setup:
    """What is measured: near-home ``designs`` (3/4 trained, 1/4 held out; all trained when
    ``held`` is given), or the plan file ``plan`` (trained, with its weights); ``held``: the
    near-home held-out designs; ``check``: check points (``design.check_designs``), a second
    held-out set."""

    designs: list | None = None
    plan: Path | None = None
    held: list | None = None
    check: list | None = None


def measure(robot, pkg, setup: Setup, true, enc) -> tuple[list, list | None, list]:
    """(training records, their weights or None, held-out records) on the plant ``true``."""
    if setup.plan is None:
        recs, _ = design.measure_designs(robot, pkg, true, setup.designs, enc, method="events")
        if setup.held is None:
            cut = 3 * len(recs) // 4
            return recs[:cut], None, recs[cut:]
        held, _ = design.measure_designs(robot, pkg, true, setup.held, enc, method="events")
        return recs, None, held
    train, _, w = PL.simulate(robot, pkg, true, setup.plan, enc, method="events")
    held, _ = design.measure_designs(robot, pkg, true, setup.held, enc, method="events")
    return train, w, held


def trial(robot, pkg, setup: Setup, t: int, dx: float, folder: Path,
          max_iter: int = MAX_ITER) -> dict:
    """Measure the set-up on plant t, calibrate the training records, predict the others."""
    true = perturbed_params(robot, simulate.PLANT_SCALE, t)
    rng = np.random.default_rng([t, 7])
    enc = Encoder(dx=dx, phase=rng.uniform(0.0, dx, robot.m) if dx else 0.0)
    recs, weights, held_recs = measure(robot, pkg, setup, true, enc)
    train, held = folder / f"train{t}.csv", folder / f"held{t}.csv"
    if weights is None:
        write_csv(recs, train, robot)
    else:
        PL.write_csv(recs, weights, train, robot)
    write_csv(held_recs, held, robot)
    out = calibrate.run(robot, pkg, str(train), engine="c", dx=dx or None, validate=str(held),
                        max_iter=max_iter)
    out["_true"], out["_all"] = true, recs + held_recs
    if dx:
        out["_fit"] = training_fit(robot, pkg, train, out, true, dx)
    if dx and out["status"] == "converged":
        out["_held"] = held_quantisation(robot, pkg, held, true, dx)
        out["_held"]["model"] = model_error(out["validation"], out["_held"]["errors"])
        if setup.check:
            out["_check"] = check_points(robot, pkg, setup.check, true, enc, out, dx,
                                         folder / f"check{t}.csv")
    return out


def check_points(robot, pkg, check, true, enc, out, dx: float, path: Path) -> dict:
    """The check points measured on the plant and predicted at the estimate (what
    ``calibrate --validate check.csv`` prints): rms (dx), their own quantisation (predicted at
    the true parameters) and the model's share."""
    from mrpgen.data import read_measurements

    recs, _ = design.measure_designs(robot, pkg, true, check, enc, method="events")
    write_csv(recs, path, robot)
    meas = read_measurements(str(path), robot)
    est = [out["parameters"][q] for q in pkg.PARAMETERS]
    v = calibrate.predict(robot, pkg, meas, np.asarray(est, dtype=float))
    q = held_quantisation(robot, pkg, path, true, dx)
    at = {r["line"]: r["error"] / dx for r in v["records"]}
    d = [at[ln] - q["errors"][ln] for ln in at if ln in q["errors"]]
    return {"rms": v["rms"] / dx, "quant": q["rms"], "expected": q["expected"],
            "model": float(np.sqrt(np.mean(np.square(d)))) if d else math.nan,
            "records": len(v["records"]), "total": v["records_total"]}


def model_error(validation: dict, at_true: dict) -> float:
    """rms (dx) over the held-out records of the calibrated model's prediction minus the true
    geometry's, from the same (quantised) readings: the calibration's own error in predicting
    a reading, without the held-out record's quantisation (which no calibration removes)."""
    d = [r["error"] - at_true[r["line"]] for r in validation["records"] if r["line"] in at_true]
    return float(np.sqrt(np.mean(np.square(d)))) if d else math.nan


def training_fit(robot, pkg, path: Path, out: dict, true, dx: float) -> dict:
    """Weighted rms (dx) of the records the fit used, at the estimate (the driver's residuals)
    and predicted at the true parameters: a least-squares minimum above the true parameters'
    value on its own records is not the global one (a spurious minimum)."""
    from mrpgen.data import read_measurements

    used = {r["line"]: r["residual"] for r in out.get("record_residuals") or []}
    meas = read_measurements(str(path), robot)
    w = dict(zip(meas.rows, meas.weights))
    at = {r["line"]: r["error"] / dx for r in
          calibrate.predict(robot, pkg, meas, np.asarray(true, dtype=float))["records"]}
    lines = [ln for ln in used if ln in at]
    if not lines or out["status"] != "converged":
        return {"estimate": math.nan, "true": math.nan}

    def rms(e):
        ww = np.array([w[ln] for ln in lines])
        return float(np.sqrt(np.sum(ww * np.square([e[ln] for ln in lines])) / ww.sum()))
    return {"estimate": rms(used), "true": rms(at)}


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
    pred = calibrate.predict(robot, pkg, meas, p)["records"]
    err = np.array([r["error"] for r in pred])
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
            "expected": float(np.sqrt(np.mean(v) / 12.0)), "records": len(err),
            "errors": {r["line"]: r["error"] / dx for r in pred}}


def planned(robot, pkg, a, folder: Path) -> tuple[Path, dict, object]:
    """The plan file of ``--design``, or the plan of ``--plan N`` made in-process (A-optimal,
    IPOPT refinement, as ``mrpgen plan --mrps N --dx``) and written to ``--save`` / folder;
    and the candidates of the plan made here (None for a plan file)."""
    if a.design:
        return Path(a.design), json.loads(Path(a.design).read_text(encoding="utf-8")), None
    c = PL.candidates(robot, pkg, None, a.dx, per_pair=PL.spatial_per_pair(pkg, a.plan))
    doc = PL.plan(robot, pkg, a.plan, dx=a.dx, kind="A", given=c,
                  log=lambda m: print("  " + m, file=sys.stderr))
    path = Path(a.save) if a.save else folder / "plan.json"
    PL.write(doc, path)
    return path, doc, c


def held_prediction(pkg, names, cov, dps, dx: float) -> tuple[float, float]:
    """(model, own), rms over the design points ``dps`` in dx: the predicted sd of the
    calibrated model's prediction of each point's passive reading (g C g^T, g its sensitivity
    row to ``names``, C a design's covariance of them) and the point's own reading noise
    sqrt(v_r / 12). A held-out record is expected to be predicted to sqrt(model^2 + own^2)."""
    c = PL.from_design_points(pkg, dps, names)
    model = np.einsum("ri,ij,rj->r", c.J, cov, c.J)
    return math.sqrt(float(np.mean(model))) / dx, math.sqrt(float(np.mean(c.v)) / 12.0)


def print_held_prediction(pkg, names, cov, random_covs, sets, n: int, dx: float) -> None:
    """The held-out rms each set of design points (name -> points) is expected to show with
    the planned design and with the random ones (median), and where it meets dx."""
    for name, dps in sets.items():
        if not dps:
            continue
        model, own = held_prediction(pkg, names, cov, dps, dx)
        rand = float(np.median([held_prediction(pkg, names, r, dps, dx)[0]
                                for r in random_covs]))
        total = math.hypot(model, own)
        if own >= 1:
            need = "rms <= dx is out of reach: the records' own noise alone exceeds dx"
        elif total <= 1:
            need = "rms <= dx expected"
        else:
            need = (f"rms <= dx needs the model share <= {math.sqrt(1 - own**2):.3g} dx: "
                    f"about {math.ceil(n * model**2 / (1 - own**2))} MRPs of this design's "
                    "kind (variance ~ 1 / N)")
        print(f"predicted {name} rms: model {model:.3g} dx (random designs {rand:.3g} dx), "
              f"own quantisation {own:.3g} dx, expected {total:.3g} dx; {need}")


def compare_designs(robot, pkg, path: Path, doc: dict, draws: int, cands=None,
                    sets=None) -> None:
    """Print the planned design's predicted sigma (identify's covariance, weights 1/v_r) and
    that of ``draws`` random designs of the same size from the planner's candidates
    (``cands``, or computed again for a plan file); with ``sets`` (name -> design points)
    the held-out rms each set is expected to show (:func:`print_held_prediction`)."""
    dx, names = float(doc["dx"]), list(doc["parameters"])
    dps, ks, _ = PL.read(robot, pkg, path)
    if cands is None:
        cands = PL.candidates(robot, pkg, None, dx, seed=int(doc.get("seed", 0)),
                              per_pair=int(doc.get("candidates_per_pair", PL.PER_PAIR)))
    c = PL.restrict(cands, names)
    chosen = PL.from_design_points(pkg, dps, names, ks)
    cov = PL.covariance(chosen, range(len(dps)), dx)
    sig = np.sqrt(np.diag(cov))
    rng = np.random.default_rng([int(doc.get("seed", 0)), 11])
    rs, rp, rsig, rcov = [], [], [], []
    while len(rs) < draws:
        idx = rng.choice(len(c.J), size=len(dps), replace=False)
        if not PL._full_rank(c, idx):
            continue  # not feasible: a singular design identifies nothing
        cr = PL.covariance(c, idx, dx)
        rcov.append(cr)
        rsig.append(np.sqrt(np.diag(cr)))
        rs.append(math.sqrt(np.mean(np.diag(cr))))
        rp.append(PL.predicted_mean_abs(cr)["p95"])
    planned_rms = math.sqrt(np.mean(sig**2))
    p95 = PL.predicted_mean_abs(cov)["p95"]
    per = np.median(rsig, axis=0) / sig
    print(f"predicted sigma ({len(names)} parameters, dx = {dx:g}): planned design rms "
          f"{planned_rms / dx:.3g} dx, p95 of mean |error| {p95 / dx:.3g} dx; random designs "
          f"of {len(dps)} from the {len(c.J)} candidates (median of {draws}): rms "
          f"{np.median(rs) / dx:.3g} dx, p95 {np.median(rp) / dx:.3g} dx; random / planned: "
          f"rms sigma {np.median(rs) / planned_rms:.2f}, p95 {np.median(rp) / p95:.2f}, per "
          f"parameter median {np.median(per):.2f} (min {per.min():.2f})")
    if sets:
        print_held_prediction(pkg, names, cov, rcov, sets, len(dps), dx)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--robot", default="hexapod7", choices=sorted(FOLDERS))
    ap.add_argument("--robot-file", help="another robot file (with --generated): e.g. "
                                         "tests/data/hexapod7u.yaml")
    ap.add_argument("--generated", help="its generated package (mrpgen build -o DIR)")
    ap.add_argument("--trials", type=int, default=30)
    ap.add_argument("--mrps", type=int, default=120, help="near-home MRPs (default mode)")
    ap.add_argument("--dx", type=float, default=1e-5)
    ap.add_argument("--max-iter", type=int, default=MAX_ITER,
                    help=f"calibrate's iteration limit in every trial (default {MAX_ITER}, "
                    "calibrate's; the hexapod7u run in docs/calibration.md used 20, the "
                    "default then)")
    ap.add_argument("--plan", type=int, help="train on a plan of N MRPs made in-process")
    ap.add_argument("--design", help="train on this plan file (mrpgen plan -o)")
    ap.add_argument("--save", help="--plan: write the plan here")
    ap.add_argument("--held", type=int, default=40, help="near-home held-out MRPs (plan)")
    ap.add_argument("--held-seed", type=int, default=1)
    ap.add_argument("--check", type=int, default=0, help="also predict this many check points "
                    "(`simulate --points check`, seed --held-seed) in every trial")
    ap.add_argument("--random", type=int, default=20, help="random designs compared (plan)")
    ap.add_argument("--baseline", action="store_true",
                    help="plan: also train on as many near-home MRPs, same held-out set")
    ap.add_argument("--keep", help="write the trials' CSVs (train<t>.csv, held<t>.csv) and "
                                   "the plan here instead of a temporary folder")
    ap.add_argument("--processes", type=int, default=os.cpu_count() or 1,
                    help="trials run in this many worker processes (default: every core; "
                    "the figures do not depend on it: every trial is seeded by its index)")
    ap.add_argument("--json", help="write every trial's errors, sigmas and held-out figures "
                                   "here (one list per study: planned, then baseline)")
    a = ap.parse_args()
    if a.json:
        Path(a.json).unlink(missing_ok=True)  # one list per study of this run
    if bool(a.robot_file) != bool(a.generated):
        ap.error("--robot-file and --generated go together")
    robot = description.load(Path(a.robot_file) if a.robot_file
                             else ROOT / "robots" / f"{a.robot}.yaml")
    pkg = load_package(Path(a.generated) if a.generated
                       else ROOT / "generated" / FOLDERS[a.robot])
    a.robot = robot.name
    todo = simulate.pairs(robot, pkg, None, None)
    names = list(robot.parameter_names)
    with tempfile.TemporaryDirectory() as name:
        tmp = Path(a.keep or name)
        tmp.mkdir(parents=True, exist_ok=True)
        if a.plan or a.design:
            path, doc, cands = planned(robot, pkg, a, tmp)
            held, _ = design.designs_near_home(pkg, robot, todo, a.held, a.held_seed, dx=a.dx)
            check = (design.check_designs(pkg, robot, todo, a.check, a.held_seed, dx=a.dx)[0]
                     if a.check else None)
            setup = Setup(plan=path, held=held, check=check)
            train = [np.asarray(p["guess"]) for p in doc["points"]]
            same = sum(any(np.abs(h.pose - x).max() < 1e-6 for x in train) for h in held)
            print(f"{a.robot}: {len(train)} planned MRPs ({doc['criterion']}-optimal from "
                  f"{doc['candidates']} candidates, refinement "
                  f"{'used' if (doc.get('refinement') or {}).get('used') else 'not used'}) "
                  f"trained with the plan's weights; {len(held)} held-out MRPs designed near "
                  f"home (seed {a.held_seed}, {same} of them at a planned pose)")
            compare_designs(robot, pkg, path, doc, a.random, cands,
                            {"held-out": held, "check point": check})
            study(robot, pkg, setup, a, names, tmp)
            if a.baseline:
                base, _ = design.designs_near_home(pkg, robot, todo, len(train), 0, dx=a.dx)
                print(f"baseline: {len(base)} MRPs designed near home (seed 0, the planner's "
                      "candidate stream), unit weights, the same plants, phases and held-out "
                      "MRPs")
                study(robot, pkg, Setup(designs=base, held=held, check=check), a, names,
                      tmp / "baseline")
            return
        designs, _ = design.designs_near_home(pkg, robot, todo, a.mrps, 0, dx=a.dx)
        print(f"{a.robot}: {len(designs)} MRPs designed near home over {len(todo)} schemes")
        check = (design.check_designs(pkg, robot, todo, a.check, a.held_seed, dx=a.dx)[0]
                 if a.check else None)
        study(robot, pkg, Setup(designs=designs, check=check), a, names, tmp)
        all_records(robot, pkg, designs, a.dx, tmp)


_TRIALS: dict = {}  # what the trial workers share (inherited by fork)


def _trial_row(t: int) -> tuple[str, str, dict | None]:
    """Quantised trial t (study's set-up in _TRIALS): (status, its stderr line, its summary
    row or None when it did not converge)."""
    job = _TRIALS
    robot, names = job["robot"], job["names"]
    out = trial(robot, job["pkg"], job["setup"], t, job["dx"], job["tmp"], job["max_iter"])
    fit = out.get("_fit", {})
    line = (f"  trial {t}: {out['status']}, {out.get('records_used')} of {out.get('records')}"
            f" used, {len(out.get('outliers') or [])} outlier(s); the used records at the "
            f"estimate {fit.get('estimate', math.nan):.3f} dx, at the true parameters "
            f"{fit.get('true', math.nan):.3f} dx; held-out rms "
            f"{(out.get('validation') or {}).get('rms', math.nan):.3f} dx")
    if out["status"] != "converged":
        return out["status"], line, None
    est = np.array([out["parameters"][n] for n in names])
    held = (out["held"] or {}).get("parameters", [])
    # the rigid alignment of the gauge; none without held parameters (3rps4: full rank)
    true = (in_gauge(robot, out["_true"], est, held, ("base", "platform")) if held
            else np.asarray(out["_true"], dtype=float))
    cal = list(out["sigma"])
    return out["status"], line, {
        "t": t, "cal": cal, "quant": out["_held"], "fit": fit, "check": out.get("_check"),
        "err": [est[names.index(n)] - true[names.index(n)] for n in cal],
        "sig": [out["sigma"][n] for n in cal],
        "used": (out["records_used"], out["records"], len(out["validation"]["records"]),
                 out["validation"]["records_total"]),
        "rms": out["validation"]["rms"], "exp": out["validation"]["expected_rms"]}


def study(robot, pkg, setup: Setup, a, names, tmp: Path) -> None:
    """The exact-data run and the quantised trials (module docstring); with ``--json`` the
    trials' rows are appended to that file."""
    tmp.mkdir(parents=True, exist_ok=True)
    ex0 = trial(robot, pkg, setup, 0, 0.0, tmp, a.max_iter)
    v = ex0["validation"]
    print(f"exact data: {ex0['status']}, {ex0['records_used']} MRPs, rank {ex0['rank']}; "
          f"{len(v['records'])} held out predicted to max {v['max']:.2e} m")
    rows, status = [], []
    _TRIALS.update(robot=robot, pkg=pkg, setup=setup, dx=a.dx, names=names, tmp=tmp,
                   max_iter=a.max_iter)
    n = min(a.processes, a.trials)
    try:
        if n > 1:  # a fork pool; imap keeps the trials' order: the same output for any n
            with multiprocessing.get_context("fork").Pool(n) as pool:
                done = list(pool.imap(_trial_row, range(a.trials)))
        else:
            done = map(_trial_row, range(a.trials))
        for st, line, row in done:
            status.append(st)
            print(line, file=sys.stderr, flush=True)
            if row is not None:
                rows.append(row)
    finally:
        _TRIALS.clear()
    if a.json:
        dump = Path(a.json)
        old = json.loads(dump.read_text(encoding="utf-8")) if dump.exists() else []
        keys = ("t", "cal", "err", "sig", "rms", "exp", "used", "check")
        old.append([{k: r[k] for k in keys} | {"quant": {k: v for k, v in r["quant"].items()
                                                          if k != "errors"}} for r in rows])
        dump.write_text(json.dumps(old).replace("NaN", "null"), encoding="utf-8")  # strict JSON
    ok = status.count("converged")
    print(f"{a.trials} trials (dx = {a.dx:g}, random phases): {ok} converged "
          f"({', '.join(sorted(set(status)))})")
    if not ok:
        return
    summarise(rows)
    bad = [r for r in rows if r["fit"]["estimate"] > SPURIOUS * r["fit"]["true"]]
    if bad:
        print(f"{len(bad)} converged trial(s) ({', '.join(str(r['t']) for r in bad)}) in a "
              "spurious minimum: the records the fit used sit higher at the estimate than at "
              "the true parameters (weighted rms; the driver's minimum, not the model's); "
              f"the {len(rows) - len(bad)} other trials:")
        summarise([r for r in rows if r not in bad])


def summarise(rows: list[dict]) -> None:
    """Held-out rms, its decomposition and the parameter errors over the trials ``rows``."""
    if not rows:
        return
    rms, exp = np.array([r["rms"] for r in rows]), np.array([r["exp"] for r in rows])
    u = np.array([r["used"] for r in rows]).sum(axis=0)
    print(f"records: {u[0]} of {u[1]} calibrated, {u[2]} of {u[3]} held out predicted "
          "(the others: no model MRP found from their readings)")
    print(f"held-out rms: median {np.median(rms):.3f} dx, max {rms.max():.3f} dx "
          f"(expected from the noise model: median {np.median(exp):.3f} dx)")
    ratio = rms / exp
    pooled = math.sqrt(np.mean(rms**2) / np.mean(exp**2))
    print(f"held-out rms / expected (calibrate's noise model, per trial): median "
          f"{np.median(ratio):.3f}, max {ratio.max():.3f}; pooled over trials {pooled:.3f}")
    qr = np.array([r["quant"]["rms"] for r in rows])
    qe = np.array([r["quant"]["expected"] for r in rows])
    print(f"  quantisation alone (held-out predicted at the true parameters): rms median "
          f"{np.median(qr):.3f} dx, expected (finite differences of mrp) median "
          f"{np.median(qe):.3f} dx, pooled ratio "
          f"{math.sqrt(np.mean(qr**2) / np.mean(qe**2)):.3f}; the estimate's share, "
          f"sqrt(rms^2 - quantisation^2): achieved "
          f"{math.sqrt(max(np.mean(rms**2) - np.mean(qr**2), 0)):.3f} dx, "
          f"expected {math.sqrt(max(np.mean(exp**2) - np.mean(qe**2), 0)):.3f} dx")
    mod = np.array([r["quant"]["model"] for r in rows])
    print(f"  the calibrated model against the true geometry (the same held-out readings "
          f"predicted at both): rms median {np.median(mod):.3f} dx, max {mod.max():.3f} dx, "
          f"pooled {math.sqrt(np.mean(mod**2)):.3f} dx")
    if rows[0].get("check"):
        ck = [r["check"] for r in rows]
        c = {k: np.array([x[k] for x in ck]) for k in ("rms", "quant", "expected", "model")}
        per = [x["total"] for x in ck]
        print(f"check points ({min(per)}-{max(per)} measured per trial, `simulate --points "
              f"check`): {sum(x['records'] for x in ck)} of {sum(per)} predicted; "
              f"held-out rms median {np.median(c['rms']):.3f} dx, max {c['rms'].max():.3f} "
              f"dx, pooled {math.sqrt(np.mean(c['rms']**2)):.3f} dx; their own quantisation "
              f"{np.median(c['quant']):.3f} dx (expected {np.median(c['expected']):.3f}); "
              f"model against truth median {np.median(c['model']):.3f} dx")
    errs, sig, cal = np.array([r["err"] for r in rows]), np.array([r["sig"] for r in rows]), \
        rows[0]["cal"]
    # each trial's error against that trial's sigma: a design that lost a record predicts a
    # larger sigma for the parameters the record carried (hexapod7 b6x: 1.2-4.1e-5 m)
    ratios = np.sqrt(np.mean(np.square(errs / sig), axis=0))
    worst = int(np.argmax(ratios))
    spread = sig.max(axis=0) / sig.min(axis=0)
    print(f"error after rigid alignment / the trial's predicted sigma, rms over trials, "
          f"{len(ratios)} parameters: median {np.median(ratios):.2f}, max "
          f"{ratios[worst]:.2f} ({cal[worst]}); all errors / sigma rms "
          f"{np.sqrt(np.mean(np.square(errs / sig))):.2f}; predicted sigma over the trials: "
          f"largest / smallest up to {spread.max():.2f} ({cal[int(np.argmax(spread))]})")


def all_records(robot, pkg, designs, dx: float, tmp: Path) -> None:
    """Default mode: the fit of all records of trial 0."""
    allp = tmp / "all0.csv"
    true0 = perturbed_params(robot, simulate.PLANT_SCALE, 0)
    enc = Encoder(dx=dx, phase=np.random.default_rng([0, 7]).uniform(0.0, dx, robot.m))
    recs, _ = design.measure_designs(robot, pkg, true0, designs, enc, method="events")
    write_csv(recs, allp, robot)
    full = calibrate.run(robot, pkg, str(allp), engine="c", dx=dx)
    r = np.array([x["residual"] for x in full["record_residuals"]])
    print(f"all {len(recs)} records of trial 0: {full['status']}, {full['records_used']} "
          f"used, rms residual {np.sqrt(np.mean(r**2)):.3f} dx, max {np.abs(r).max():.2f} dx"
          f", {len(full['outliers'])} outlier(s)")


if __name__ == "__main__":
    main()
