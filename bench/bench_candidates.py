"""The planner's planar candidates: design points over the grid, vectorised against scalar.

    python bench/bench_candidates.py [--grid 21] [--pairs 1] [--repeat 3] [robots/4rpr.yaml ...]

Per robot (its package in generated/ when shipped, else built into a temporary folder) and per
(scheme, watched actuator) pair, the median seconds of three ways to the same design points
over the planner's grid of the passive platform point (every acceptance test):

* vectorised: ``design.design_points`` (the phi scans and the clearance traces of all points
  at once, over the package's batch kernels), what `mrpgen plan` runs per pair;
* scalar: the same call on the package without its batch kernels (``design.without_batch``:
  every sample and every trace step through the scalar functions);
* one by one: ``design.design_point`` per point on that package, as the planner ran before
  the clearance traces were vectorised.

and the ratios against the vectorised one. It checks that the three give the same points,
poses, clearances and limits.
"""

from __future__ import annotations

import argparse
import os
import statistics
import sys
import tempfile
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from bench_calibration import median  # noqa: E402  (the same medians)

from mrpgen import description as Desc  # noqa: E402
from mrpgen.codegen.build import build  # noqa: E402
from mrpgen.experiments import design as D  # noqa: E402
from mrpgen.experiments import plan  # noqa: E402
from mrpgen.package import load_package  # noqa: E402

ROBOTS = ("robots/4rpr.yaml", "robots/4rrr.yaml", "robots/fivebar3.yaml")


def package(robot, path: Path) -> object:
    shipped = ROOT / "generated" / robot.name
    if shipped.is_dir():
        return load_package(shipped)
    tmp = Path(tempfile.mkdtemp())
    os.environ.setdefault("MRPGEN_CACHE", str(tmp / "cache"))
    build(str(path), tmp / "pkg")
    return load_package(tmp / "pkg")


def same(a, b) -> bool:
    if a.ok != b.ok:
        return False
    if not a.ok:
        return a.reason == b.reason
    return (np.array_equal(a.pose, b.pose) and a.clearance_limit == b.clearance_limit
            and abs(a.clearance - b.clearance) <= 1e-12 * b.clearance)


def pair_figures(robot, pkg, pts, s: int, k: int, dx: float, repeat: int):
    """((vectorised, scalar, one by one) median seconds, accepted points) of one pair's grid,
    or None when the three paths do not give the same design points."""
    def grid(p):
        return D.design_points(p, robot, s, pts, k=k, dx=dx)

    def one_by_one():
        scalar = D.without_batch(pkg)
        return [D.design_point(scalar, robot, s, P, k=k, dx=dx) for P in pts]

    t_fast, fast = median(lambda: grid(pkg), repeat)
    t_slow, slow = median(lambda: grid(D.without_batch(pkg)), repeat)
    t_one, one = median(one_by_one, repeat)
    if not all(same(x, y) and same(x, z) for x, y, z in zip(fast, slow, one)):
        return None
    return (t_fast, t_slow, t_one), sum(r.ok for r in fast)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("robots", nargs="*", default=list(ROBOTS), help="planar robot files")
    ap.add_argument("--grid", type=int, default=plan.GRID, help="grid points per axis")
    ap.add_argument("--pairs", type=int, default=1, help="(scheme, watched) pairs per robot")
    ap.add_argument("--repeat", type=int, default=3, help="runs per figure (median)")
    ap.add_argument("--dx", type=float, default=1e-4, help="encoder resolution designed for")
    a = ap.parse_args()
    print(f"design_points over a {a.grid} x {a.grid} grid, median of {a.repeat} runs")
    print(f"  {'robot':10s} {'pair':>8s} {'accepted':>8s} {'vectorised':>11s} {'scalar':>9s} "
          f"{'one by one':>11s} {'ratio s/v':>9s} {'ratio o/v':>9s}")
    ratios = []
    for path in a.robots:
        path = ROOT / path if not Path(path).is_absolute() else Path(path)
        robot = Desc.load(path)
        if robot.space != "planar" or robot.chains:
            print(f"  {robot.name}: not a planar robot without chain legs (spatial candidates "
                  "are designed one by one near home)")
            continue
        pkg = package(robot, path)
        pts = plan.planar_grid(robot, a.grid)
        for s, k in plan._pairs(pkg)[:a.pairs]:
            fig = pair_figures(robot, pkg, pts, s, k, a.dx, a.repeat)
            if fig is None:
                print(f"  {robot.name}: the paths differ at pair ({s}, {k})")
                return 1
            (t_fast, t_slow, t_one), accepted = fig
            ratios.append((t_slow / t_fast, t_one / t_fast))
            print(f"  {robot.name:10s} {f'({s}, {k})':>8s} {accepted:8d} {t_fast:10.2f}s "
                  f"{t_slow:8.2f}s {t_one:10.2f}s {t_slow / t_fast:9.2f} {t_one / t_fast:9.2f}")
    if ratios:
        print(f"median ratios over {len(ratios)} pairs: scalar / vectorised "
              f"{statistics.median(r[0] for r in ratios):.2f}, one by one / vectorised "
              f"{statistics.median(r[1] for r in ratios):.2f} (every path gives the same "
              "design points)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
