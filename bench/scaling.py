"""Scaling table and plot: build cost and run time against the size of the robot.

    python bench/scaling.py [--plot docs/scaling.png] [--json FILE] [robot files ...]
    python bench/scaling.py --from-json FILE [--plot PNG]     (table and plot again, no runs)

Default robots: every robots/*.yaml and tests/data/decapod10.yaml (10 U-P-S legs, 210 six-leg
subsets). Per robot, in a fresh output folder and compiler cache:

- build: ``mrpgen build`` in a child process; its printed stages (load, derive, cse, print,
  compile: the shared library at -O2) and total, the child's peak resident memory, the op count;
- size: bytes of the robot's generated files (the runtime copied verbatim into every package
  not counted) and of the whole package;
- compile: the slowest single generated C file (``cc -O2 -std=c99 -c``, each file on its own);
- C: ns per call of all indicators (bench/harness_bench.c, native loop, median of 15 runs) and
  us per MRP solve (Newton from a point of the traced 1-DOF curve next to a sign change of the
  indicator, timed through ``mrp_many`` on 2000 copies of the record: the per-item ctypes cost
  is then negligible);
- Python: us per call of all indicators in the pure-Python module, and per item through the C
  library from Python, one call per item and in batches of 10 000 (``indicators_many``).

Times are medians; the machine's load average is printed, since builds share the cores.
"""

from __future__ import annotations

import argparse
import json
import os
import re
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
import timeit
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "bench"))

from bench import RUNTIME, c_times  # noqa: E402

DEFAULT = [*sorted((ROOT / "robots").glob("*.yaml")), ROOT / "tests" / "data" / "decapod10.yaml"]
STAGES = ("load", "derive", "cse", "print", "compile")


#: the build in a child that reports its own peak memory (and its compiler's) on exit
CHILD = ("import resource, sys\n"
         "from mrpgen.cli import main\n"
         "try:\n    rc = main(sys.argv[1:])\n"
         "finally:\n"
         "    own = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss\n"
         "    cc = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss\n"
         "    print(f'peak_kb {own} {cc}', file=sys.stderr)\n"
         "sys.exit(rc)\n")


def run_build(robot_file: Path, out: Path, cache: Path) -> dict:
    """``mrpgen build`` in a child: its stages, ops, counts and peak memory (MB)."""
    env = {**os.environ, "MRPGEN_CACHE": str(cache)}
    cmd = [sys.executable, "-c", CHILD, "build", str(robot_file), "-o", str(out)]
    t0 = time.perf_counter()
    proc = subprocess.run(cmd, cwd=ROOT, env=env, capture_output=True, text=True)
    wall = time.perf_counter() - t0
    if proc.returncode:
        raise SystemExit(f"{robot_file}: build failed: {proc.stderr.strip()}")
    stdout = proc.stdout
    head = re.search(r"m = (\d+) actuators, dof = (\d+), rho = (\d+), (\d+) schemes, (\d+) "
                     r"distinct indicators, (\d+) parameters", stdout)
    ops = int(re.search(r"(\d+) ops", stdout).group(1))
    stages = {k: float(v) for k, v in re.findall(r"(\w+) ([\d.]+) s", stdout.split("time:")[1])
              if k in STAGES}
    own_kb, cc_kb = map(int, re.search(r"peak_kb (\d+) (\d+)", proc.stderr).groups())
    m, dof, rho, schemes, subsets, params = map(int, head.groups())
    return {"m": m, "dof": dof, "schemes": schemes, "subsets": subsets, "params": params,
            "ops": ops, "stages": stages, "total": sum(stages.values()), "wall": wall,
            "warnings": [ln for ln in proc.stderr.splitlines() if "warning" in ln],
            "peak_mb": own_kb / 1024, "cc_peak_mb": cc_kb / 1024}


def sizes(folder: Path) -> tuple[int, int]:
    """Bytes of the robot's generated files (no runtime copies) and of the whole package."""
    files = [p for p in folder.iterdir() if p.is_file()]
    own = sum(p.stat().st_size for p in files if p.name not in RUNTIME)
    return own, sum(p.stat().st_size for p in files)


def slowest_compile(folder: Path) -> tuple[str, float]:
    cc = os.environ.get("CC") or shutil.which("cc") or "gcc"
    tmp = Path(tempfile.mkdtemp())
    worst = ("", 0.0)
    for src in sorted(folder.glob("*.c")):
        if src.name in RUNTIME:  # included by the robot's file, or compiled once per runtime
            continue
        t0 = time.perf_counter()
        subprocess.run([cc, "-O2", "-std=c99", "-c", str(src), "-I", str(folder), "-o",
                        str(tmp / (src.stem + ".o"))], check=True, capture_output=True)
        dt = time.perf_counter() - t0
        worst = max(worst, (src.name, dt), key=lambda t: t[1])
    shutil.rmtree(tmp, ignore_errors=True)
    return worst


def mrp_record(pkg, lib):
    """(scheme, k, theta, guess) of an MRP on the curve through HOME: the traced point just
    before a sign change of the watched indicator (the first scheme that has one)."""
    theta = lib.ik(pkg.HOME)
    for s, sc in enumerate(pkg.SCHEMES):
        for direction in (1.0, -1.0):
            curve = lib.trace(s, theta, pkg.HOME, step=0.002, n_steps=750, direction=direction)
            for k in range(len(sc.passive)):
                f = curve.indicators[:, k]
                for j in np.flatnonzero(f[:-1] * f[1:] < 0):
                    res = lib.mrp(s, theta, curve.poses[j], k=k, radius=0.008)
                    if res.status == 0:
                        return s, k, theta, curve.poses[j]
    return None


def median_per_call(fn, number: int, repeat: int = 5) -> float:
    return statistics.median(t / number for t in timeit.repeat(fn, number=number, repeat=repeat))


def run_times(folder: Path, name: str) -> dict:
    from mrpgen.package import load_package

    pkg = load_package(folder)
    lib = pkg.c_library()
    out = {"c_indicators_ns": c_times(folder, name)["indicators"]}
    rec = mrp_record(pkg, lib)
    if rec is not None:
        s, k, theta, guess = rec
        n = 2000
        batch = (np.full(n, s), np.tile(theta, (n, 1)), np.tile(guess, (n, 1)), np.full(n, k))
        res = lib.mrp_many(batch[0], batch[1], batch[2], k=batch[3], radius=0.008)
        assert np.all(res.status == 0)
        out["c_mrp_us"] = median_per_call(
            lambda: lib.mrp_many(batch[0], batch[1], batch[2], k=batch[3], radius=0.008), 1,
            repeat=5) / n * 1e6
        out["mrp_iterations"] = int(res.iterations[0])
        out["mrp_scheme"] = int(s)
    x = np.array(pkg.HOME)
    xs = np.tile(x, (10_000, 1))
    out["py_indicators_us"] = median_per_call(lambda: pkg.indicators(x), 20) * 1e6
    out["ctypes_indicators_us"] = median_per_call(lambda: lib.indicators(x), 2000) * 1e6
    out["batch_indicators_us"] = median_per_call(lambda: lib.indicators_many(xs), 1) / 1e4 * 1e6
    return out


def measure(robot_file: Path) -> dict:
    tmp = Path(tempfile.mkdtemp())
    cache = tmp / "cache"
    load = os.getloadavg()[0]
    res = run_build(robot_file, tmp / "pkg", cache)
    folder = tmp / "pkg"
    name = next(p.stem for p in folder.glob("*.h") if p.name not in RUNTIME)
    own, total = sizes(folder)
    res.update(name=name, file=str(robot_file.relative_to(ROOT)) if robot_file.is_relative_to(
        ROOT) else str(robot_file), size_own=own, size_total=total)
    res["compile_file"], res["compile_s"] = slowest_compile(folder)
    os.environ["MRPGEN_CACHE"] = str(cache)
    res.update(run_times(folder, name))
    res["load"] = max(load, os.getloadavg()[0])
    return res


def table(rows: list[dict]) -> str:
    head = ("| robot | legs | subsets | params | load | derive | cse | print | compile | "
            "build s | peak MB | ops | generated kB | slowest .c s | C indicators ns | "
            "C MRP us | Py indicators us | ctypes 1 call us | ctypes batch us/item |")
    lines = [head, "|" + "|".join("---" for _ in range(head.count("|") - 1)) + "|"]
    for r in rows:
        st = r["stages"]
        lines.append(
            f"| {r['name']} | {r['m']} | {r['subsets']} | {r['params']} | "
            + " | ".join(f"{st.get(k, 0):.2f}" for k in STAGES)
            + f" | {r['total']:.1f} | {r['peak_mb']:.0f} | {r['ops']} | "
            f"{r['size_own'] / 1e3:.0f} | {r['compile_s']:.1f} | {r['c_indicators_ns']:.0f} | "
            + (f"{r['c_mrp_us']:.1f}" if "c_mrp_us" in r else "-")
            + f" | {r['py_indicators_us']:.0f} | {r['ctypes_indicators_us']:.2f} | "
            f"{r['batch_indicators_us']:.3f} |")
    return "\n".join(lines)


def plot(rows: list[dict], path: Path) -> None:
    import matplotlib
    import matplotlib.ticker

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, figsize=(10, 4), sharey=True)
    for ax, key, label in ((axes[0], "subsets", "delta-subsets of legs (indicators)"),
                           (axes[1], "params", "parameters")):
        for r in rows:
            bottom = 0.0
            ax.scatter([r[key]], [r["total"]], color="k", zorder=3)
            for k, colour in zip(STAGES, ("C0", "C1", "C2", "C3", "C4")):
                v = r["stages"].get(k, 0.0)
                ax.bar(r[key], v, bottom=bottom, width=max(r[key] * 0.08, 0.6), color=colour,
                       label=k if r is rows[0] else None, alpha=0.8)
                bottom += v
            same = [q for q in rows if q[key] == r[key]]  # stack labels of equal abscissae
            ax.annotate(r["name"], (r[key], r["total"]), textcoords="offset points",
                        xytext=(4, 4 + 10 * same.index(r)), fontsize=8)
        ax.set_xscale("log")
        ax.xaxis.set_major_formatter(matplotlib.ticker.ScalarFormatter())
        ax.xaxis.set_minor_formatter(matplotlib.ticker.NullFormatter())
        ax.set_xticks(sorted({r[key] for r in rows}))
        ax.set_xlabel(label)
        ax.grid(True, which="both", alpha=0.3)
    axes[0].set_ylabel("build time [s] (stacked stages)")
    axes[0].legend(fontsize=8, loc="upper left")
    load = max((r.get("load", 0.0) for r in rows), default=0.0)
    fig.suptitle(f"mrpgen build time per stage (load average up to {load:.1f} on "
                 f"{os.cpu_count()} cores)")
    fig.tight_layout()
    fig.savefig(path, dpi=110)


def main(argv: list[str]) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("robots", nargs="*", type=Path)
    ap.add_argument("--plot", type=Path, help="write the PNG plot here")
    ap.add_argument("--json", type=Path, help="write the measurements here")
    ap.add_argument("--from-json", type=Path, help="table and plot of earlier measurements")
    args = ap.parse_args(argv)
    if args.from_json:
        rows = json.loads(args.from_json.read_text())
        print(table(rows))
        if args.plot:
            plot(rows, args.plot)
        return
    files = [p.resolve() for p in args.robots] or DEFAULT
    load0 = os.getloadavg()
    rows = []
    for f in files:
        r = measure(f)
        rows.append(r)
        print(f"{r['name']}: build {r['total']:.1f} s, {r['ops']} ops, "
              f"{r['size_own'] / 1e3:.0f} kB", file=sys.stderr, flush=True)
    print(f"mrpgen scaling (load average {load0[0]:.1f} -> {os.getloadavg()[0]:.1f} on "
          f"{os.cpu_count()} cores; medians)\n")
    print(table(rows))
    if args.json:
        args.json.write_text(json.dumps(rows, indent=1))
    if args.plot:
        plot(rows, args.plot)
        print(f"\nplot: {args.plot}")


if __name__ == "__main__":
    main(sys.argv[1:])
