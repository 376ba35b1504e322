"""Benchmark: build time per stage, generated C / Python call times, Pinocchio baseline.

    python bench/bench.py [--baseline REV] [robots/4rpr.yaml robots/hexapod7.yaml]

Prints, per robot: build time by stage (fresh output folder and compiler cache); C ns/call
(native loop, median of 15 runs of 200k calls, bench/harness_bench.c at -O2, the thread's CPU
time), Python us/call (median of timeit repeats) for residual+Jacobian, all indicators, one
indicator with its full gradient, all indicators plus one full gradient; and the same
quantities from the Pinocchio reference in the same process, with the ratio Pinocchio /
generated C; the lines of generated C and Python; and with --baseline REV (a git revision of
this repository, e.g. the commit before a change), the same C timings and sizes of the code
that revision generates, built and timed in this run (new and baseline timing programs in
turn, medians over 5 rounds), with the ratio new / baseline; and the per-item cost from Python
of the batched C entry points (ik_many, indicators_many, mrp_many) for batches of 1, 100 and
10 000 items beside one ctypes call per item. With valgrind on the PATH, also the instructions
per call of the same C functions (callgrind, bench/harness_count.c at -O2; exact and
independent of the load on the machine), for the new code and the baseline.
"""

from __future__ import annotations

import os
import shutil
import statistics
import subprocess
import sys
import tempfile
import timeit
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from mrpgen.codegen.build import build  # noqa: E402
from mrpgen.reference.pinocchio_ref import PinocchioReference  # noqa: E402

QUANTITIES = ("residual_jacobian", "indicators", "indicator_gradient", "indicators_plus_gradient")


def median_time(fn, number: int, repeat: int = 7) -> float:
    """Median seconds per call."""
    return statistics.median(t / number for t in timeit.repeat(fn, number=number, repeat=repeat))


def c_timer(folder: Path, name: str) -> Path:
    """bench/harness_bench.c compiled at -O2 against the package in ``folder``."""
    exe = Path(tempfile.mkdtemp()) / f"bench_{name}"
    cc = os.environ.get("CC") or shutil.which("cc") or "gcc"
    subprocess.run([cc, "-O2", "-std=c99", f'-DROBOT_HEADER="{name}.h"', f"-DPREFIX={name}",
                    f"-DPREFIX_UPPER={name.upper()}", f"-I{folder}",
                    str(ROOT / "bench" / "harness_bench.c"), str(folder / f"{name}.c"), "-lm",
                    "-o", str(exe)], check=True)
    return exe


def c_times(folder: Path, name: str) -> dict[str, float]:
    """ns per call of each quantity for the package in ``folder``."""
    return run_timers(c_timer(folder, name))[0]


def run_timers(*exes: Path, rounds: int = 1) -> list[dict[str, float]]:
    """ns per call of each quantity for each timing program; with several programs (new and
    baseline) they run in turn, ``rounds`` times, and each figure is the median over the
    rounds, so that a change of load on the machine hits both alike."""
    runs: list[list[dict[str, float]]] = [[] for _ in exes]
    for _ in range(rounds):
        for i, exe in enumerate(exes):
            out = subprocess.run([str(exe)], capture_output=True, text=True, check=True).stdout
            runs[i].append({k: float(v) for k, v in (line.split() for line in out.splitlines())})
    return [{q: statistics.median(r[q] for r in rs) for q in rs[0]} for rs in runs]


def c_instructions(folder: Path, name: str) -> dict[str, float] | None:
    """Instructions per call of each quantity (valgrind callgrind; None without valgrind): the
    totals of 1000 and 2000 calls, their difference over 1000 (set-up cancels)."""
    valgrind = shutil.which("valgrind")
    if valgrind is None:
        return None
    tmp = Path(tempfile.mkdtemp())
    exe = tmp / f"count_{name}"
    cc = os.environ.get("CC") or shutil.which("cc") or "gcc"
    subprocess.run([cc, "-O2", "-std=c99", f'-DROBOT_HEADER="{name}.h"', f"-DPREFIX={name}",
                    f"-DPREFIX_UPPER={name.upper()}", f"-I{folder}",
                    str(ROOT / "bench" / "harness_count.c"), str(folder / f"{name}.c"), "-lm",
                    "-o", str(exe)], check=True)

    def total(q: str, calls: int) -> int:
        out = tmp / f"cg.{q}.{calls}"
        subprocess.run([valgrind, "--tool=callgrind", f"--callgrind-out-file={out}", str(exe),
                        q, str(calls)], check=True, capture_output=True)
        line = next(ln for ln in out.read_text().splitlines() if ln.startswith("totals:"))
        return int(line.split()[1])

    return {q: (total(q, 2000) - total(q, 1000)) / 1000 for q in QUANTITIES}


#: the runtime copied verbatim into every package (not counted as generated code)
RUNTIME = {"mrp_runtime.c", "mrp_runtime.h", "mrp_csv.c", "mrp_calibrate_main.c",
           "mrp_runtime.py"}


def generated_lines(folder: Path) -> tuple[int, int]:
    """Lines of robot-specific generated C (.c, .h) and Python in a package folder (the
    runtime files copied verbatim into every package are not counted)."""
    count = lambda pattern: sum(len(p.read_text().splitlines())  # noqa: E731
                                for p in folder.glob(pattern) if p.name not in RUNTIME)
    return count("*.[ch]"), count("*.py")


BATCHES = (1, 100, 10_000)


def batched(pkg, lib) -> None:
    """us per item from Python: one ctypes call per item, and the *_many entry points."""
    rng = np.random.default_rng(0)
    span = np.where(np.arange(len(pkg.HOME)) < (3 if len(pkg.HOME) == 6 else 2), 0.01, 0.03)
    xs = np.array(pkg.HOME) + span * rng.uniform(-1, 1, (max(BATCHES), len(pkg.HOME)))
    rec = None
    theta = lib.ik(pkg.HOME)
    for s in range(len(pkg.SCHEMES)):  # an MRP of the curve through HOME, as a record
        curve = lib.trace(s, theta, pkg.HOME, step=0.002, n_steps=750)
        f = curve.indicators[:, 0]
        j = np.flatnonzero(f[:-1] * f[1:] < 0)
        if len(j) and lib.mrp(s, theta, curve.poses[j[0]], radius=0.008).status == 0:
            rec = (s, curve.poses[j[0]])
            break
    print(f"  batched C from Python, us per item ({' / '.join(map(str, BATCHES))} items per "
          "call; 'single': one ctypes call per item)")
    items = {
        "ik": (lambda i: lib.ik(xs[i]), lambda n: lib.ik_many(xs[:n])),
        "indicators": (lambda i: lib.indicators(xs[i]), lambda n: lib.indicators_many(xs[:n])),
    }
    if rec is not None:
        s, g = rec
        n_max = max(BATCHES)
        sch, ths, gs = np.full(n_max, s), np.tile(theta, (n_max, 1)), np.tile(g, (n_max, 1))
        items["mrp"] = (lambda i: lib.mrp(s, theta, g, radius=0.008),
                        lambda n: lib.mrp_many(sch[:n], ths[:n], gs[:n], radius=0.008))
    for q, (single, many) in items.items():
        t1 = median_time(lambda f=single: f(0), 200 if q != "mrp" else 50)
        per = [median_time(lambda n=n, f=many: f(n), max(1, 2000 // n), repeat=5) / n
               for n in BATCHES]
        print(f"  {q + '_many':26s} single {t1 * 1e6:8.2f}   "
              + "   ".join(f"{n:>6d}: {t * 1e6:8.3f}" for n, t in zip(BATCHES, per))
              + f"   (single / 10000-batch: {t1 / per[-1]:.0f}x)")


def baseline_package(rev: str, robot_file: str, name: str) -> tuple[Path, float]:
    """Build ``robot_file`` (fresh compiler cache) with the mrpgen of git revision ``rev``: the
    package folder and the build's total seconds (its stages, compile included)."""
    tmp = Path(tempfile.mkdtemp())
    src = tmp / "src"
    src.mkdir()
    archive = subprocess.run(["git", "-C", str(ROOT), "archive", rev], capture_output=True,
                             check=True).stdout
    subprocess.run(["tar", "-x", "-C", str(src)], input=archive, check=True)
    out = tmp / name
    code = ("import sys; from mrpgen.codegen.build import build; "
            "print(sum(build(sys.argv[1], sys.argv[2]).timings.values()))")
    res = subprocess.run([sys.executable, "-c", code, str(Path(robot_file).resolve()), str(out)],
                         cwd=src, env={**os.environ, "PYTHONPATH": str(src),
                                       "MRPGEN_CACHE": str(tmp / "cache")},
                         check=True, capture_output=True, text=True)
    return out, float(res.stdout.split()[-1])


def bench(robot_file: str, baseline: str | None = None) -> None:
    tmp = Path(tempfile.mkdtemp())
    os.environ["MRPGEN_CACHE"] = str(tmp / "cache")  # compile from scratch
    res = build(robot_file, tmp / "gen")
    robot, pkg_dir = res.robot, tmp / "gen"
    from mrpgen.package import load_package

    pkg = load_package(pkg_dir)
    lib = pkg.c_library()
    stages = ", ".join(f"{k} {v:.2f} s" for k, v in res.timings.items())
    print(f"\n{robot.name}: m={robot.m} dof={robot.dof} params={len(robot.parameters)} "
          f"ops={res.ops}")
    print(f"  build: {stages}; total {sum(res.timings.values()):.2f} s")

    x, p = np.array(pkg.HOME), pkg.NOMINAL
    th = pkg.ik(x)
    ref = PinocchioReference(robot)
    subsets = [tuple(s) for s in pkg.SUBSETS]
    xs = [x.copy() for _ in range(2)]

    def ref_grad():
        f = ref.indicator(x, subsets[0])
        h = 1e-6
        gx = [(ref.indicator(x + h * e, subsets[0]) - ref.indicator(x - h * e, subsets[0]))
              for e in np.eye(len(x))]
        gp = [(PinocchioReference(robot, p + h * e).indicator(x, subsets[0])
               - PinocchioReference(robot, p - h * e).indicator(x, subsets[0]))
              for e in np.eye(len(p))]
        return f, gx, gp

    py = {
        "residual_jacobian": lambda: pkg.closure_and_jacobian(x, th, p),
        "indicators": lambda: pkg.indicators(x, p),
        "indicator_gradient": lambda: pkg.indicator_gradient(0, x, p),
        "indicators_plus_gradient": lambda: pkg.indicators_gradient(0, x, p),
    }
    ctypes_ = {
        "residual_jacobian": lambda: lib.closure_and_jacobian(x, th, p),
        "indicators": lambda: lib.indicators(x, p),
        "indicator_gradient": lambda: lib.indicator_gradient(0, x, p),
        "indicators_plus_gradient": lambda: lib.indicators_gradient(0, x, p),
    }
    pin = {
        "residual_jacobian": lambda: (ref.closure_residual(x, th), ref.closure_jacobian_pose(x)),
        "indicators": lambda: [ref.indicator(x, s) for s in subsets],
        "indicator_gradient": ref_grad,
        "indicators_plus_gradient": lambda: ([ref.indicator(x, s) for s in subsets], ref_grad()),
    }
    del xs
    exe = c_timer(pkg_dir, robot.name)
    old, old_build = baseline_package(baseline, robot_file, robot.name) if baseline else (None, 0)
    if old is None:
        c = run_timers(exe)[0]
    else:  # new and baseline in turn: medians over 5 rounds
        c, old_c = run_timers(exe, c_timer(old, robot.name), rounds=5)
    print(f"  {'quantity':26s} {'C ns':>9s} {'C ctypes us':>12s} {'Python us':>10s} "
          f"{'Pinocchio us':>13s} {'Pin/C':>9s} {'Pin/Py':>7s}")
    for q in QUANTITIES:
        slow = q.endswith("gradient")
        t_py = median_time(py[q], 20 if slow else 200) * 1e6
        t_ct = median_time(ctypes_[q], 2000) * 1e6
        t_pin = median_time(pin[q], 2 if slow else 200, repeat=5 if slow else 7) * 1e6
        print(f"  {q:26s} {c[q]:9.1f} {t_ct:12.2f} {t_py:10.1f} {t_pin:13.1f} "
              f"{t_pin * 1e3 / c[q]:9.0f} {t_pin / t_py:7.1f}")
    print("  (indicator_gradient on Pinocchio = indicator + central differences, parameters on "
          "rebuilt models)")
    batched(pkg, lib)
    lines_c, lines_py = generated_lines(pkg_dir)
    runtime = sum(len(q.read_text().splitlines()) for q in pkg_dir.iterdir() if q.name in RUNTIME)
    print(f"  generated lines: C {lines_c}, Python {lines_py} (plus {runtime} lines of runtime "
          "copied verbatim)")
    count = c_instructions(pkg_dir, robot.name)
    if count and not baseline:
        print("  C instructions per call (callgrind): "
              + ", ".join(f"{q} {count[q]:.0f}" for q in QUANTITIES))
    if baseline:
        old_count = c_instructions(old, robot.name) if count else None
        old_lc, old_lpy = generated_lines(old)
        print(f"  baseline {baseline}: build {old_build:.2f} s (new / baseline "
              f"{sum(res.timings.values()) / old_build:.2f}); generated lines C {old_lc}, "
              f"Python {old_lpy} "
              f"(new / baseline: C {lines_c / old_lc:.2f}, Python {lines_py / old_lpy:.2f})")
        for q in QUANTITIES:
            line = (f"  {q:26s} C ns: new {c[q]:8.1f}, baseline {old_c[q]:8.1f}, "
                    f"new / baseline {c[q] / old_c[q]:.2f}")
            if count and old_count:
                line += (f"; instructions: new {count[q]:6.0f}, baseline {old_count[q]:6.0f}, "
                         f"new / baseline {count[q] / old_count[q]:.2f}")
            print(line)


def main(argv: list[str]) -> None:
    import argparse

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--baseline", metavar="REV", help="a git revision to build and time "
                    "beside (ratios new / baseline)")
    ap.add_argument("robots", nargs="*", help="robot files (default: 4RPR and hexapod7)")
    args = ap.parse_args(argv)
    files = args.robots or [str(ROOT / "robots" / "4rpr.yaml"),
                            str(ROOT / "robots" / "hexapod7.yaml")]
    print("mrpgen benchmark (medians; ratios measured in this process/machine)")
    for f in files:
        bench(f, args.baseline)


if __name__ == "__main__":
    main(sys.argv[1:])
