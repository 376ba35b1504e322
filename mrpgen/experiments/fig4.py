"""The paper's experiment (Fig. 3/4, docs/method.md §8) and the encoder-offset study.

Lock theta1 + theta4; the MRP of theta2 driven by theta3 (points of B) and of theta3 driven by
theta2 (points of D); point sets grid 4x4 and circle 20 (mrpgen.experiments.design); plant =
Pinocchio at pi0 + (dL, -dL, -dL, -dL, +dL); encoders quantised to dx; calibration by the
generated driver from pi0. Figure of merit: mean |pi_v - pi_true| after iteration v.

Each design point is computed once on the nominal model; every trial measures it on the plant
with the event-based sweep (:meth:`Plant.mrp_events`, the limit of an infinitely fine sweep).
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..data import scheme_of
from .design import DesignPoint, design_points, measure_designs, paper_points
from .plant import Encoder, paper_plant_params

DXS = (0.0, 1e-4, 1e-3)
SETS = ("grid", "circle")
PASSIVES = ("theta2", "theta3")
SCHEMES = {"theta2": "lock theta1+theta4, drive theta3, watch theta2",
           "theta3": "lock theta1+theta4, drive theta2, watch theta3"}


@dataclass
class Dataset:
    schemes: list[int]
    readings: np.ndarray
    failures: list[str]


def designs(robot, pkg, kind: str, dx: float = 1e-3) -> list[DesignPoint]:
    """Design points of the paper experiment for point set `kind` (both schemes)."""
    out = []
    for passive in PASSIVES:
        for dp in design_points(pkg, robot, SCHEMES[passive], paper_points(kind, passive),
                                dx=dx):
            if not dp.ok:
                raise RuntimeError(f"paper design point rejected: {dp.reason}")
            out.append(dp)
    return out


def measure(robot, pkg, points: list[DesignPoint], true_params, encoder: Encoder) -> Dataset:
    """Measure the design points on the plant (event mode) as calibration input arrays."""
    records, failed = measure_designs(robot, pkg, true_params, points, encoder,
                                      method="events")
    schemes = [scheme_of(robot, r.locked, r.driver, r.passive)[0] for r in records]
    readings = np.array([[r.readings[n] for n in pkg.ACTUATORS] for r in records])
    return Dataset(schemes, readings, [f.reason for f in failed])


def errors_per_iteration(pkg, data: Dataset, true_params, iterations: int = 5,
                         use_driver: bool = False) -> list[float]:
    """mean |pi_v - pi_true| for v = 0..iterations (the estimate is held after convergence)."""
    cal = __import__(pkg.__name__ + ".calibration", fromlist=["calibrate"])
    res = cal.calibrate(data.schemes, data.readings, use_driver=use_driver,
                        max_iter=iterations)
    if res.status not in ("converged", "no_convergence"):
        raise RuntimeError(f"calibration {res.status}: {res.message}")
    hist = [np.array(list(h["parameters"].values())) for h in res.iterations]
    hist += [hist[-1]] * (iterations + 1 - len(hist))
    return [float(np.mean(np.abs(h - true_params))) for h in hist]


def run(robot, pkg, out_dir: str | Path, iterations: int = 5) -> dict:
    """Fig. 4: table, JSON and PNG in out_dir."""
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    true = paper_plant_params(robot)
    results = {"true_params": dict(zip(robot.parameter_names, map(float, true))), "curves": {}}
    for kind in SETS:
        pts = designs(robot, pkg, kind)
        for dx in DXS:
            data = measure(robot, pkg, pts, true, Encoder(dx=dx))
            curve = errors_per_iteration(pkg, data, true, iterations)
            results["curves"][f"{kind} dx={dx:g}"] = {
                "set": kind, "dx": dx, "records": len(data.schemes),
                "failures": data.failures, "mean_abs_error": curve}
    (out_dir / "fig4.json").write_text(json.dumps(results, indent=2))
    (out_dir / "fig4.md").write_text(table(results, iterations))
    plot(results, out_dir / "fig4.png", iterations)
    return results


def table(results: dict, iterations: int) -> str:
    head = "| point set | dx [m] | records | " + " | ".join(f"v={v}" for v in
                                                           range(iterations + 1)) + " |"
    lines = [head, "|" + "---|" * (iterations + 4)]
    for c in results["curves"].values():
        lines.append(f"| {c['set']} | {c['dx']:g} | {c['records']} | "
                     + " | ".join(f"{e:.2e}" for e in c["mean_abs_error"]) + " |")
    return "\n".join(lines) + "\n"


def plot(results: dict, path: Path, iterations: int) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, figsize=(10, 4), sharey=True)
    for ax, kind, title in zip(axes, SETS, ("a) 4x4 grid", "b) 20 points on a circle")):
        for c in results["curves"].values():
            if c["set"] == kind:
                label = "exact" if c["dx"] == 0 else f"dx = {c['dx']:g} m"
                ax.semilogy(range(iterations + 1), np.maximum(c["mean_abs_error"], 1e-17), "o-",
                            label=label)
        ax.set_title(title)
        ax.set_xlabel("iteration v")
        ax.grid(True, which="both", alpha=0.3)
    axes[0].set_ylabel("mean |pi_v - pi_true| [m]")
    axes[0].legend()
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def all_scheme_designs(robot, pkg, per_scheme: int = 8, dx: float = 1e-4,
                       lo: float = 0.1, hi: float = 0.4, n: int = 7) -> list[DesignPoint]:
    """A richer design: every actuation scheme, candidate points of the passive platform point
    on an n x n grid over [lo, hi]^2, up to `per_scheme` accepted points per scheme, spread
    evenly over the accepted ones (deterministic)."""
    cand = [np.array([x, y]) for x in np.linspace(lo, hi, n) for y in np.linspace(lo, hi, n)]
    out = []
    for s in range(len(pkg.SCHEMES)):
        acc = [dp for dp in design_points(pkg, robot, s, cand, dx=dx) if dp.ok]
        if acc:
            pick = np.linspace(0, len(acc) - 1, min(per_scheme, len(acc))).round().astype(int)
            out += [acc[i] for i in sorted(set(pick))]
    return out


#: designs compared by the study: name -> (point set, use the driver readings)
STUDY_DESIGNS = {
    "paper grid (32 MRPs, 2 schemes)": ("grid", False),
    "paper circle (40 MRPs, 2 schemes)": ("circle", False),
    "paper grid + driver readings": ("grid", True),
    "all 12 schemes (96 MRPs)": ("all", False),
    "all 12 schemes + driver readings": ("all", True),
}


def _trial(args):
    robot, pkg_dir, sets, dx, phase, iterations = args
    from ..package import load_package

    pkg = load_package(pkg_dir)
    true = paper_plant_params(robot)
    enc = Encoder(dx=dx, phase=phase)
    data = {k: measure(robot, pkg, pts, true, enc) for k, pts in sets.items()}
    return {name: errors_per_iteration(pkg, data[kind], true, iterations, driver)[-1]
            for name, (kind, driver) in STUDY_DESIGNS.items()}


def offset_study(robot, pkg_dir, dx: float = 1e-4, trials: int = 100, seed: int = 0,
                 iterations: int = 8, processes: int | None = None) -> dict:
    """Final calibration error of every STUDY_DESIGNS entry over `trials` random encoder
    phases (sub-count zero offsets, uniform in [0, dx) per actuator): median, p95, fraction
    below dx. Every trial measures each design once on the plant and calibrates every
    variant on the same data. The phases are drawn before the trials run, so the figures are
    the same for any number of worker processes (default: every core)."""
    import multiprocessing
    import os

    from ..package import load_package
    from .progress import progress

    pkg = load_package(pkg_dir)
    sets = {"grid": designs(robot, pkg, "grid"), "circle": designs(robot, pkg, "circle"),
            "all": all_scheme_designs(robot, pkg, dx=dx)}
    rng = np.random.default_rng(seed)
    jobs = [(robot, str(pkg_dir), sets, dx, rng.uniform(0.0, dx, robot.m), iterations)
            for _ in range(trials)]
    processes = processes or os.cpu_count() or 1
    if processes > 1 and trials > 1:
        with multiprocessing.get_context("fork").Pool(min(processes, trials)) as pool:
            rows = list(progress(pool.imap(_trial, jobs), trials, "offset study"))
    else:
        rows = list(progress(map(_trial, jobs), trials, "offset study"))
    out = {"dx": dx, "trials": trials, "seed": seed, "designs": {}}
    for name in STUDY_DESIGNS:
        f = np.array([r[name] for r in rows])
        out["designs"][name] = {"median": float(np.median(f)),
                                "p95": float(np.percentile(f, 95)),
                                "fraction_below_dx": float(np.mean(f < dx)),
                                "max": float(f.max())}
    return out


def study_table(study: dict) -> str:
    dx = study["dx"]
    lines = [f"Final mean |pi - pi_true| over {study['trials']} random encoder phases, "
             f"dx = {dx:g} m (seed {study['seed']}):", "",
             "| design | median | p95 | fraction below dx | max |", "|---|---|---|---|---|"]
    for name, r in study["designs"].items():
        lines.append(f"| {name} | {r['median']:.2e} ({r['median'] / dx:.2f} dx) | "
                     f"{r['p95']:.2e} ({r['p95'] / dx:.2f} dx) | {r['fraction_below_dx']:.2f} | "
                     f"{r['max']:.2e} |")
    return "\n".join(lines) + "\n"
