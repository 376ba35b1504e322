"""`mrpgen plan` on the 4RPR: a feasible plan that beats the paper grid and random designs by
its predicted sigma, readable by identify, runnable by `simulate --design`."""

from __future__ import annotations

import json

import numpy as np
import pytest
from conftest import ROOT

import generated.fourrpr as pkg
import generated.fourrpr.calibration as cal
from mrpgen import description
from mrpgen import identify as ident
from mrpgen.cli import main
from mrpgen.experiments import design as D
from mrpgen.experiments import fig4
from mrpgen.experiments import plan as PL

ROBOT = ROOT / "robots" / "4rpr.yaml"
DX = 1e-4


@pytest.fixture(scope="module")
def robot():
    return description.load(ROBOT)


@pytest.fixture(scope="module")
def planned(robot, tmp_path_factory):
    pytest.importorskip("casadi")
    out = PL.plan(robot, pkg, 32, dx=DX, grid=6, seed=0)
    path = tmp_path_factory.mktemp("plan") / "plan.json"
    PL.write(out, path)
    return out, path


def test_plan_is_feasible(robot, planned):
    out, path = planned
    assert out["format"] == PL.FORMAT and out["mrps"] == len(out["points"]) == 32
    lo, hi = pkg.STROKES.T
    labels = [s.label for s in pkg.SCHEMES]
    for pt in out["points"]:
        s = labels.index(pt["scheme"])
        sc = pkg.SCHEMES[s]
        theta = np.array([pt["expected"][n] for n in pkg.ACTUATORS])
        res = pkg.mrp(s, theta, pt["guess"], pkg.NOMINAL, 0)
        assert res.status == pkg.OK
        assert np.abs(res.theta - theta).max() < 1e-9  # the generated code finds it again
        x0, status = cal.fit_pose(theta)  # and so does the driver, from the readings alone
        again = pkg.mrp(s, theta, x0, pkg.NOMINAL, 0)
        assert status == pkg.OK and again.status == pkg.OK
        assert np.abs(again.x - res.x).max() < 1e-9
        assert np.all((res.theta >= lo + PL.STROKE_MARGIN) & (res.theta <= hi - PL.STROKE_MARGIN))
        assert pt["driver_indicator"] >= 0.1 and pt["driver"] == pkg.ACTUATORS[sc.driver]
        assert pt["driver_from"] < theta[sc.driver] < pt["driver_to"]
        assert 0 < pt["weight"] <= 1
    # distinct points
    keys = {(p["scheme"], round(p["guess"][0], 9), round(p["guess"][1], 9)) for p in
            out["points"]}
    assert len(keys) == 32


def test_predicted_sigma_beats_grid_and_random(robot, planned):
    out, _ = planned
    plan_p95 = out["predicted_mean_abs_error"]["p95"]
    grid = fig4.designs(robot, pkg, "grid")
    c = PL.from_design_points(pkg, grid)
    grid_p95 = PL.predicted_mean_abs(PL.covariance(c, range(32), DX, weighted=False))["p95"]
    assert plan_p95 < grid_p95 / 20  # ~0.3 dx against ~13 dx
    assert plan_p95 < 0.75 * out["random_designs_predicted_p95"]["median"]  # 1.6x here
    assert plan_p95 < out["random_designs_predicted_p95"]["min"]
    assert plan_p95 < 0.5 * DX


def test_identify_reads_the_plan_and_agrees(robot, planned):
    out, path = planned
    rec = ident.records_from_design(robot, pkg, path)
    assert len(rec.schemes) == 32 and not rec.excluded
    rec.weights = np.array([p["weight"] for p in out["points"]])
    res = ident.analyse(robot, pkg, rec, dx=DX)
    assert res["rank"] == 5
    for n, s in out["predicted_sigma"].items():
        assert res["sigma"][n] == pytest.approx(s, rel=1e-6)


def test_selection_criteria_and_exchange(robot):
    dps = fig4.all_scheme_designs(robot, pkg, per_scheme=3, dx=DX)
    c = PL.from_design_points(pkg, dps)
    A, scale = PL._rows(c)
    rng = np.random.default_rng(0)
    for kind in PL.CRITERIA:
        idx = PL.select(c, 12, kind)
        best = float(PL.criterion(A[idx].T @ A[idx], kind, scale))
        assert len(set(idx)) == 12
        for _ in range(20):  # no random design of the same size is better
            r = rng.choice(len(A), 12, replace=False)
            assert best <= float(PL.criterion(A[r].T @ A[r], kind, scale)) + 1e-12


def test_candidates_do_not_depend_on_the_process_pool(robot):
    """The planar grid shared out over two workers gives the serial candidates, in order."""
    one = PL.candidates(robot, pkg, dx=DX, grid=4, processes=1)
    two = PL.candidates(robot, pkg, dx=DX, grid=4, processes=2)
    assert len(one.J) > 20
    assert [(p.scheme, p.passive, tuple(p.P)) for p in one.points] == \
        [(p.scheme, p.passive, tuple(p.P)) for p in two.points]
    assert np.array_equal(one.J, two.J) and np.array_equal(one.v, two.v)
    assert [p.clearance for p in one.points] == [p.clearance for p in two.points]


def test_candidates_are_found_again_from_their_readings(robot):
    """A design point near the base edge (scheme 2, passive platform point (0.01, 0.466)):
    every acceptance test passes, but from its readings alone the driver's pose fit from home
    ends in another minimum (closure residual ~5e-3) and no model MRP is found, so calibration
    would exclude its record. It is neither a candidate nor a refined point; its neighbour at
    (0.02, 0.466) is both."""
    P_bad, P_good = np.array([0.01, 0.466]), np.array([0.02, 0.466])
    dps = [D.design_point(pkg, robot, 2, P, k=0, dx=DX) for P in (P_bad, P_good)]
    assert all(dp.ok and PL._inside(dp.theta, PL.inner_strokes(robot, pkg)) for dp in dps)
    x0, _ = cal.fit_pose(dps[0].theta)
    assert pkg.mrp(2, dps[0].theta, x0, pkg.NOMINAL, 0).status != pkg.OK
    PL._PAIR_JOB.update(pkg=pkg, robot=robot, points=[P_bad, P_good], dx=DX,
                        eta=D.MIN_DRIVER_INDICATOR, strokes=PL.inner_strokes(robot, pkg))
    try:
        kept = PL._pair_candidates((2, 0))
    finally:
        PL._PAIR_JOB.clear()
    assert len(kept) == 1 and np.abs(kept[0].pose - dps[1].pose).max() < 1e-12
    assert PL.redesign(robot, pkg, dps[0], 0, dps[0].pose, DX) is None
    again = PL.redesign(robot, pkg, dps[1], 0, dps[1].pose, DX)
    assert again is not None and np.abs(again.pose - dps[1].pose).max() < 1e-9


def test_simulate_design_runs_the_plan(planned, tmp_path, capsys):
    _, path = planned
    csv = tmp_path / "mrp.csv"
    assert main(["simulate", str(ROBOT), "--design", str(path), "--dx", "1e-4",
                 "--random-phase", "--method", "events", "-o", str(csv)]) == 0
    assert "32 MRP records" in capsys.readouterr().out
    assert main(["calibrate", str(ROBOT), str(csv), "--json"]) == 0
    res = json.loads(capsys.readouterr().out)
    true = [0.001, -0.001, 0.499, 0.499, 0.151]
    err = np.mean(np.abs(np.array(list(res["parameters"].values())) - true))
    assert err < 2 * DX


def test_plan_cli_bad_input(tmp_path, capsys):
    assert main(["plan", str(ROBOT), "--mrps", "100000", "--grid", "2", "--no-refine",
                 "-o", str(tmp_path / "p.json")]) == 2
    assert "feasible candidate" in capsys.readouterr().err


def test_base_set_holds_the_rigid_motions(tmp_path):
    """fourrpr20 (20 parameters): the candidates identify 14; the 6 held are the planar rigid
    motions of base and platform (3 + 3, closed form), and what is held is unidentifiable: a
    held column lies in the span of the base columns over every candidate."""
    from mrpgen.codegen.build import build
    from mrpgen.package import load_package

    f20 = ROOT / "tests" / "data" / "fourrpr20.yaml"
    build(f20, tmp_path / "fourrpr20")
    r20, p20 = description.load(f20), load_package(tmp_path / "fourrpr20")
    dps = fig4.all_scheme_designs(r20, p20, per_scheme=4, dx=DX)
    c = PL.from_design_points(p20, dps)
    base, held = PL.base_set(c)
    assert len(c.names) == 20 and len(base) == 14 and len(held) == 6
    A, _ = PL._rows(c)
    B = A[:, [c.names.index(q) for q in base]]
    for q in held:
        col = A[:, c.names.index(q)]
        fit = np.linalg.lstsq(B, col, rcond=None)[0]
        assert np.linalg.norm(B @ fit - col) < 1e-8 * np.linalg.norm(col)
    assert np.linalg.matrix_rank(B, tol=1e-9 * np.linalg.norm(B, 2)) == 14
    # the restricted candidates plan: a full-rank information matrix
    cb = PL.restrict(c, base)
    idx = PL.select(cb, 24, "A")
    assert np.linalg.matrix_rank(cb.J[idx]) == 14


@pytest.fixture(scope="module")
def hexapod7():
    """(robot, package, candidates with 2 per scheme and passive actuator) of hexapod7."""
    import generated.hexapod7 as hx
    rh = description.load(ROOT / "robots" / "hexapod7.yaml")
    return rh, hx, PL.spatial_candidates(rh, hx, dx=DX, per_pair=2)


def test_spatial_candidates_hexapod7(hexapod7):
    """hexapod7: spatial candidates are MRPs the generated code finds again from their readings,
    the plan holds exactly the 12 spatial rigid motions (6 + 6) and its predicted p95 beats
    random designs of the same size."""
    rh, hx, c = hexapod7
    assert len(c.J) >= 60
    lo, hi = hx.STROKES.T
    for dp, k in zip(c.points, c.rec.passive):
        res = hx.mrp(dp.scheme, dp.theta, dp.pose, hx.NOMINAL, int(k))
        assert res.status == hx.OK and np.abs(res.x - dp.pose).max() < 1e-9
        assert np.all((dp.theta >= lo) & (dp.theta <= hi))
    base, held = PL.base_set(c)
    assert len(held) == 12 and len(base) == len(c.names) - 12
    cb = PL.restrict(c, base)
    n = 50
    idx = PL.select(cb, n, "A")
    p95 = PL.predicted_mean_abs(PL.covariance(cb, idx, DX))["p95"]
    rng = np.random.default_rng(0)
    rand = [PL.predicted_mean_abs(PL.covariance(cb, rng.choice(len(cb.J), n, replace=False),
                                                DX))["p95"] for _ in range(10)]
    assert p95 < np.median(rand) / 2


def test_map_curves_are_the_locked_motions(robot, planned, tmp_path):
    """The map's 1-DOF curves: along each, the locked actuators keep their readings (the
    closed-form IK of the traced poses), and the curve passes through the MRP's point."""
    from mrpgen.experiments import report

    out, _ = planned
    for pt in out["points"][:6]:
        s = pt["scheme_index"]
        theta = np.array([pt["expected"][n] for n in pkg.ACTUATORS])
        c = pkg.trace(s, theta, pt["guess"], None, report.CURVE_STEP, 20, 1.0)
        lock = list(pkg.SCHEMES[s].locked)
        for x in c.poses:
            assert np.abs(pkg.ik(x, pkg.NOMINAL)[lock] - theta[lock]).max() < 1e-9
        pts = report.curve(robot, pkg, pt)
        assert np.min(np.linalg.norm(pts - np.array(pt["point"]), axis=1)) < 1e-9
    path = tmp_path / "map.png"
    report.plan_map(robot, pkg, out, path)
    assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and path.stat().st_size > 10_000


def test_refine_spatial_hexapod7(hexapod7):
    """casadi/IPOPT refinement of a spatial plan: the refined points are MRPs of the generated
    model (``mrp`` from the recorded pose returns it, the watched indicator vanishes there,
    strokes and driver threshold hold, and the readings alone find it again), and the A
    criterion recomputed from the generated sensitivities at the refined points is smaller."""
    pytest.importorskip("casadi")
    rh, hx, c = hexapod7
    base, _ = PL.base_set(c)
    cb = PL.restrict(c, base)
    idx = PL.select(cb, 50, "A")
    new, ks, info = PL.refine(rh, hx, cb, idx, "A", DX, max_iter=30)
    assert len(new) == 50 and info["ipopt_iterations"] > 0
    A, scale = PL._rows(cb)
    before = float(PL.criterion(A[idx].T @ A[idx], "A", scale))
    c2 = PL.from_design_points(hx, new, cb.names, ks)  # identify's rows at the new points
    A2 = (c2.J / scale) / np.sqrt(c2.v)[:, None]
    after = float(PL.criterion(A2.T @ A2, "A", scale))
    assert after < 0.9 * before
    moved = 0
    lo, hi = hx.STROKES.T
    cal = __import__(hx.__name__ + ".calibration", fromlist=["fit_pose"])
    for j, dp, k in zip(idx, new, ks):
        old = cb.points[j]
        assert dp.scheme == old.scheme and dp.passive == old.passive
        moved += np.abs(dp.pose - old.pose).max() > 1e-6
        res = hx.mrp(dp.scheme, dp.theta, dp.pose, hx.NOMINAL, k)
        assert res.status == hx.OK
        assert np.abs(res.x - dp.pose).max() < 1e-9
        assert np.abs(res.theta - dp.theta).max() < 1e-9
        assert np.allclose([dp.theta[q] for q in hx.SCHEMES[dp.scheme].locked],
                           [dp.locked[q] for q in hx.SCHEMES[dp.scheme].locked], atol=0)
        F = hx.indicators(dp.pose, hx.NOMINAL)[hx.SCHEMES[dp.scheme].indicators[k]]
        assert abs(F) < 1e-9 * max(1.0, np.abs(hx.indicators(old.pose, hx.NOMINAL)).max())
        assert np.all((dp.theta >= lo) & (dp.theta <= hi))
        assert dp.driver_indicator >= 0.05
        guess, _ = cal.fit_pose(dp.theta)  # from the readings alone, as the driver does
        again = hx.mrp(dp.scheme, dp.theta, guess, hx.NOMINAL, k)
        assert again.status == hx.OK and np.abs(again.x - dp.pose).max() < 1e-9
    assert moved >= 10


def test_refine_keeps_a_start_below_its_bounds_where_it_is(hexapod7):
    """A selected candidate accepted with a driver ratio under IPOPT's bound (1.2x the
    acceptance threshold) would make the start infeasible (IPOPT then left every point off its
    MRP, and nothing improved: the planned hexapod7 design of 90 lost 1.6x in predicted sigma).
    Such a point stays at its candidate pose, bit for bit, while the others are refined and
    the A criterion still falls."""
    pytest.importorskip("casadi")
    rh, hx, c = hexapod7
    base, _ = PL.base_set(c)
    cb = PL.restrict(c, base)
    ratio = np.array([dp.driver_indicator for dp in cb.points])
    low = [int(j) for j in np.flatnonzero(ratio < 1.2 * PL._min_driver_indicator(rh))]
    assert len(low) >= 3
    idx = PL.select(cb, 50, "A")
    idx = [j for j in idx if j not in low][:50 - len(low)] + low
    new, ks, info = PL.refine(rh, hx, cb, idx, "A", DX, max_iter=30)
    for j, dp in zip(idx, new):
        if j in low:
            assert np.array_equal(dp.pose, cb.points[j].pose)
    A, scale = PL._rows(cb)
    before = float(PL.criterion(A[idx].T @ A[idx], "A", scale))
    c2 = PL.from_design_points(hx, new, cb.names, ks)
    after = float(PL.criterion(((c2.J / scale) / np.sqrt(c2.v)[:, None]).T
                               @ ((c2.J / scale) / np.sqrt(c2.v)[:, None]), "A", scale))
    moved = sum(np.abs(dp.pose - cb.points[j].pose).max() > 1e-6 for j, dp in zip(idx, new))
    assert after < 0.9 * before and moved >= 10, (after / before, moved)


def test_plan_lower_mobility_3rps4():
    """3rps4 (3 DOF in a 6-coordinate pose, 3 passive plane rows): the refinement keeps every
    pose on the motion manifold (the passive constraint rows are equalities of the NLP, and
    the driver ratio takes them as design does). It raised a casadi error on the 3 x 6 driver
    rows before, and without the passive rows IPOPT left every point off its MRP. The refined
    points are MRPs of the generated ``mrp`` and on the passive constraints; the criterion
    falls."""
    pytest.importorskip("casadi")
    import generated.threerps4 as t3
    r3 = description.load(ROOT / "robots" / "3rps4.yaml")
    out = PL.plan(r3, t3, 20, dx=1e-5, kind="A")
    ref = out["refinement"]
    assert ref["used"] and ref["criterion_after"] < 0.9 * ref["criterion_before"], ref
    assert ref["points_kept_at_candidate"] < 20
    for pt in out["points"]:
        s = pt["scheme_index"]
        k = [t3.ACTUATORS[i] for i in t3.SCHEMES[s].passive].index(pt["passive"])
        theta = np.array([pt["expected"][n] for n in t3.ACTUATORS])
        res = t3.mrp(s, theta, pt["guess"], t3.NOMINAL, k)
        assert res.status == t3.OK and np.abs(res.x - np.array(pt["guess"])).max() < 1e-6
        g = t3.closure(res.x, res.theta, t3.NOMINAL)
        assert np.abs(g).max() < 1e-10


def test_plan_fewer_mrps_than_parameters(capsys, tmp_path):
    """3rps4 identifies 10 parameters: a plan of 5 MRPs is a one-line error naming --mrps
    (it was an internal LinAlgError from the random comparison designs); 10 MRPs plan, and
    every random comparison design counted is one that identifies all 10."""
    robot = ROOT / "robots" / "3rps4.yaml"
    assert main(["plan", str(robot), "--mrps", "5", "--no-refine", "--dx", "1e-5",
                 "-o", str(tmp_path / "p.json")]) == 2
    err = [ln for ln in capsys.readouterr().err.splitlines() if ln.startswith("mrpgen")]
    assert len(err) == 1 and "--mrps 5" in err[0] and "10 identifiable" in err[0]
    assert main(["plan", str(robot), "--mrps", "10", "--no-refine", "--dx", "1e-5",
                 "-o", str(tmp_path / "p.json"), "--json"]) == 0
    doc = json.loads((tmp_path / "p.json").read_text())
    rand = doc["random_designs_predicted_p95"]
    assert rand is None or 1 <= rand["designs"] <= PL.RANDOM_DESIGNS


def test_criteria_are_their_closed_forms():
    """D, A, E of an information matrix in scaled coordinates (rows J / scale) against the
    definitions written here on the unscaled J: D = -log det M = -log det(J^T J) +
    2 sum log scale, A = trace((J^T J)^-1) (the sum of the parameter variances in parameter
    units), E = the largest eigenvalue of M^-1; a stack of matrices gives one value each."""
    rng = np.random.default_rng(4)
    J = rng.standard_normal((12, 4)) * np.array([1.0, 10.0, 0.1, 3.0])
    scale = np.array([0.5, 2.0, 0.01, 4.0])
    A = J / scale
    M = A.T @ A
    info = J.T @ J
    expect = {"D": -np.log(np.linalg.det(info)) + 2 * np.sum(np.log(scale)),
              "A": np.trace(np.linalg.inv(info)),
              "E": np.linalg.eigvalsh(np.linalg.inv(M)).max()}
    for kind, value in expect.items():
        assert float(PL.criterion(M, kind, scale)) == pytest.approx(value, rel=1e-9), kind
        stack = PL.criterion(np.array([M, 4.0 * M]), kind, scale)
        shrink = {"D": value - 4 * np.log(4.0), "A": value / 4, "E": value / 4}[kind]
        assert stack == pytest.approx([value, shrink], rel=1e-9), kind
    singular = np.outer(A[0], A[0])
    assert all(PL.criterion(singular, k, scale) == np.inf for k in PL.CRITERIA)


def test_selection_rows_are_whitened_by_the_locked_readings_noise(robot):
    """The plan's rows a_r = J_r / (scale sqrt(v_r)) with v_r = 1 + sum_l (d theta0_i /
    d theta_l)^2 from central differences of MRPs re-located with a locked reading moved
    (the variance factor of the residual when every reading has the same noise)."""
    dps = fig4.all_scheme_designs(robot, pkg, per_scheme=2, dx=DX, n=3)
    c = PL.from_design_points(pkg, dps)
    A, scale = PL._rows(c)
    assert len(A) >= 12
    h = 1e-6
    spread = []
    for r in range(0, len(A), 2):
        s, k, x, th = c.rec.schemes[r], c.rec.passive[r], c.rec.poses[r], c.rec.readings[r]
        sc = pkg.SCHEMES[s]
        i, v = sc.passive[k], 1.0
        for lk in sc.locked:
            up, dn = th.copy(), th.copy()
            up[lk] += h
            dn[lk] -= h
            v += ((pkg.mrp(s, up, x, None, k).theta[i] - pkg.mrp(s, dn, x, None, k).theta[i])
                  / (2 * h)) ** 2
        spread.append(v)
        assert np.abs(A[r] * scale * np.sqrt(v) - c.J[r]).max() < 1e-6 * np.abs(c.J[r]).max()
    assert max(spread) > 1.5  # the check has teeth: the locked readings' noise matters


@pytest.mark.parametrize("kind", ["A", "D"])
def test_refinement_objective_is_the_criterion_at_the_start(robot, kind, monkeypatch):
    """The casadi objective IPOPT minimises, at the selected candidates' poses, is the plan's
    criterion of those rows (checked against its closed forms above), so the refinement
    optimises what the selection did."""
    ca = pytest.importorskip("casadi")
    dps = fig4.all_scheme_designs(robot, pkg, per_scheme=2, dx=DX, n=3)
    c = PL.from_design_points(pkg, dps)
    idx = PL.select(c, 12, kind)
    A, scale = PL._rows(c)
    seen = {}
    real = ca.nlpsol

    def spy(name, solver, nlp, opts):
        seen.update(nlp)
        return real(name, solver, nlp, opts)

    monkeypatch.setattr(ca, "nlpsol", spy)
    PL.refine(robot, pkg, c, idx, kind, DX, max_iter=1)
    x0 = np.concatenate([c.points[j].pose for j in idx])
    f0 = float(ca.Function("f", [seen["x"]], [seen["f"]])(x0))
    assert f0 == pytest.approx(float(PL.criterion(A[idx].T @ A[idx], kind, scale)), rel=1e-8)
