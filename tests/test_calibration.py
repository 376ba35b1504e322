"""Generated calibration driver (Python and C): convergence, agreement, rank deficiency, and the
paper's Eq. (3) as printed (which does not move: docs/method.md §6)."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import ROOT

from mrpgen.package import load_package

PKG = load_package(ROOT / "generated" / "fourrpr")
CAL = __import__(PKG.__name__ + ".calibration", fromlist=["calibrate"])
TRUE = PKG.NOMINAL + 1e-3 * np.array([1, -1, -1, -1, 1])  # docs/method.md §8
SCHEME_32 = next(i for i, s in enumerate(PKG.SCHEMES) if s.locked == (0, 3) and s.driver == 2)
SCHEME_23 = next(i for i, s in enumerate(PKG.SCHEMES) if s.locked == (0, 3) and s.driver == 1)


def exact_records(params, n=4):
    """Exact MRP readings of the model at `params` (lock 1+4; 3->2 and 2->3)."""
    schemes, readings = [], []
    for s, phi in ((SCHEME_32, -0.5), (SCHEME_23, -0.4)):
        for t1 in np.linspace(0.27, 0.33, n):
            for t4 in np.linspace(0.27, 0.33, n):
                out = PKG.mrp(s, [t1, 0, 0, t4], [0.16, 0.25, phi], params)
                assert out.status == PKG.OK
                schemes.append(s)
                readings.append(out.theta)
    return schemes, np.array(readings)


def mean_error(p):
    return float(np.mean(np.abs(np.asarray(p) - TRUE)))


def test_exact_data_converge_to_machine_precision():
    schemes, readings = exact_records(TRUE)
    res = CAL.calibrate(schemes, readings)
    assert res.status == "converged" and res.rank == 5 and res.records_used == 32
    errors = [mean_error(list(h["parameters"].values())) for h in res.iterations]
    assert errors[0] == pytest.approx(1e-3)
    assert min(errors[:5]) <= 1e-12  # within 4 iterations
    lib = PKG.c_library()
    c = lib.calibrate(schemes, readings)
    assert c["status"] == "ok" and c["rank"] == 5
    assert np.abs(c["parameters"] - np.array(list(res.parameters.values()))).max() < 1e-13
    assert [mean_error(h[:5]) for h in c["history"]][:5] == pytest.approx(errors[:5], abs=1e-12)


def test_driver_readings_as_second_residual():
    schemes, readings = exact_records(TRUE, 3)
    res = CAL.calibrate(schemes, readings, use_driver=True)
    assert res.status == "converged" and mean_error(list(res.parameters.values())) < 1e-12
    assert res.residuals.shape == (18, 2)


def test_rank_deficiency_is_named_not_hidden():
    schemes, readings = exact_records(TRUE, 2)
    res = CAL.calibrate(schemes[:3], readings[:3])
    assert res.status == "rank_deficient" and res.rank == 3
    assert "cannot identify the combinations" in res.message and "L1" in res.unidentifiable
    c = PKG.c_library().calibrate(schemes[:3], readings[:3])
    assert c["status"] == "rank_deficient" and np.abs(c["null_vector"]).max() > 0
    assert np.allclose(c["parameters"], PKG.NOMINAL)  # no made-up estimate


def test_records_without_mrp_are_reported():
    schemes, readings = exact_records(TRUE, 2)
    bad = readings.copy()
    bad[0, 0] = 5.0  # a locked reading the mechanism cannot have
    res = CAL.calibrate(schemes, bad)
    assert res.records_used == len(schemes) - 1
    assert [r for r, _ in res.records_excluded] == [0]


def closed_form_reading(params, t1, t4, passive):
    """All four readings at the MRP of `passive` (1: theta2, 2: theta3) with legs 1 and 4
    locked at t1, t4, from the geometry of docs/method.md section 7 alone (no generated code):
    C is fixed by the locked legs and the platform turns about it; the MRP of theta2 is where B
    is closest to A2 (B on the segment C -> A2), that of theta3 where D is closest to A3."""
    L1, L4, LH, LV, k = params
    r1, r4 = L1 + t1, L4 + t4
    cy = (r1**2 - r4**2 + LV**2) / (2 * LV)
    c = np.array([np.sqrt(r1**2 - cy**2), cy])
    a2, a3 = np.array([LH, 0.0]), np.array([LH, LV])

    def turn(v, angle):
        ca, sa = np.cos(angle), np.sin(angle)
        return np.array([ca * v[0] - sa * v[1], sa * v[0] + ca * v[1]])

    if passive == 1:
        b = c + k * (a2 - c) / np.linalg.norm(a2 - c)
        d = c + turn(b - c, np.pi / 3)  # C, B, D counter-clockwise
    else:
        d = c + k * (a3 - c) / np.linalg.norm(a3 - c)
        b = c + turn(d - c, -np.pi / 3)
    return np.array([t1, np.linalg.norm(b - a2), np.linalg.norm(d - a3), t4])


def closed_form_records(params, n=4):
    """The records of exact_records, computed from the closed form instead of `mrp`."""
    schemes, readings = [], []
    for s, passive in ((SCHEME_32, 1), (SCHEME_23, 2)):
        for t1 in np.linspace(0.27, 0.33, n):
            for t4 in np.linspace(0.27, 0.33, n):
                schemes.append(s)
                readings.append(closed_form_reading(params, t1, t4, passive))
    return schemes, np.array(readings)


def test_closed_form_records_are_model_mrps():
    """The closed-form readings are the generated model's MRP readings (C and Python): the
    independent records the tests below rely on."""
    schemes, readings = closed_form_records(TRUE)
    model = exact_records(TRUE)[1]
    assert np.abs(readings - model).max() < 1e-13
    lib = PKG.c_library()
    for s, t, m in zip(schemes, readings, model, strict=True):
        out = lib.mrp(s, t, CAL.fit_pose(t)[0], TRUE)
        assert out.status == PKG.OK and np.abs(out.theta - m).max() < 1e-13


def test_paper_eq3_as_printed_does_not_move():
    """Eq. (3) with F(theta_i, theta_l; pi) = theta_i - theta0_i(theta_l; pi) (an indicator that
    vanishes exactly at the model MRP, dF/dtheta_i = 1): y = dF/dtheta_i * Delta theta0
    - F(theta_hat) vanishes, so the step is 0; the consistent y = -F(theta_hat) with
    M = dF/dpi is the Gauss-Newton step on MRP values, and the driver takes exactly that step.

    Independent of the generated code: the records come from the closed form at TRUE; F(theta_hat)
    at pi0 and M = dF/dpi (central differences) from the closed form at pi0; only the measured
    reading minus the model MRP (Delta theta0) comes from the generated `mrp`, so y_literal
    vanishes only if the generated MRP equals the closed form."""
    schemes, readings = closed_form_records(TRUE)
    p = PKG.NOMINAL.copy()
    y_lit, y_con, M = [], [], []
    h = 1e-6
    for s, t in zip(schemes, readings, strict=True):
        sc = PKG.SCHEMES[s]
        i = sc.passive[0]
        x, _ = CAL.fit_pose(t)
        out = PKG.mrp(s, t, x, p)
        assert out.status == PKG.OK

        def theta0(q, t=t, i=i):
            return closed_form_reading(q, t[0], t[3], i)[i]

        F_hat = t[i] - theta0(p)  # closed form
        y_lit.append(1.0 * (t[i] - out.theta[i]) - F_hat)  # generated Delta theta0
        y_con.append(-F_hat)
        M.append([-(theta0(p + h * e) - theta0(p - h * e)) / (2 * h) for e in np.eye(5)])
    M, y_lit, y_con = np.array(M), np.array(y_lit), np.array(y_con)
    assert np.abs(y_con).max() > 1e-4  # the records are 1 mm off the nominal model
    assert np.abs(y_lit).max() < 1e-13
    step_lit = np.linalg.lstsq(M, y_lit, rcond=None)[0]
    step_con = np.linalg.lstsq(M, y_con, rcond=None)[0]
    assert np.abs(step_lit).max() < 1e-10  # the literal update does not move (1e-3 error)
    assert mean_error(p + step_con) < 0.1 * mean_error(p)  # one Gauss-Newton step: 1e-3 -> 5e-5
    # the driver's first iteration (Python and C) is this Gauss-Newton step
    first = np.array(list(CAL.calibrate(schemes, readings).iterations[1]["parameters"].values()))
    c_first = PKG.c_library().calibrate(schemes, readings)["history"][1][:5]
    assert np.abs(first - (p + step_con)).max() < 1e-9
    assert np.abs(c_first - (p + step_con)).max() < 1e-9


def test_residuals_match_the_closed_form():
    """The driver's per-record residuals t_i - theta0_i(t_l; pi) at its estimate, and its rms
    history, against the closed form (records from the closed form, noise on the passive
    readings so the residuals are not zero)."""
    schemes, readings = closed_form_records(TRUE)
    rng = np.random.default_rng(3)
    noisy = readings.copy()
    rows = np.arange(len(schemes))
    passive = np.array([PKG.SCHEMES[s].passive[0] for s in schemes])
    noisy[rows, passive] += 1e-5 * rng.standard_normal(len(schemes))

    def closed_residuals(q):
        return np.array([t[i] - closed_form_reading(q, t[0], t[3], i)[i]
                         for t, i in zip(noisy, passive, strict=True)])

    res = CAL.calibrate(schemes, noisy)
    est = np.array(list(res.parameters.values()))
    assert res.status == "converged"
    assert np.abs(res.residuals[:, 0] - closed_residuals(est)).max() < 1e-13
    for h in res.iterations:
        q = np.array(list(h["parameters"].values()))
        assert h["rms"] == pytest.approx(np.sqrt(np.mean(closed_residuals(q) ** 2)), rel=1e-9)
    c = PKG.c_library().calibrate(schemes, noisy)
    assert c["status"] == "ok"
    assert np.abs(c["residuals"][:, 0] - closed_residuals(c["parameters"])).max() < 1e-13
    # at the least-squares estimate the residuals are orthogonal to the closed-form Jacobian
    h = 1e-6
    J = np.array([(closed_residuals(est + h * e) - closed_residuals(est - h * e)) / (2 * h)
                  for e in np.eye(5)]).T
    r = res.residuals[:, 0]
    assert np.abs(J.T @ r).max() < 1e-9 * np.abs(J).max() * np.abs(r).max()


def test_hexapod_gauge_freedoms_are_named():
    """Self-calibration cannot fix the base or the platform frame (docs/method.md §6): for hexapod7
    all 49 parameters give rank 49 - 12 = 37 and the driver names the null space. (Recovering
    the geometry of hexapod7 needs an experiment design for spatial machines: a later issue.)
    One MRP per scheme with every reading inside the strokes (the drivers exclude the others);
    both drivers exclude the same records."""
    hexa = load_package(ROOT / "generated" / "hexapod7")
    lib = hexa.c_library()
    rng = np.random.default_rng(0)
    true = hexa.NOMINAL.copy()
    offsets = [hexa.PARAMETERS.index(f"L{k}") for k in range(1, 8)]
    true[offsets] += 1e-3 * rng.uniform(-1, 1, 7)
    lo, hi = hexa.STROKES.T
    schemes, readings = [], []
    for s in range(len(hexa.SCHEMES)):
        sc = hexa.SCHEMES[s]
        for _ in range(30):
            x = hexa.HOME + np.r_[rng.uniform(-0.15, 0.15, 3), rng.uniform(-0.6, 0.6, 3)]
            for _ in range(40):
                F, gx, _ = hexa.indicators_gradient(sc.indicators[0], x, true)
                x = x - F[sc.indicators[0]] * gx / (gx @ gx)
            out = lib.mrp(s, hexa.ik(x, true), x, true)
            if out.status == hexa.OK and np.all((out.theta >= lo) & (out.theta <= hi)):
                schemes.append(s)
                readings.append(out.theta)
                break
    assert len(schemes) >= 30
    full = lib.calibrate(schemes, readings, calibrate=list(hexa.PARAMETERS))
    assert full["status"] == "rank_deficient" and full["rank"] == 37
    assert full["records_used"] >= 30
    assert np.allclose(full["parameters"], hexa.NOMINAL)  # no estimate when rank deficient
    py = CAL_HEXA(hexa).calibrate(schemes, readings, calibrate=list(hexa.PARAMETERS))
    assert py.status == "rank_deficient" and py.rank == 37
    assert py.unidentifiable.count(";") == 11  # twelve null directions, all named
    assert py.records_excluded == full["records_excluded"]  # one fit_pose in both languages


def CAL_HEXA(pkg):  # noqa: N802
    return __import__(pkg.__name__ + ".calibration", fromlist=["calibrate"])


def test_batch_solvers_match_scalar(shipped, monkeypatch):
    """mrp_batch (numpy-vectorised) gives the scalar results and statuses of mrp."""
    robot, pkg = shipped
    cal = CAL_HEXA(pkg)
    monkeypatch.setattr(cal.MODEL, "BATCH_MIN_ROWS", 1, raising=False)  # vectorised at 7 rows
    rng = np.random.default_rng(4)
    for s in range(0, len(pkg.SCHEMES), max(1, len(pkg.SCHEMES) // 4)):
        sc = pkg.SCHEMES[s]
        thetas, guesses = [], []
        for _ in range(6):
            x = pkg.HOME + 0.02 * rng.uniform(-1, 1, len(pkg.HOME))
            for _ in range(40):
                F, gx, _ = pkg.indicators_gradient(sc.indicators[0], x)
                x = x - F[sc.indicators[0]] * gx / (gx @ gx)
            thetas.append(pkg.ik(x))
            guesses.append(x + 0.005 * rng.uniform(-1, 1, len(x)))
        thetas.append(thetas[0] + 5.0)  # no MRP there: the fallback gives the scalar status
        guesses.append(guesses[0])
        batch = cal.mrp_batch(s, thetas, guesses, pkg.NOMINAL)
        for t, g, b in zip(thetas, guesses, batch, strict=True):
            one = pkg.mrp(s, t, g)
            assert b.status == one.status
            if one.ok:
                assert np.abs(b.x - one.x).max() < 1e-12
                assert np.abs(b.dtheta_dparams - one.dtheta_dparams).max() < 1e-9


def test_result_does_not_depend_on_record_count_or_chunks(monkeypatch):
    """Structural check of the linear-cost driver (no n x n matrix, numpy work in chunks):
    2048 records (32 replicated 64 times) give the estimate of the 32 records, in both engines,
    and the Python driver's chunk size does not change any digit."""
    schemes, readings = exact_records(TRUE)
    schemes, readings = np.array(schemes), readings + 2e-5 * np.sin(np.arange(readings.size)
                                                                   ).reshape(readings.shape)
    readings[4, 0] = 5.0  # excluded in every copy
    one = CAL.calibrate(schemes, readings)
    many = (np.tile(schemes, 64), np.tile(readings, (64, 1)))
    rep = CAL.calibrate(*many)
    c = PKG.c_library().calibrate(*many)
    assert rep.status == one.status == "converged" and rep.records_used == 64 * 31
    assert [r for r, _ in rep.records_excluded] == list(range(4, 2048, 32))
    assert [r for r, _ in c["records_excluded"]] == list(range(4, 2048, 32))
    p1, p64 = (np.array(list(r.parameters.values())) for r in (one, rep))
    assert np.abs(p64 - p1).max() < 1e-13 and np.abs(c["parameters"] - p1).max() < 1e-13
    assert np.abs(rep.residuals - np.tile(one.residuals, (64, 1))).max() < 1e-15
    monkeypatch.setattr(CAL, "CHUNK", 50)  # every batch in many small pieces
    small = CAL.calibrate(*many)
    assert small.parameters == rep.parameters and small.iterations == rep.iterations
    assert np.array_equal(small.residuals, rep.residuals)


def test_fit_pose_recovers_the_pose_of_exact_readings(shipped, monkeypatch):
    """fit_pose (Python, batch and C) on the readings the Pinocchio reference gives at a known
    pose, at perturbed parameters: the pose itself (the m readings fix it on the branch)."""
    from mrpgen.reference.pinocchio_ref import PinocchioReference

    robot, pkg = shipped
    cal = CAL_HEXA(pkg)
    monkeypatch.setattr(cal.MODEL, "BATCH_MIN_ROWS", 1, raising=False)  # vectorised at 8 rows
    lib = pkg.c_library()
    rng = np.random.default_rng(6)
    poses = PinocchioReference(robot).random_configurations(8, rng)
    params = PinocchioReference(robot).random_parameters(rng)
    ref = PinocchioReference(robot, params)
    poses = np.array([ref.project_passive(x) for x in poses])  # lower mobility: on its planes
    thetas = np.array([ref.ik(x) for x in poses])
    batch = cal.fit_pose_batch(thetas, params)
    for x, t, b in zip(poses, thetas, batch, strict=True):
        py, status = cal.fit_pose(t, params=params)
        c, c_status = lib.fit_pose(t, params=params)
        assert status == pkg.OK and c_status == pkg.OK
        for found in (py, b, c):
            assert np.abs(found - x).max() < 1e-10, (found, x)
