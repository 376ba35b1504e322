"""Crank (R-R-R, R-U-S) and slider (P-R-R, P-U-S) legs and point platforms: the generated code
against the description's numeric distance equations (numpy, no sympy), finite differences and
closed forms derived by hand here (cosine law, circle intersection), in Python and in C.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from mrpgen import description as D
from mrpgen.codegen.build import build
from mrpgen.package import c_library, load_package

ROOT = Path(__file__).resolve().parents[1]
ROBOTS = {
    "4rrr": ROOT / "robots" / "4rrr.yaml",
    "fivebar3": ROOT / "robots" / "fivebar3.yaml",
    "rus4point": ROOT / "tests" / "data" / "rus4point.yaml",
    "pus4point": ROOT / "tests" / "data" / "pus4point.yaml",
    "prr3point": ROOT / "tests" / "data" / "prr3point.yaml",
    # spatial frames on crank legs: their build once stopped in the architecture check (a
    # crank out of reach near home) and, for rus7, on a name shared by a crank's vector and
    # its twist row (a cyclic program)
    "rus7": ROOT / "tests" / "data" / "rus7.yaml",
    "mixed4": ROOT / "tests" / "data" / "mixed4.yaml",
}
H = 1e-6
#: robots whose 1-DOF curves from home (0.9 of arc length) pass an MRP on some scheme (the
#: slider test robots' passive legs leave their reach before reversing)
WITH_MRPS_NEAR_HOME = {"fourrrr", "fivebar3", "rus4point"}


@pytest.fixture(scope="module", params=sorted(ROBOTS))
def built(request, tmp_path_factory):
    robot = D.load(ROBOTS[request.param])
    out = tmp_path_factory.mktemp(request.param)
    build(ROBOTS[request.param], out)
    pkg = load_package(out)
    return robot, {"python": pkg, "c": c_library(pkg)}, pkg


def closure(robot, x, theta, params=None):
    """g_k = -branch_k (|B_k - E_k|^2 - d_k^2), from the description's numpy helpers."""
    branch = np.array([leg.branch for leg in robot.legs])
    return -branch * D.distance_residuals(robot, x, theta, params)


def fd(f, v, h=H):
    v = np.asarray(v, dtype=float)
    return np.array([(f(v + h * e) - f(v - h * e)) / (2 * h) for e in np.eye(len(v))]).T


def samples(robot, pkg, n=12, seed=0):
    rng = np.random.default_rng(seed)
    x0 = np.array(robot.home_pose)
    span = np.array([0.02] * robot.dim + [0.1] * (len(x0) - robot.dim))
    out = []
    while len(out) < n:
        x = x0 + span * rng.uniform(-1, 1, len(x0))
        t = pkg.ik(x)
        if np.all(np.isfinite(t)):
            out.append((x, t))
    return out


def test_home_closes_and_ik_gives_the_home_readings(built):
    robot, engines, _ = built
    x0, t0 = np.array(robot.home_pose), np.array(robot.home_theta)
    for name, eng in engines.items():
        assert np.abs(eng.closure(x0, t0)).max() < 1e-13, name
        assert np.abs(eng.ik(x0) - t0).max() < 1e-12, name


def test_jacobians_match_finite_differences_of_the_distance_equations(built):
    robot, engines, pkg = built
    p0 = robot.nominal_vector()
    m, n = robot.m, len(robot.pose_names)
    for x, t in samples(robot, pkg):
        jx = fd(lambda v, t=t: closure(robot, v, t), x)
        jt = fd(lambda v, x=x: closure(robot, x, v), t)
        jp = fd(lambda v, x=x, t=t: closure(robot, x, t, v), p0)
        for name, eng in engines.items():
            assert np.abs(eng.closure(x, t) - closure(robot, x, t)).max() < 1e-13, name
            assert np.abs(np.reshape(eng.jacobian_pose(x, t), (m, n)) - jx).max() < 1e-8, name
            got_t = np.reshape(eng.jacobian_theta(x, t), (m, m))
            assert np.abs(got_t - jt).max() < 1e-8, name
            assert np.all(np.diag(got_t) < 0), "oriented: dg/dtheta < 0 on the home branch"
            assert np.abs(np.reshape(eng.jacobian_params(x, t), (m, -1)) - jp).max() < 1e-8, name


def twist_factor(robot, x) -> float:
    """det(d omega / d angles), omega the platform's angular velocity in the base frame (by
    differences of the description's rotation): a spatial frame's indicators are determinants
    of rows in twist coordinates (v, omega), det of the rows of dg/dx divided by this; 1 for
    other platforms."""
    if robot.space != "spatial" or robot.platform_type != "frame":
        return 1.0
    R = D.platform_rotation(robot, x)
    cols = []
    for j in range(robot.dim, len(x)):
        e = H * np.eye(len(x))[j]
        W = (D.platform_rotation(robot, x + e) - D.platform_rotation(robot, x - e)) / (2 * H)
        W = W @ R.T
        cols.append([W[2, 1], W[0, 2], W[1, 0]])
    return float(np.linalg.det(np.array(cols).T))


def test_indicators_are_determinants_and_gradients_match_finite_differences(built):
    robot, engines, pkg = built
    p0 = robot.nominal_vector()
    for x, t in samples(robot, pkg, n=6, seed=1):
        rows = fd(lambda v, t=t: closure(robot, v, t), x)  # at the readings the pose implies
        for name, eng in engines.items():
            F = eng.indicators(x)
            for si, s in enumerate(pkg.SUBSETS):
                ref = np.linalg.det(rows[list(s)]) / twist_factor(robot, x)
                assert abs(F[si] - ref) < 1e-8 * max(1.0, abs(ref)), (name, si)
                Fs, dx, dp = eng.indicator_gradient(si, x)
                assert abs(Fs - F[si]) < 1e-14
                gx = fd(lambda v, e=eng, i=si: e.indicators(v)[i], x)
                gp = fd(lambda v, e=eng, i=si, x=x: e.indicators(x, v)[i], p0)
                assert np.abs(dx - gx).max() < 1e-7, (name, si)
                assert np.abs(dp - gp).max() < 1e-7, (name, si)


def test_planar_crank_ik_is_the_cosine_law(tmp_path):
    """4RRR: theta_k = angle(B - A) + s acos((|w|^2 + a^2 - d^2) / (2 a |w|)), s the elbow."""
    robot = D.load(ROBOTS["4rrr"])
    pkg = load_package(build(ROBOTS["4rrr"], tmp_path / "p", compile=False).out_dir)
    rng = np.random.default_rng(3)
    for _ in range(20):
        x = np.array(robot.home_pose) + rng.uniform(-1, 1, 3) * [0.03, 0.03, 0.15]
        ends = D.leg_ends(robot, x)
        got = pkg.ik(x)
        for k, leg in enumerate(robot.legs):
            a_pt = robot.base_point(leg.base)
            w = ends[k] - a_pt
            a, d = 0.3, 0.3
            off = D.ex.evaluate(leg.offset, robot.nominal())
            angle = math.atan2(w[1], w[0]) + leg.branch * math.acos(
                (w @ w + a * a - d * d) / (2 * a * math.hypot(*w)))
            want = angle - off
            diff = (got[k] - want + math.pi) % (2 * math.pi) - math.pi
            assert abs(diff) < 1e-12, k
            assert abs(got[k] - leg.centre) <= math.pi


def test_fivebar_fk_is_a_circle_intersection(built):
    robot, engines, pkg = built
    if robot.name != "fivebar3":
        pytest.skip("five-bar only")
    rng = np.random.default_rng(4)
    for _ in range(10):
        x = np.array(robot.home_pose) + rng.uniform(-0.03, 0.03, 2)
        t = pkg.ik(x)
        e1 = D.anchor(robot, robot.legs[0], t[0])[0]
        e2 = D.anchor(robot, robot.legs[1], t[1])[0]
        # intersection of the circles |P - e1| = d1, |P - e2| = d2 on the side of x
        r1, r2 = robot.nominal()["d1"], robot.nominal()["d2"]
        dist = np.linalg.norm(e2 - e1)
        along = (r1**2 - r2**2 + dist**2) / (2 * dist)
        mid = e1 + along * (e2 - e1) / dist
        half = math.sqrt(r1**2 - along**2)
        normal = np.array([-(e2 - e1)[1], (e2 - e1)[0]]) / dist
        cands = [mid + half * normal, mid - half * normal]
        want = min(cands, key=lambda c: np.linalg.norm(c - x))
        for name, eng in engines.items():
            r = eng.fk(t, [0, 1], guess=robot.home_pose)
            assert r.status == 0, name
            assert np.abs(r.x - want).max() < 1e-12, name


def test_mrps_are_stationary_points_of_the_passive_reading(built):
    """At a located MRP the passive reading is stationary along the 1-DOF motion: its
    central-difference rate in the driver vanishes like h^2."""
    robot, engines, pkg = built
    found = 0
    t0 = np.array(robot.home_theta)
    for sc in range(len(pkg.SCHEMES)):
        curve = pkg.trace(sc, t0, n_steps=300, step=0.003)
        ind = curve.indicators[:, 0]
        change = np.where(np.sign(ind[1:]) != np.sign(ind[:-1]))[0]
        if not len(change):
            continue
        res = pkg.mrp(sc, t0, guess=curve.poses[change[0]])
        if not res.ok:
            continue
        found += 1
        c_res = engines["c"].mrp(sc, t0, guess=curve.poses[change[0]])
        assert c_res.status == 0 and np.abs(c_res.theta - res.theta).max() < 1e-10
        row = pkg.SCHEMES[sc]
        locked, driver, passive = list(row.locked), row.driver, row.passive[0]
        rates = []
        for h in (1e-4, 1e-5):
            moves = []
            for s in (-1, 1):
                th = res.theta.copy()
                th[driver] += s * h
                fk = pkg.fk(th, locked + [driver], guess=res.x)
                assert fk.status == 0
                moves.append(pkg.ik(fk.x)[passive] - res.theta[passive])
            rates.append((moves[1] - moves[0]) / (2 * h))
        # the central-difference rate of a reversal is O(h^2): 10x smaller h, ~100x smaller
        # rate (a point that is not a reversal keeps a constant rate)
        assert abs(rates[1]) <= 0.05 * abs(rates[0]) + 1e-8, (sc, rates)
    if robot.name in WITH_MRPS_NEAR_HOME:
        assert found >= 1, "no MRP located on any scheme"


def test_unreachable_pose_is_reported_not_a_number(built):
    robot, engines, _ = built
    far = np.array(robot.home_pose, dtype=float)
    far[0] += 10.0
    assert not np.any(np.isfinite(engines["python"].ik(far)[:1])) or not np.all(
        np.isfinite(engines["python"].ik(far)))
    with pytest.raises(Exception, match="ik"):
        engines["c"].ik(far)
