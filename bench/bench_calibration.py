"""Benchmark: the 4RPR calibration (5 parameters, to convergence).

    python bench/bench_calibration.py [--sizes 1000,10000,100000] [--cli] [--skip-small]

1. 32 MRP records (medians, in this process): the generated C driver (one ctypes call), the
   generated Python driver, and the same Gauss-Newton done on the Pinocchio reference (MRPs
   located on the reference, sensitivities by central differences on rebuilt models), with the
   ratios. The records are exact MRPs of the simulated plant's geometry (docs/method.md §8:
   pi0 + (dL, -dL, -dL, -dL, dL)), 16 per scheme of the paper (lock theta1+theta4; 3->2, 2->3).
2. Scaling in the record count: the 32 records measured on the Pinocchio plant
   (`mrpgen simulate --points grid --dx 1e-4 --seed 0`) replicated to 1e3, 1e4, 1e5 records;
   each engine and size in a fresh subprocess (the generated package and numpy only), which
   reports the time of the calibrate call and its peak resident memory (VmHWM of that
   process, and its growth during the call). Ratios against the
   smallest size of the same engine in this run: linear cost gives time ratio = size ratio.
   With --cli, also the command `mrpgen calibrate` end to end: on the 32 records (process start
   included, median of 5) and on the 1e5-record CSV (reading included).
"""

from __future__ import annotations

import argparse
import json
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "tests"))


def median(fn, repeat: int) -> tuple[float, object]:
    times, out = [], None
    for _ in range(repeat):
        t = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - t)
    return statistics.median(times), out


def small() -> None:
    from test_calibration import CAL, PKG, TRUE, exact_records

    from mrpgen.description import load
    from mrpgen.reference import calibration_ref

    robot = load(ROOT / "robots" / "4rpr.yaml")
    schemes, readings = exact_records(TRUE)
    lib = PKG.c_library()
    t_c, c = median(lambda: lib.calibrate(schemes, readings), 51)
    t_py, py = median(lambda: CAL.calibrate(schemes, readings), 11)
    records = [(PKG.SCHEMES[s].locked, PKG.SCHEMES[s].passive[0], t)
               for s, t in zip(schemes, readings, strict=True)]
    guesses = [CAL.fit_pose(t)[0] for t in readings]
    t_pin, hist = median(lambda: calibration_ref.calibrate(robot, records, guesses, PKG.NOMINAL),
                         1)

    def err(p):
        return float(np.mean(np.abs(np.asarray(p)[:5] - TRUE)))

    print(f"4RPR calibration: {len(schemes)} MRP records, 5 parameters, to convergence")
    print(f"  generated C driver      {t_c * 1e6:10.1f} us  ({len(c['history']) - 1} iterations, "
          f"final mean error {err(c['parameters']):.1e})")
    print(f"  generated Python driver {t_py * 1e3:10.2f} ms  ({len(py.iterations) - 1} "
          f"iterations, final mean error {err(list(py.parameters.values())):.1e})")
    print(f"  Pinocchio reference     {t_pin * 1e3:10.1f} ms  ({len(hist) - 1} iterations, "
          f"final mean error {err(hist[-1]):.1e})")
    print(f"  ratio Pinocchio / C {t_pin / t_c:8.0f}x   Pinocchio / Python {t_pin / t_py:6.0f}x   "
          f"Python / C {t_py / t_c:5.0f}x")


def peak_rss_mb() -> float:
    """Peak resident memory of this process [MB]: VmHWM (Linux; fresh at exec, unlike
    getrusage's ru_maxrss, which a child inherits from a larger parent), else ru_maxrss."""
    try:
        with open("/proc/self/status") as f:
            for line in f:
                if line.startswith("VmHWM:"):
                    return int(line.split()[1]) / 1024.0
    except OSError:
        pass
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0  # kB on Linux


def child(engine: str, n: int, data: str) -> None:
    """One calibration of n replicated records in this (fresh) process; prints JSON."""
    from mrpgen.package import load_package

    pkg = load_package(ROOT / "generated" / "fourrpr")
    arrays = np.load(data)
    reps = -(-n // len(arrays["schemes"]))
    schemes = np.tile(arrays["schemes"], reps)[:n]
    readings = np.tile(arrays["readings"], (reps, 1))[:n]
    if engine == "c":
        lib = pkg.c_library()
        run = lambda: lib.calibrate(schemes, readings)  # noqa: E731
    else:
        cal = __import__(pkg.__name__ + ".calibration", fromlist=["calibrate"])
        run = lambda: cal.calibrate(schemes, readings)  # noqa: E731
    before = peak_rss_mb()
    t = time.perf_counter()
    out = run()
    elapsed = time.perf_counter() - t
    if engine == "c":
        status, used, params = out["status"], out["records_used"], out["parameters"].tolist()
    else:
        status, used, params = out.status, out.records_used, list(out.parameters.values())
    print(json.dumps({"time": elapsed, "rss_before": before, "rss_peak": peak_rss_mb(),
                      "status": status, "used": used, "params": params}))


def spawn(args: list[str]) -> tuple[str, float]:
    """Run a command; (stdout, wall time)."""
    t = time.perf_counter()
    res = subprocess.run(args, capture_output=True, text=True, cwd=ROOT)
    if res.returncode != 0:
        raise RuntimeError(f"{' '.join(args)} failed:\n{res.stderr}")
    return res.stdout, time.perf_counter() - t


def cli_child(args: list[str]) -> None:
    """`mrpgen <args>` in this process, then its peak memory on stderr (last line)."""
    from mrpgen.cli import main

    sys.argv = ["mrpgen", *args]
    try:
        sys.exit(main())
    finally:
        print(f"peak {peak_rss_mb():.1f}", file=sys.stderr)


def scaling(sizes: list[int], cli: bool) -> None:
    from mrpgen.data import read_measurements
    from mrpgen.description import load

    robot = load(ROOT / "robots" / "4rpr.yaml")
    with tempfile.TemporaryDirectory() as tmp:
        csv = Path(tmp) / "mrp.csv"
        subprocess.run([sys.executable, "-m", "mrpgen.cli", "simulate", "robots/4rpr.yaml",
                        "--points", "grid", "--dx", "1e-4", "--seed", "0", "-o", str(csv)],
                       cwd=ROOT, check=True, capture_output=True)
        meas = read_measurements(csv, robot)
        data = Path(tmp) / "records.npz"
        np.savez(data, schemes=meas.schemes, readings=meas.readings)
        print(f"\nScaling: the {len(meas.schemes)} plant records (mrpgen simulate --points grid "
              f"--dx 1e-4 --seed 0) replicated to each size; one fresh process per run")
        print(f"  {'engine':6s} {'records':>8s} {'time [s]':>9s} {'us/record':>10s} "
              f"{'t ratio':>8s} {'n ratio':>8s} {'peak RSS':>9s} {'growth':>8s}  status")
        results = {}
        for engine in ("c", "python"):
            base = None
            for n in sizes:
                # the child's own timing and maxrss (wait4 would add the interpreter start)
                out, _ = spawn([sys.executable, __file__, "--child", engine, str(n), str(data)])
                r = json.loads(out)
                results[engine, n] = r
                base = base or (n, r["time"])
                print(f"  {engine:6s} {n:8d} {r['time']:9.3f} {r['time'] / n * 1e6:10.1f} "
                      f"{r['time'] / base[1]:8.1f} {n / base[0]:8.1f} "
                      f"{r['rss_peak']:7.0f} MB {r['rss_peak'] - r['rss_before']:5.0f} MB  "
                      f"{r['status']} ({r['used']} used)")
        for n in sizes:
            dp = np.abs(np.array(results["c", n]["params"])
                        - np.array(results["python", n]["params"])).max()
            ratio = results["python", n]["time"] / results["c", n]["time"]
            print(f"  {n:8d} records: Python / C time {ratio:5.0f}x, max |estimate difference| "
                  f"{dp:.1e}")
        if cli:
            # the whole command on the 32 plant records: process start, imports, CSV, driver
            for engine in ("c", "python"):
                walls = []
                for _ in range(5):
                    t = time.perf_counter()
                    subprocess.run([sys.executable, "-m", "mrpgen.cli", "calibrate",
                                    "robots/4rpr.yaml", str(csv), "--engine", engine],
                                   capture_output=True, cwd=ROOT, check=True)
                    walls.append(time.perf_counter() - t)
                print(f"  mrpgen calibrate --engine {engine:6s} {len(meas.schemes)} records "
                      f"(process start included): median {statistics.median(walls):.2f} s of 5")
            big = Path(tmp) / "big.csv"
            lines = csv.read_text().splitlines()
            n = max(sizes)
            body = [lines[1 + i % (len(lines) - 1)] for i in range(n)]
            big.write_text("\n".join([lines[0], *body]) + "\n")
            for engine in ("c", "python"):
                t = time.perf_counter()
                res = subprocess.run([sys.executable, __file__, "--cli-child", "calibrate",
                                      "robots/4rpr.yaml", str(big), "--engine", engine],
                                     capture_output=True, text=True, cwd=ROOT)
                wall = time.perf_counter() - t
                rss = float(res.stderr.strip().splitlines()[-1].split()[1])
                print(f"  mrpgen calibrate --engine {engine:6s} {n} records (CSV read "
                      f"included): {wall:6.1f} s, peak RSS {rss:4.0f} MB, exit {res.returncode}")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", default="1000,10000,100000")
    ap.add_argument("--cli", action="store_true", help="also time `mrpgen calibrate` at the "
                    "largest size (CSV reading included)")
    ap.add_argument("--skip-small", action="store_true", help="only the scaling runs")
    ap.add_argument("--child", nargs=3, metavar=("ENGINE", "N", "DATA"), help=argparse.SUPPRESS)
    if sys.argv[1:2] == ["--cli-child"]:
        cli_child(sys.argv[2:])
        return
    args = ap.parse_args()
    if args.child:
        child(args.child[0], int(args.child[1]), args.child[2])
        return
    if not args.skip_small:
        small()
    scaling([int(v) for v in args.sizes.split(",")], args.cli)


if __name__ == "__main__":
    main()
