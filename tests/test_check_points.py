"""Check points for held-out validation (`mrpgen simulate --points check`,
`design.check_designs`) and the spatial planner's candidate count (`plan.spatial_per_pair`).

A held-out record's prediction error is its own readings' noise carried through the model MRP
plus the calibrated model's error. Check points are the designs whose predicted passive reading
is least sensitive to that noise: v = 1 + sum_l (d theta0_i / d theta_l)^2. Here v is
recomputed by central differences of the generated `mrp` (the whole MRP solve re-run with one
locked reading moved), not by the implicit differentiation `reading_noise` uses."""

from __future__ import annotations

import csv
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from mrpgen import description
from mrpgen.experiments import design as D
from mrpgen.experiments import plan as PL
from mrpgen.experiments import simulate
from mrpgen.package import load_package

ROOT = Path(__file__).resolve().parents[1]
DX = 1e-5


@pytest.fixture(scope="module")
def threerps4():
    robot = description.load(ROOT / "robots" / "3rps4.yaml")
    pkg = load_package(ROOT / "generated" / "threerps4")
    return robot, pkg, simulate.pairs(robot, pkg, None, None)


def fd_noise(pkg, dp, h: float = 1e-6) -> float:
    """v of a design point by central differences of the full MRP solve."""
    sc = pkg.SCHEMES[dp.scheme]
    k = sc.passive.index(dp.passive)
    p = np.asarray(pkg.NOMINAL, dtype=float)
    grad = []
    for q in sc.locked:
        ends = []
        for sgn in (1.0, -1.0):
            th = np.array(dp.theta, dtype=float)
            th[q] += sgn * h
            res = pkg.mrp(dp.scheme, th, dp.pose, p, k)
            assert res.status == pkg.OK
            ends.append(res.theta[dp.passive])
        grad.append((ends[0] - ends[1]) / (2 * h))
    return 1.0 + float(np.sum(np.square(grad)))


def test_check_points_are_the_quietest_of_their_pool(threerps4):
    robot, pkg, todo = threerps4
    n = 8
    pool, _ = D.designs_near_home(pkg, robot, todo, D.CHECK_POOL * n, 1, dx=DX,
                                  stream=D.CHECK_STREAM)
    assert len(pool) == D.CHECK_POOL * n
    v_fd = np.array([fd_noise(pkg, dp) for dp in pool])
    np.testing.assert_allclose(D.reading_noise(pkg, pool), v_fd, rtol=1e-5)
    check, _ = D.check_designs(pkg, robot, todo, n, 1, dx=DX)
    chosen = [j for j, dp in enumerate(pool) if any(np.array_equal(dp.pose, c.pose)
                                                   for c in check)]
    assert len(check) == n and len(chosen) == n
    order = np.sort(v_fd)
    assert np.all(v_fd[chosen] <= order[n - 1] * (1 + 1e-6))  # the n quietest
    # quieter than the plain near-home designs of that seed, and none of them: own stream
    near, _ = D.designs_near_home(pkg, robot, todo, n, 1, dx=DX)
    v_near = np.array([fd_noise(pkg, dp) for dp in near])
    assert v_fd[chosen].mean() < 0.7 * v_near.mean()
    assert not any(np.abs(c.pose - dp.pose).max() < 1e-9 for c in check for dp in near)


def test_simulate_points_check(tmp_path):
    """`mrpgen simulate --points check` measures the check points; the same command gives the
    same file."""
    out = []
    for k in range(2):
        path = tmp_path / f"c{k}.csv"
        res = subprocess.run([sys.executable, "-m", "mrpgen.cli", "simulate",
                              "robots/3rps4.yaml", "--points", "check", "--mrps", "4", "--dx",
                              str(DX), "--method", "events", "--seed", "1", "-o", str(path)],
                             cwd=ROOT, capture_output=True, text=True, timeout=600)
        assert res.returncode == 0, res.stderr
        out.append(path.read_text())
    assert out[0] == out[1] and len(out[0].splitlines()) == 5
    # the records are those of design.check_designs (the exact plant's locked readings at the
    # check points' designs), not of the plain near-home designs
    robot = description.load(ROOT / "robots" / "3rps4.yaml")
    pkg = load_package(ROOT / "generated" / "threerps4")
    check, _ = D.check_designs(pkg, robot, simulate.pairs(robot, pkg, None, None), 4, 1,
                               dx=DX)
    names = list(robot.actuator_names)
    got = [{n: float(r[n]) for n in r["locked"].split("+")}
           for r in csv.DictReader(out[0].splitlines())]
    want = [{names[q]: v for q, v in dp.locked.items()} for dp in check]
    assert len(got) == len(want)
    for g, w in zip(got, want):  # quantised readings of the same locked values
        assert g.keys() == w.keys() and max(abs(g[n] - w[n]) for n in g) <= DX


def test_spatial_candidates_per_mrp(threerps4):
    """At least SPATIAL_CANDIDATES_PER_MRP spatial candidates per planned MRP: 3rps4 has 12
    (scheme, watched) pairs, so 40 MRPs ask for ceil(5 * 40 / 12) = 17 per pair; few MRPs
    keep PER_PAIR."""
    _, pkg, _ = threerps4
    pairs = sum(len(sc.passive) for sc in pkg.SCHEMES)
    assert pairs == 12
    assert PL.spatial_per_pair(pkg, 40) == 17
    assert PL.spatial_per_pair(pkg, 10) == PL.PER_PAIR
    hx = load_package(ROOT / "generated" / "hexapod7")
    assert PL.spatial_per_pair(hx, 90) == 11  # 42 pairs


def test_candidate_pairs_are_bounded_for_many_legs():
    """A spatial plan designs at most SPATIAL_MAX_CANDIDATES candidates: a 10-leg robot (lock
    5, drive 1, watch 4: 1260 schemes, 5040 pairs) gets that many, round robin over every pair
    in a seeded order; robots within the bound keep every pair in scheme order."""
    from itertools import combinations
    from types import SimpleNamespace

    legs = range(10)
    schemes = [SimpleNamespace(locked=lk, driver=d, passive=[q for q in legs
                                                           if q not in lk and q != d])
               for lk in combinations(legs, 5) for d in legs if d not in lk]
    pkg = SimpleNamespace(SCHEMES=schemes)
    pairs, n = PL.candidate_pairs(pkg, PL.PER_PAIR, seed=0)
    assert len(schemes) == 1260 and len(pairs) == 5040 == len(set(pairs))
    assert n == PL.SPATIAL_MAX_CANDIDATES < PL.PER_PAIR * 5040
    assert pairs != PL._pairs(pkg)  # shuffled: the first 2500 are not the first schemes'
    assert len({s for s, _ in pairs[:n]}) > 1000  # of 1260 schemes, nearly every one
    assert PL.candidate_pairs(pkg, PL.PER_PAIR, seed=0) == (pairs, n)  # seeded
    assert PL.candidate_pairs(pkg, PL.PER_PAIR, seed=1)[0] != pairs
    hx = load_package(ROOT / "generated" / "hexapod7")
    assert PL.candidate_pairs(hx, 11) == (PL._pairs(hx), 462)  # within the bound: unchanged


def mrpgen(*args):
    return subprocess.run([sys.executable, "-m", "mrpgen.cli", *map(str, args)], cwd=ROOT,
                          capture_output=True, text=True, timeout=600)


def test_plan_check_points_and_simulate_them(threerps4, tmp_path):
    """`mrpgen plan --check N` writes the check points of the plan's seed next to its MRPs
    (none of them planned); `simulate --design plan.json --check` measures them, and on exact
    encoders every record is predicted at the plant's parameters to rounding; `--check`
    without `--design` is a one-line error."""
    import json

    from mrpgen import calibrate
    from mrpgen.data import read_measurements

    robot, pkg, _ = threerps4
    plan = tmp_path / "plan.json"
    res = mrpgen("plan", "robots/3rps4.yaml", "--mrps", 10, "--no-refine", "--dx", DX,
                 "--check", 5, "-o", plan)
    assert res.returncode == 0, res.stderr
    assert "check points: 5" in res.stdout
    doc = json.loads(plan.read_text())
    assert doc["candidates_per_pair"] == PL.spatial_per_pair(pkg, 10) == PL.PER_PAIR
    pairs = [(s, k) for s, sc in enumerate(pkg.SCHEMES) for k in range(len(sc.passive))]
    want, _ = D.check_designs(pkg, robot, pairs, 5, 0, dx=DX)
    assert [c["guess"] for c in doc["check"]] == [list(map(float, dp.pose)) for dp in want]
    planned = np.array([p["guess"] for p in doc["points"]])
    assert all(np.abs(planned - c["guess"]).max(axis=1).min() > 1e-6 for c in doc["check"])
    data = tmp_path / "check.csv"
    res = mrpgen("simulate", "robots/3rps4.yaml", "--design", plan, "--check", "--method",
                 "events", "-o", data, "--json")
    assert res.returncode == 0, res.stderr
    out = json.loads(res.stdout)
    assert out["points"] == "check"
    true = out["plant_parameters"]
    p = np.array([true[n] for n in robot.parameter_names])
    pred = calibrate.predict(robot, pkg, read_measurements(str(data), robot), p)
    assert len(pred["records"]) >= 4 and pred["max"] < 1e-9
    nominal = calibrate.predict(robot, pkg, read_measurements(str(data), robot),
                                np.asarray(pkg.NOMINAL, dtype=float))
    assert nominal["max"] > 1e-5  # the plant is not the nominal robot: the check can fail
    res = mrpgen("simulate", "robots/3rps4.yaml", "--check", "-o", tmp_path / "x.csv")
    assert res.returncode != 0 and len(res.stderr.strip().splitlines()) == 1
    assert "--design" in res.stderr


def test_planar_plan_has_no_spatial_candidate_count(tmp_path):
    """Planar robots take their candidates from a grid: no candidates_per_pair in the plan."""
    import json

    plan = tmp_path / "p.json"
    res = mrpgen("plan", "robots/4rpr.yaml", "--mrps", 5, "--grid", 3, "--no-refine", "-o",
                 plan)
    assert res.returncode == 0, res.stderr
    assert "candidates_per_pair" not in json.loads(plan.read_text())
