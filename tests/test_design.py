"""Experiment design (method §8): design points of the 4RPR paper experiment, point sets, and
the simulated data set, whose readings check the plant (Pinocchio) against the generated code."""

from __future__ import annotations

import dataclasses
import math
import types
from pathlib import Path

import numpy as np
import pytest

from mrpgen import description
from mrpgen.errors import MrpgenError
from mrpgen.experiments import design as D
from mrpgen.experiments.plant import Encoder, paper_plant_params
from mrpgen.package import load_package

ROOT = Path(__file__).resolve().parent.parent
LH = LV = 0.5
K = 0.15
A2, A3 = np.array([LH, 0.0]), np.array([LH, LV])
#: passive actuator of a paper scheme -> the base point of its leg
SCHEMES = {"theta2": A2, "theta3": A3}


@pytest.fixture(scope="module")
def robot():
    return description.load(ROOT / "robots" / "4rpr.yaml")


@pytest.fixture(scope="module")
def pkg():
    return load_package(ROOT / "generated" / "fourrpr")


def vertices(pose):
    """C, B, D of the 4RPR platform at pose (docs/method.md §7)."""
    c, phi = np.asarray(pose[:2]), pose[2]
    e = lambda a: np.array([math.cos(a), math.sin(a)])  # noqa: E731
    return c, c + K * e(phi), c + K * e(phi + math.pi / 3)


@pytest.fixture(scope="module")
def designs(robot, pkg):
    """passive -> kind -> design results of the default point sets."""
    return {pas: {kind: [D.design_point(pkg, robot, D.PAPER_SCHEMES[pas], P)
                         for P in D.paper_points(kind, pas)] for kind in ("grid", "circle")}
            for pas in SCHEMES}


@pytest.mark.parametrize("passive", list(SCHEMES))
@pytest.mark.parametrize("kind", ["grid", "circle"])
def test_default_sets_fully_accepted(designs, passive, kind):
    res = designs[passive][kind]
    assert len(res) == (16 if kind == "grid" else 20)
    assert all(r.ok for r in res), [r.reason for r in res if not r.ok]
    # the documented acceptance figures (module docstring, docs/experiment-design.md)
    assert min(r.driver_indicator for r in res) >= 0.51
    assert min(r.clearance for r in res) >= 19.5e-3
    assert all(r.clearance >= r.span(1e-3) + D.MARGIN for r in res)
    theta = np.array([r.theta for r in res])
    assert 0.16 <= theta.min() and theta.max() <= 0.47
    assert {r.kind for r in res} == {"min"}
    assert {r.clearance_limit for r in res} == {
        f"the reversal of the driver {'theta3' if passive == 'theta2' else 'theta2'}"}


@pytest.mark.parametrize("passive", list(SCHEMES))
def test_design_points_are_the_mrps(pkg, designs, passive):
    """Passive point at P, F = 0, pkg.mrp confirms from a perturbed guess, and the geometry of
    docs/method.md §7: the passive point lies on the segment from C to its base point."""
    for r in designs[passive]["grid"] + designs[passive]["circle"]:
        sc = pkg.SCHEMES[r.scheme]
        C, B, Dv = vertices(r.pose)
        point = B if passive == "theta2" else Dv
        np.testing.assert_allclose(point, r.P, rtol=0, atol=1e-12)
        assert abs(pkg.indicators(r.pose)[sc.indicators[0]]) < 1e-15
        res = pkg.mrp(r.scheme, r.theta, guess=r.pose + [0.01, -0.01, 0.05])
        assert res.ok
        np.testing.assert_allclose(res.x, r.pose, rtol=0, atol=1e-12)
        assert abs(res.theta[r.passive] - r.theta[r.passive]) < 1e-12
        u, v = point - C, SCHEMES[passive] - point
        assert abs(u[0] * v[1] - u[1] * v[0]) < 1e-14 and u @ v > 0  # closest-type MRP
        np.testing.assert_allclose(r.theta[[0, 3]], [np.linalg.norm(C),
                                                     np.linalg.norm(C - [0, LV])], atol=1e-15)
        assert r.locked == {0: r.theta[0], 3: r.theta[3]}


def test_clearance_matches_closed_form(robot, pkg, designs):
    """With legs 1, 4 locked C is fixed and the driver ranges over [rho - k, rho + k]: the
    grid designed point by point, and traced together (design_points, 2 x 16 rows)."""
    for passive, base in (("theta2", A3), ("theta3", A2)):
        together = D.design_points(pkg, robot, D.PAPER_SCHEMES[passive],
                                   D.paper_points("grid", passive))
        assert len(together) == 16 and all(r.ok for r in together)
        for r in designs[passive]["grid"] + together:
            rho = np.linalg.norm(r.pose[:2] - base)
            t = r.theta[r.driver]
            assert abs(r.clearance - min(t - (rho - K), rho + K - t)) < 1e-12


def test_curvature_matches_closed_form(designs):
    """kappa = d2 theta_passive / d theta_driver^2 at the MRP against the closed form: legs
    1, 4 locked fix C, the platform turns by phi about C, leg 2 reaches B = C + k e(phi), leg 3
    D = C + k e(phi + pi/3); theta(phi) = |P - A|, theta' = (P - A).P' / theta, theta'' =
    (|P'|^2 + (P - A).P'' - theta'^2) / theta, kappa = (t_i'' t_j' - t_i' t_j'') / t_j'^3."""
    e = lambda a: np.array([math.cos(a), math.sin(a)])  # noqa: E731

    def derivatives(c, phi, shift, base):
        P, d1, d2 = c + K * e(phi + shift), K * e(phi + shift + math.pi / 2), -K * e(phi + shift)
        t = np.linalg.norm(P - base)
        t1 = (P - base) @ d1 / t
        return t1, (d1 @ d1 + (P - base) @ d2 - t1**2) / t

    legs = {"theta2": (0.0, A2), "theta3": (math.pi / 3, A3)}
    for passive, other in (("theta2", "theta3"), ("theta3", "theta2")):
        for r in designs[passive]["grid"]:
            assert r.ok, r.reason
            c, phi = r.pose[:2], r.pose[2]
            ti1, ti2 = derivatives(c, phi, *legs[passive])
            tj1, tj2 = derivatives(c, phi, *legs[other])
            kappa = (ti2 * tj1 - ti1 * tj2) / tj1**3
            assert abs(ti1) < 1e-6 * abs(tj1)  # an MRP: the passive reading is stationary
            assert r.curvature == pytest.approx(kappa, rel=1e-5), (passive, r.curvature, kappa)


@pytest.mark.parametrize("P, words", [
    ((0.6, 0.25), "outside the base polygon"),           # beyond the right edge
    ((0.2, 0.2), "theta3"),                               # MRPs of 2 and 3 (nearly) coincide
    ((0.3, 0.2), "11.4 mm of travel to the reversal of the driver theta3"),
    ((0.0, 0.25), "outside the base polygon"),           # C = A1 + ...: on the left edge
])
def test_rejected_with_reason(robot, pkg, P, words):
    r = D.design_point(pkg, robot, D.PAPER_SCHEMES["theta2"], P)
    assert not r.ok and isinstance(r, D.Rejected) and r.stage == "design"
    assert words in r.reason and "theta2 at P" in r.reason


def test_driver_reversal_rejection_names_the_threshold(robot, pkg):
    r = D.design_point(pkg, robot, D.PAPER_SCHEMES["theta2"], (0.3, 0.05))
    assert not r.ok and "normalised indicator 0.0988 < 0.1" in r.reason
    # the same point passes a laxer threshold and is then rejected for its short travel
    r = D.design_point(pkg, robot, D.PAPER_SCHEMES["theta2"], (0.3, 0.05),
                       min_driver_indicator=0.05)
    assert not r.ok and "too close to a limit" in r.reason


def test_stroke_rejection(robot, pkg):
    narrow = types.SimpleNamespace(**{k: getattr(pkg, k) for k in dir(pkg)
                                      if not k.startswith("__")})
    narrow.STROKES = np.array([[0.02, 0.75], [0.02, 0.2], [0.02, 0.75], [0.02, 0.75]])
    r = D.design_point(narrow, robot, D.PAPER_SCHEMES["theta2"], (0.34, 0.19))
    assert not r.ok and "stroke: theta2 = " in r.reason and "[0.02, 0.2]" in r.reason


def test_point_sets(tmp_path):
    g = D.grid_points(4, (0.37, 0.16), 0.03)
    assert g.shape == (16, 2)
    np.testing.assert_allclose(sorted(set(np.round(g[:, 0], 12))), [0.34, 0.36, 0.38, 0.40])
    np.testing.assert_allclose(sorted(set(np.round(g[:, 1], 12))), [0.13, 0.15, 0.17, 0.19])
    c = D.circle_points(20, (0.37, 0.16), 0.04)
    assert c.shape == (20, 2)
    np.testing.assert_allclose(np.linalg.norm(c - [0.37, 0.16], axis=1), 0.04, atol=1e-15)
    mirror = g * [1, -1] + [0, LV]
    np.testing.assert_allclose(sorted(map(tuple, D.paper_points("grid", "theta3"))),
                               sorted(map(tuple, mirror)), atol=1e-15)
    path = tmp_path / "p.csv"
    path.write_text("x,y,label\n0.35,0.15,a\n\n0.36, 0.17 ,b\n")
    np.testing.assert_array_equal(D.read_points(path), [[0.35, 0.15], [0.36, 0.17]])


@pytest.mark.parametrize("text, message", [
    ("", "empty file"),
    ("a,b\n1,2\n", ":1: the header must name columns 'x' and 'y'"),
    ("x,y\n", "no points after the header"),
    ("x,y\n0.3,0.2\n0.3\n", ":3: 1 fields, the header has 2"),
    ("x,y\n0.3,abc\n", ":2: column y: x and y must be plain decimal numbers, got 'abc'"),
    ("x,y\n0.3,nan\n", ":2: column y: x and y must be finite, got 'nan'"),
])
def test_read_points_errors(tmp_path, text, message):
    path = tmp_path / "bad.csv"
    path.write_text(text)
    with pytest.raises(MrpgenError) as exc:
        D.read_points(path)
    assert message in str(exc.value) and "\n" not in str(exc.value)
    with pytest.raises(MrpgenError, match="cannot read points"):
        D.read_points(tmp_path / "missing.csv")


@pytest.mark.parametrize("passive", list(SCHEMES))
def test_simulated_exact_data_match_generated_mrp(robot, pkg, passive):
    """Plant (Pinocchio, true parameters) against the generated MRP locator at the true
    parameters: the passive reading agrees to 1e-9 (in fact to rounding)."""
    true = paper_plant_params(robot)
    points = D.paper_points("grid", passive)[[0, 5, 10, 15]]
    records, rejections = D.simulate_dataset(robot, pkg, true, points, D.PAPER_SCHEMES[passive],
                                             Encoder(dx=0.0))
    assert rejections == [] and len(records) == 4
    idx = D.scheme_index(pkg, D.PAPER_SCHEMES[passive])
    for rec, P in zip(records, points):
        dp = D.design_point(pkg, robot, idx, P)
        readings = [rec.readings[n] for n in pkg.ACTUATORS]
        np.testing.assert_allclose(readings[0:4:3], [dp.locked[0], dp.locked[3]], atol=1e-15)
        res = pkg.mrp(idx, readings, dp.pose, params=true)
        assert res.ok
        assert abs(res.theta[dp.passive] - rec.readings[passive]) < 1e-9
        # the plant's MRP is not the nominal one: the data carry the parameter error
        assert abs(rec.readings[passive] - dp.theta[dp.passive]) > 1e-4


def test_quantised_plateau_fits_the_sweep(robot, pkg):
    """dx = 1e-3: the widest plateaus of the default grid are inside the designed span."""
    true = paper_plant_params(robot)
    points = D.paper_points("grid", "theta2")
    records, rejections = D.simulate_dataset(robot, pkg, true, points,
                                             D.PAPER_SCHEMES["theta2"], Encoder(dx=1e-3))
    assert rejections == [] and len(records) == 16
    for rec in records:
        assert abs(rec.readings["theta2"] - rec.theta_true["theta2"]) <= 1e-3
        assert rec.plateau[1] - rec.plateau[0] > 5e-3


def test_failures_are_reported_not_dropped(robot, pkg):
    true = paper_plant_params(robot)
    points = [(0.6, 0.25), (0.34, 0.13)]
    records, rejections = D.simulate_dataset(robot, pkg, true, points,
                                             D.PAPER_SCHEMES["theta2"], Encoder(dx=1e-4),
                                             span=2e-4)  # too short for the plateau
    assert records == [] and [r.stage for r in rejections] == ["design", "plant"]
    assert "plant no_reversal" in rejections[1].reason


def test_snap_locked_gives_exact_locked_readings(robot, pkg):
    dx = 1e-3
    true = paper_plant_params(robot)
    points = D.paper_points("circle", "theta3")[:2]
    for snap in (False, True):
        records, rejections = D.simulate_dataset(
            robot, pkg, true, points, D.PAPER_SCHEMES["theta3"], Encoder(dx=dx),
            method="events", snap_locked=snap)
        assert rejections == [] and len(records) == 2
        for rec in records:
            for name in rec.locked:
                assert abs(rec.readings[name] / dx - round(rec.readings[name] / dx)) < 1e-9
                err = abs(rec.readings[name] - rec.theta_true[name])
                assert err < 1e-12 if snap else err > 1e-9


# ----------------------------------------------------------------------------- other robots
@pytest.fixture(scope="module")
def hexapod():
    return (description.load(ROOT / "robots" / "hexapod7.yaml"),
            load_package(ROOT / "generated" / "hexapod7"))


HEX_SCHEME = 24  # lock theta1+theta3+theta4+theta6+theta7, drive theta2, watch theta5


def test_spatial_design_point(hexapod):
    """Spatial frame platform: the passive platform point at P, F = 0, pkg.mrp confirms; a
    scheme whose driver is badly conditioned is a Rejected with its reason, not an exception."""
    robot, pkg = hexapod
    sc = pkg.SCHEMES[HEX_SCHEME]
    home = np.asarray(pkg.HOME)
    b = robot.platform_point(robot.legs[sc.passive[0]].platform)
    P = home[:3] + b
    dp = D.design_point(pkg, robot, HEX_SCHEME, P)
    assert dp.ok, dp.reason
    point = dp.pose[:3] + description.platform_rotation(robot, dp.pose) @ b
    np.testing.assert_allclose(point, P, rtol=0, atol=1e-12)
    assert abs(pkg.indicators(dp.pose)[sc.indicators[0]]) < 1e-15
    assert dp.driver_indicator >= D.MIN_DRIVER_INDICATOR and dp.clearance >= dp.span(1e-3)
    res = pkg.mrp(HEX_SCHEME, dp.theta, guess=dp.pose + 0.002)
    assert res.ok and np.abs(res.x - dp.pose).max() < 1e-9
    bad = D.design_point(pkg, robot, 3, P)
    assert not bad.ok and "normalised indicator" in bad.reason and "\n" not in bad.reason
    with pytest.raises(ValueError):
        D.design_point(pkg, robot, HEX_SCHEME, P[:2])


def test_spatial_simulated_dataset(hexapod, tmp_path):
    """The plant (Pinocchio) measures the designed MRPs of the spatial robot; each reading is
    within half a count of the reference MRP of the true plant."""
    from mrpgen.experiments.plant import perturbed_params
    from mrpgen.reference import calibration_ref
    from mrpgen.reference.pinocchio_ref import PinocchioReference

    robot, pkg = hexapod
    sc = pkg.SCHEMES[HEX_SCHEME]
    P = np.asarray(pkg.HOME)[:3] + robot.platform_point(robot.legs[sc.passive[0]].platform)
    true = perturbed_params(robot, 1e-4)
    dx = 1e-5
    pts = [P, P + [0.005, 0, 0], P + [0, 0.005, -0.005]]
    recs, rej = D.simulate_dataset(robot, pkg, true, pts, HEX_SCHEME, Encoder(dx=dx),
                                   method="events")
    assert len(recs) == 3 and not rej, [r.reason for r in rej]
    ref = PinocchioReference(robot, true)
    i = sc.passive[0]
    for rec in recs:
        theta = np.array([rec.theta_true[n] for n in robot.actuator_names])
        x, th = calibration_ref.mrp(ref, sc.locked, i, theta, rec.pose)
        assert abs(rec.readings[robot.actuator_names[i]] - th[i]) <= dx / 2 + 1e-12
    with pytest.raises(MrpgenError, match="rows \\(x, y, z\\)"):
        D.simulate_dataset(robot, pkg, true, [P[:2]], HEX_SCHEME)
    path = tmp_path / "pts.csv"
    path.write_text("x,y,z\n0.1,0.2,0.5\n")
    np.testing.assert_array_equal(D.read_points(path), [[0.1, 0.2, 0.5]])


@pytest.mark.skipif(not (ROOT / "generated" / "fivebar3" / "__init__.py").exists(),
                    reason="generated/fivebar3 not built (mrpgen build robots/fivebar3.yaml)")
def test_point_platform_design_point():
    """Point platform: the design pose is the zero of F nearest P, an MRP of the model; the plant
    measures it (revolute driver: the margin is elbow travel, in radians of the driver)."""
    from mrpgen.experiments.plant import perturbed_params

    robot = description.load(ROOT / "robots" / "fivebar3.yaml")
    pkg = load_package(ROOT / "generated" / "fivebar3")
    label = "lock theta1, drive theta2, watch theta3"
    idx = D.scheme_index(pkg, label)
    sc = pkg.SCHEMES[idx]
    dp = D.design_point(pkg, robot, idx, [0.15, 0.06])
    assert dp.ok, dp.reason
    assert abs(pkg.indicators(dp.pose)[sc.indicators[0]]) < 1e-14
    assert np.linalg.norm(dp.pose - [0.15, 0.06]) < 0.01
    assert dp.margin_scale == pytest.approx(1 / 0.2)  # crank of arm 2: 0.2 m
    far = D.design_point(pkg, robot, idx, [0.14, 0.05])
    assert not far.ok and "no pose near P" in far.reason
    recs, rej = D.simulate_dataset(robot, pkg, perturbed_params(robot),
                                   [[0.15, 0.06], [0.16, 0.07]], label, Encoder(dx=1e-4),
                                   method="events")
    assert len(recs) == 2 and not rej, [r.reason for r in rej]


@pytest.mark.parametrize("scheme, length, kinds", [
    (0, 4.0, {"the reversal", "the stroke"}),
    (11, 4.0, {"the reversal", "the stroke"}),
    (0, 0.12, {"the reversal", "the stroke", "the end"}),  # a short trace: some reach its end
])
def test_vectorised_design_points_match_the_scalar_path(robot, pkg, scheme, length, kinds):
    """design_points over a 7 x 7 grid (the phi scan and the clearance traces of all points
    vectorised over pkg.MODEL's batch kernels) gives, point by point, what the scalar
    functions give one point at a time: the same accepted points and poses, the same
    rejections, the same clearances and limits. The traces end at different steps and at
    different kinds of limit, so rows leave the batch at different times."""
    base = np.array([robot.base_point(n) for n in robot.base_points])
    axes = [np.linspace(lo + 0.02, hi - 0.02, 7) for lo, hi in zip(base.min(0), base.max(0))]
    grid = np.array(np.meshgrid(*axes, indexing="ij")).reshape(2, -1).T
    fast = D.design_points(pkg, robot, scheme, grid, dx=1e-4, max_length=length)
    slow = [D.design_point(D.without_batch(pkg), robot, scheme, P, dx=1e-4,
                           max_length=length)
            for P in grid]
    assert [r.ok for r in fast] == [r.ok for r in slow]
    limits = set()
    for a, b in zip(fast, slow):
        if not a.ok:
            assert a.reason == b.reason
            continue
        assert np.array_equal(a.pose, b.pose) and np.array_equal(a.theta, b.theta)
        assert a.clearance_limit == b.clearance_limit
        assert abs(a.clearance - b.clearance) <= 1e-12 * b.clearance
        limits.add(" ".join(a.clearance_limit.split(" ")[:2]))
    assert sum(r.ok for r in fast) >= 5
    assert "too close to a limit" in " ".join(r.reason for r in fast if not r.ok)
    assert limits == kinds


def test_indicator_scan_matches_the_scalar_kernel(robot, pkg):
    """The phi scan of design_point (all samples by pkg.MODEL.indicators_batch) against
    pkg.indicators at each pose C = P - R(phi) b, for the passive leg of every scheme (its
    platform point b at C, B or D); and the scan without the batch kernel."""
    p = np.asarray(pkg.NOMINAL, dtype=float)
    P = np.array([0.27, 0.21])
    phis = 0.3 + np.linspace(-math.pi, math.pi, 37)
    seen = set()
    for sc in pkg.SCHEMES:
        b = robot.platform_point(robot.legs[sc.passive[0]].platform, p)
        seen.add(tuple(np.round(b, 9)))
        ref = [pkg.indicators([P[0] - (math.cos(a) * b[0] - math.sin(a) * b[1]),
                               P[1] - (math.sin(a) * b[0] + math.cos(a) * b[1]), a],
                              p)[sc.indicators[0]] for a in phis]
        tol = 1e-14 * max(1.0, np.abs(ref).max())
        for fn in (pkg, D.without_batch(pkg)):
            vals = D._scan(fn, sc.indicators[0], P, b, p, phis)
            np.testing.assert_allclose(vals, ref, rtol=0, atol=tol)
    assert len(seen) == 3  # C, B and D


def test_found_again_through_the_c_library(hexapod):
    """The found-again test with the C-backed package (its pose fit the C library's) decides
    as with the Python runtime's pose fit: a design point near home is found again; its
    readings with a locked one moved by 1 mm (their MRP is another pose) are not."""
    robot, pkg = hexapod
    fast = D.fast_package(pkg)
    assert isinstance(fast, D._FastPackage)  # the shipped package's C library builds
    pairs = [(s, 0) for s in range(0, len(pkg.SCHEMES), 7)]
    dps, _ = D.designs_near_home(pkg, robot, pairs, len(pairs), seed=3, dx=1e-5)
    assert len(dps) >= 4
    for dp in dps:
        k = pkg.SCHEMES[dp.scheme].passive.index(dp.passive)
        assert D._found_again(fast, pkg, dp, k) and D._found_again(pkg, pkg, dp, k)
        theta = np.array(dp.theta)
        theta[pkg.SCHEMES[dp.scheme].locked[0]] += 1e-3
        moved = dataclasses.replace(dp, theta=theta)
        assert not D._found_again(fast, pkg, moved, k)
        assert not D._found_again(pkg, pkg, moved, k)
