"""Where the Python runtime's vectorised path starts to pay: batch against loop per row count.

    python bench/bench_batch_rows.py [robots/4rpr.yaml robots/hexapod7.yaml]

Per robot (built into a temporary folder), on design points near home: the median ms per record
of mrp_many and of fit_pose_many with batch=True (numpy lockstep) and batch=False (the scalar
loop), for 1 to 128 records, and the ratio loop / batch (above 1: the batch is faster). The
pose fit runs records x starts rows (54 starts for spatial robots, 6 for planar ones with an
angle). `mrp_runtime.BATCH_MIN_ROWS` (the rows from which batch=None vectorises) is set from
these crossovers. Both paths give the same bits; the figures are speed only.
"""

from __future__ import annotations

import argparse
import functools
import os
import statistics
import sys
import tempfile
import timeit
from importlib import import_module
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from mrpgen import description as D  # noqa: E402
from mrpgen.codegen.build import build  # noqa: E402
from mrpgen.experiments import design  # noqa: E402
from mrpgen.package import load_package  # noqa: E402

COUNTS = (1, 2, 4, 8, 16, 32, 64, 128)


def per_record_ms(fn, rows: int) -> float:
    """Median ms per record of fn() over 5 repeats."""
    fn()
    return statistics.median(timeit.repeat(fn, number=1, repeat=5)) / rows * 1e3


def one(robot_file: str) -> None:
    tmp = Path(tempfile.mkdtemp())
    os.environ["MRPGEN_CACHE"] = str(tmp / "cache")
    robot = D.load(robot_file)
    build(robot_file, tmp / "pkg")
    pkg = load_package(tmp / "pkg")
    rt = import_module(pkg.__name__ + ".mrp_runtime")
    pairs = [(s, k) for s in range(len(pkg.SCHEMES)) for k in range(len(pkg.SCHEMES[s].passive))]
    dps, _ = design.designs_near_home(pkg, robot, pairs, max(COUNTS), seed=0)
    starts = rt._n_starts(rt._dims(pkg.MODEL))[0]
    print(f"\n{robot.name}: {len(dps)} design points, pose fit {starts} start(s) per record; "
          f"BATCH_MIN_ROWS = {rt.BATCH_MIN_ROWS}")
    print(f"  {'records':>7s} {'mrp batch':>10s} {'mrp loop':>10s} {'loop/batch':>10s} "
          f"{'fit batch':>10s} {'fit loop':>10s} {'loop/batch':>10s}  (ms per record)")
    for n in COUNTS:
        sel = [dps[i % len(dps)] for i in range(n)]
        s = [dp.scheme for dp in sel]
        k = [pkg.SCHEMES[dp.scheme].passive.index(dp.passive) for dp in sel]
        th = np.array([dp.theta for dp in sel])
        g = np.array([dp.pose for dp in sel])
        m, f = {}, {}
        for b in (True, False):
            m[b] = per_record_ms(functools.partial(rt.mrp_many, pkg.MODEL, s, k, th, guesses=g,
                                                   batch=b), n)
            f[b] = per_record_ms(functools.partial(rt.fit_pose_many, pkg.MODEL, th, batch=b), n)
        print(f"  {n:7d} {m[True]:10.3f} {m[False]:10.3f} {m[False] / m[True]:10.2f} "
              f"{f[True]:10.3f} {f[False]:10.3f} {f[False] / f[True]:10.2f}")


def main(argv: list[str]) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("robots", nargs="*", default=["robots/4rpr.yaml", "robots/hexapod7.yaml"],
                    help="robot files (default: the 4RPR and hexapod7)")
    for f in ap.parse_args(argv).robots:
        one(f)


if __name__ == "__main__":
    main(sys.argv[1:])
