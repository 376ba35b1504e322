"""Benchmark the general chain path against the distance path on the same machines.

    python bench/bench_chain.py [robots/4rpr.yaml robots/hexapod7.yaml robots/3rps4.yaml]

Each robot is built twice: as shipped (distance legs: joints eliminated, indicators expanded
symbolically on shared minors) and rewritten with chain legs (tests/chains/convert.py: every
joint coordinate kept, indicators det[E_S; Phi_z] evaluated numerically by the runtime). Prints
per path: build time, generated ops and lines, configuration size, C ns/call (native loop,
bench/harness_bench.c at -O2, median of 15 runs) of residual+Jacobian, all indicators, one
indicator with its full gradient, all indicators plus one gradient, and the median C time of
one MRP solve from Python (mrp_many over a batch of design points, per item), and the Python
runtime's pose fit and MRP solve per record (fit_pose_many and mrp_many: vectorised, and their
scalar paths in the same run), with the ratio chain / distance.
"""

from __future__ import annotations

import argparse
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
sys.path.insert(0, str(ROOT / "tests"))
sys.path.insert(0, str(ROOT / "bench"))

from chains.convert import as_chains  # noqa: E402

from bench import QUANTITIES, c_times, generated_lines  # noqa: E402
from mrpgen import description as D  # noqa: E402
from mrpgen.codegen.build import build  # noqa: E402
from mrpgen.experiments import design  # noqa: E402
from mrpgen.package import load_package  # noqa: E402


def mrp_time(pkg, dps, guesses) -> float:
    """Median us per MRP solve through mrp_many (one C call for the batch)."""
    lib = pkg.c_library()
    s = np.array([dp.scheme for dp in dps])
    k = np.array([pkg.SCHEMES[dp.scheme].passive.index(dp.passive) for dp in dps])
    th = np.array([dp.theta for dp in dps])
    g = np.array(guesses)
    res = lib.mrp_many(s, th, g, k=k)
    assert np.all(res.status == 0), res.status
    t = statistics.median(timeit.repeat(lambda: lib.mrp_many(s, th, g, k=k), number=5,
                                        repeat=7)) / 5
    return t / len(dps) * 1e6


def fit_time(pkg, thetas, batch: bool) -> float:
    """Median ms per record of the Python runtime's pose fit (fit_pose_many over the records;
    batch=False: its scalar path, one record at a time, as before chain robots had the
    vectorised one)."""
    rt = import_module(pkg.__name__ + ".mrp_runtime")
    X, st = rt.fit_pose_many(pkg.MODEL, thetas, batch=batch)
    assert np.all(st == 0), st
    t = statistics.median(timeit.repeat(lambda: rt.fit_pose_many(pkg.MODEL, thetas, batch=batch),
                                        number=1, repeat=3))
    return t / len(thetas) * 1e3


def mrp_python_time(pkg, dps, guesses, batch: bool) -> float:
    """Median ms per record of the Python runtime's MRP solve (mrp_many over the design points;
    batch=False: its scalar path, one record at a time, as before chain robots had a batch
    indicator gradient)."""
    rt = import_module(pkg.__name__ + ".mrp_runtime")
    s = [dp.scheme for dp in dps]
    k = [pkg.SCHEMES[dp.scheme].passive.index(dp.passive) for dp in dps]
    th = np.array([dp.theta for dp in dps])
    g = np.array(guesses)
    res = rt.mrp_many(pkg.MODEL, s, k, th, guesses=g, batch=batch)
    assert np.all(res.status == 0), res.status
    t = statistics.median(timeit.repeat(lambda: rt.mrp_many(pkg.MODEL, s, k, th, guesses=g,
                                                            batch=batch), number=1, repeat=3))
    return t / len(dps) * 1e3


def one(robot_file: str) -> None:
    tmp = Path(tempfile.mkdtemp())
    os.environ["MRPGEN_CACHE"] = str(tmp / "cache")
    robot = D.load(robot_file)
    chain_file = as_chains(Path(robot_file), tmp / "chain.yaml", robot.name + "chain")
    rows = {}
    pkgs = {}
    for path, src in (("distance", robot_file), ("chain", chain_file)):
        res = build(src, tmp / path)
        pkgs[path] = load_package(tmp / path)
        c = c_times(tmp / path, res.robot.name)
        lines_c, lines_py = generated_lines(tmp / path)
        rows[path] = (sum(res.timings.values()), res.ops, lines_c, lines_py,
                      len(res.robot.pose_names), c)
    dist, chain = pkgs["distance"], pkgs["chain"]
    pairs = [(s, k) for s in range(len(dist.SCHEMES)) for k in range(len(dist.SCHEMES[s].passive))]
    dps, _ = design.designs_near_home(dist, robot, pairs, 8, seed=0)
    guesses = {"distance": [dp.pose for dp in dps],
               "chain": [chain.c_library().fit_pose(dp.theta)[0] for dp in dps]}
    t_mrp = {path: mrp_time(pkgs[path], dps, guesses[path]) for path in pkgs}
    t_mrp_py = {(path, b): mrp_python_time(pkgs[path], dps, guesses[path], b) for path in pkgs
                for b in (True, False)}
    th = np.array([dp.theta for dp in dps])
    t_fit = {(path, b): fit_time(pkgs[path], th, b) for path in pkgs for b in (True, False)}
    print(f"\n{robot.name}: m={robot.m} dof={robot.dof} params={len(robot.parameters)} "
          f"subsets={len(dist.SUBSETS)}")
    print(f"  {'':26s} {'distance':>10s} {'chain':>10s} {'chain/dist':>10s}")
    for i, label in enumerate(("build s", "ops", "lines C", "lines Python",
                               "configuration size")):
        a, b = rows["distance"][i], rows["chain"][i]
        print(f"  {label:26s} {a:10.4g} {b:10.4g} {b / a:10.2f}")
    for q in QUANTITIES:
        a, b = rows["distance"][5][q], rows["chain"][5][q]
        print(f"  {q + ' C ns':26s} {a:10.1f} {b:10.1f} {b / a:10.2f}")
    a, b = t_mrp["distance"], t_mrp["chain"]
    print(f"  {'one MRP solve C us':26s} {a:10.2f} {b:10.2f} {b / a:10.2f}  ({len(dps)} design "
          "points, mrp_many)")
    for t, label in ((t_fit, "pose fit Python ms"), (t_mrp_py, "MRP solve Python ms")):
        for b, row in ((True, label), (False, "  scalar path ms")):
            a, c = t["distance", b], t["chain", b]
            print(f"  {row:26s} {a:10.3g} {c:10.3g} {c / a:10.2f}")
        print(f"  {'  scalar / vectorised':26s} {t['distance', False] / t['distance', True]:10.2f} "
              f"{t['chain', False] / t['chain', True]:10.2f}")


def main(argv: list[str]) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("robots", nargs="*", default=["robots/4rpr.yaml", "robots/hexapod7.yaml",
                                                  "robots/3rps4.yaml"],
                    help="robot files with distance legs (default: 4RPR, hexapod7, 3rps4)")
    for f in ap.parse_args(argv).robots:
        one(f)


if __name__ == "__main__":
    main(sys.argv[1:])
