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


def test_paper_eq3_as_printed_does_not_move():
    """Eq. (3) with F(theta_i, theta_l; pi) = theta_i - theta0_i(theta_l; pi) (an indicator that
    vanishes exactly at the model MRP, dF/dtheta_i = 1): y = dF/dtheta_i * (theta_hat - theta0)
    - F(theta_hat) is identically 0, so the step is 0; the consistent y = -F(theta_hat) with
    M = dF/dpi converges (it is the Gauss-Newton on MRP values)."""
    schemes, readings = exact_records(TRUE)
    p = PKG.NOMINAL.copy()
    y_lit, y_con, M = [], [], []
    for s, t in zip(schemes, readings, strict=True):
        sc = PKG.SCHEMES[s]
        x, _ = CAL.fit_pose(t)
        out = PKG.mrp(s, t, x, p)
        i = sc.passive[0]
        F_hat = t[i] - out.theta[i]
        y_lit.append(1.0 * (t[i] - out.theta[i]) - F_hat)
        y_con.append(-F_hat)
        M.append(-out.dtheta_dparams[i])
    M = np.array(M)
    step_lit = np.linalg.lstsq(M, np.array(y_lit), rcond=None)[0]
    step_con = np.linalg.lstsq(M, np.array(y_con), rcond=None)[0]
    assert np.abs(step_lit).max() == 0.0
    assert mean_error(p + step_con) < 0.1 * mean_error(p)  # one Gauss-Newton step: 1e-3 -> 5e-5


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


def test_batch_solvers_match_scalar(shipped):
    """mrp_batch / fit_pose_batch (numpy-vectorised) give the scalar results and statuses."""
    robot, pkg = shipped
    cal = CAL_HEXA(pkg)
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
        fits = cal.fit_pose_batch(thetas[:-1])
        for t, f in zip(thetas[:-1], fits, strict=True):
            assert np.abs(f - cal.fit_pose(t)[0]).max() < 1e-6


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
