"""The calibration driver's statistics (Python module and C library) against independent
references: the reported sigma against the spread of a seeded Monte Carlo, the condition number
against an SVD of finite-difference sensitivities on the Pinocchio reference.

What the driver assumes (generated/fourrpr/calibration.py, mrp_runtime.c `mrp_calibrate`): the
residual of record r is e_r = t_i - theta0_i(t_l; pi), independent with one variance s^2 for
all records (weights 1), estimated as SSR / (n - p) at the estimate; sigma_a = sqrt(s^2
(J^T J)^-1_aa) with J = d e / d pi. The noise model that matches is Gaussian noise on the
passive reading t_i only (the locked readings, which enter theta0 through the model, exact).
The condition number is sigma_max / sigma_min of J with every column scaled to unit norm.

The records are exact MRPs of the plant parameters TRUE located on the Pinocchio reference
(`mrpgen.reference.calibration_ref.mrp`, no generated code) for the two schemes of the paper
(lock theta1 + theta4; 3 -> 2 and 2 -> 3) on a 4 x 4 grid of locked readings; noise is added per
trial. d theta0 / d pi for the references: central differences of MRPs located on rebuilt
Pinocchio models.
"""

from __future__ import annotations

import numpy as np
import pytest
from conftest import ROOT

from mrpgen.description import load
from mrpgen.experiments.plant import paper_plant_params
from mrpgen.package import load_package
from mrpgen.reference import calibration_ref
from mrpgen.reference.pinocchio_ref import PinocchioReference

ROBOT = load(ROOT / "robots" / "4rpr.yaml")
PKG = load_package(ROOT / "generated" / "fourrpr")
CAL = __import__(PKG.__name__ + ".calibration", fromlist=["calibrate"])
TRUE = paper_plant_params(ROBOT)  # nominal + 1e-3 * (1, -1, -1, -1, 1)
NOISE = 1e-5  # standard deviation of the passive reading [m]
TRIALS = 200


def _scheme(locked, driver):
    return next(i for i, s in enumerate(PKG.SCHEMES) if s.locked == locked and s.driver == driver)


@pytest.fixture(scope="module")
def exact():
    """(schemes, readings, poses, passive): exact MRP records at TRUE on the reference."""
    ref = PinocchioReference(ROBOT, TRUE)
    schemes, readings, poses = [], [], []
    for s, phi in ((_scheme((0, 3), 2), -0.5), (_scheme((0, 3), 1), -0.4)):
        sc = PKG.SCHEMES[s]
        for t1 in np.linspace(0.27, 0.33, 4):
            for t4 in np.linspace(0.27, 0.33, 4):
                x, theta = calibration_ref.mrp(ref, sc.locked, sc.passive[0], [t1, 0, 0, t4],
                                               [0.16, 0.25, phi])
                schemes.append(s)
                readings.append(theta)
                poses.append(x)
    passive = np.array([PKG.SCHEMES[s].passive[0] for s in schemes])
    return schemes, np.array(readings), np.array(poses), passive


def reference_jacobian(exact, params, h=1e-6):
    """d theta0_passive / d params of every record: central differences on rebuilt models."""
    schemes, readings, poses, passive = exact
    rows = []
    for s, t, x, i in zip(schemes, readings, poses, passive, strict=True):
        sens = calibration_ref.sensitivities(ROBOT, params, PKG.SCHEMES[s].locked, i, t, x, h)
        rows.append(sens[i])
    return np.array(rows)


@pytest.fixture(scope="module")
def jacobian(exact):
    return reference_jacobian(exact, TRUE)


def _run(engine, schemes, readings):
    """(status ok?, estimate, sigma, condition, residuals) of one calibration from NOMINAL."""
    if engine == "python":
        res = CAL.calibrate(schemes, readings)
        return (res.status == "converged", np.array(list(res.parameters.values())),
                np.array(list(res.sigma.values())), res.condition, res.residuals[:, 0])
    c = PKG.c_library().calibrate(schemes, readings)
    return c["status"] == "ok", c["parameters"], c["sigma"], c["condition"], c["residuals"][:, 0]


@pytest.fixture(scope="module")
def monte_carlo(exact):
    """TRIALS calibrations of noisy records, the same noise for both engines:
    engine -> (estimates, sigmas), rows = trials."""
    schemes, readings, _, passive = exact
    rng = np.random.default_rng(2024)
    rows = np.arange(len(schemes))
    out = {"python": ([], []), "c": ([], [])}
    for _ in range(TRIALS):
        noisy = readings.copy()
        noisy[rows, passive] += NOISE * rng.standard_normal(len(rows))
        for engine, (est, sig) in out.items():
            ok, p, s, _, _ = _run(engine, schemes, noisy)
            assert ok
            est.append(p)
            sig.append(s)
    return {k: (np.array(e), np.array(s)) for k, (e, s) in out.items()}


@pytest.mark.parametrize("engine", ["python", "c"])
def test_sigma_matches_the_monte_carlo_spread(monte_carlo, jacobian, engine):
    """Predicted sigma (rms over the trials) / empirical standard deviation of the estimates
    in 0.7..1.4 for every parameter; the estimates unbiased (mean within 0.3 empirical sigma of
    TRUE: 4 standard errors at 200 trials); and the empirical spread is the linearised one of
    the reference Jacobian, NOISE * sqrt(diag((J^T J)^-1))."""
    est, sig = monte_carlo[engine]
    empirical = est.std(axis=0, ddof=1)
    predicted = np.sqrt(np.mean(sig**2, axis=0))
    ratio = predicted / empirical
    assert np.all((ratio > 0.7) & (ratio < 1.4)), dict(zip(PKG.PARAMETERS, ratio))
    bias = (est.mean(axis=0) - TRUE) / empirical
    assert np.all(np.abs(bias) < 0.3), dict(zip(PKG.PARAMETERS, bias))
    linear = NOISE * np.sqrt(np.diag(np.linalg.inv(jacobian.T @ jacobian)))
    assert np.all((empirical / linear > 0.7) & (empirical / linear < 1.4)), empirical / linear


def test_both_engines_give_the_same_estimates_and_sigmas(monte_carlo):
    (pe, ps), (ce, cs) = monte_carlo["python"], monte_carlo["c"]
    assert np.abs(pe - ce).max() < 1e-12
    assert np.abs(ps / cs - 1).max() < 1e-8


@pytest.mark.parametrize("engine", ["python", "c"])
def test_sigma_is_the_linearised_covariance(exact, engine):
    """One noisy calibration: sigma_a / s = sqrt((J^T J)^-1_aa) with J from central differences
    on the Pinocchio reference at the estimate and s^2 = SSR / (n - p) from the residuals the
    driver reports (1e-6 relative: a deterministic check of the sigma formula)."""
    schemes, readings, poses, passive = exact
    rng = np.random.default_rng(7)
    noisy = readings.copy()
    noisy[np.arange(len(schemes)), passive] += 1e-7 * rng.standard_normal(len(schemes))
    ok, p, sigma, _, residuals = _run(engine, schemes, noisy)
    assert ok
    J = reference_jacobian((schemes, noisy, poses, passive), p)
    s = np.sqrt(residuals @ residuals / (len(residuals) - len(p)))
    expected = s * np.sqrt(np.diag(np.linalg.inv(J.T @ J)))
    assert np.abs(sigma / expected - 1).max() < 1e-6, sigma / expected


@pytest.mark.parametrize("engine", ["python", "c"])
def test_condition_number_matches_the_reference_svd(exact, jacobian, engine):
    """The reported condition number (exact records, calibrated from NOMINAL to TRUE) against
    sigma_max / sigma_min of the column-scaled reference Jacobian at TRUE, to 1e-6 relative."""
    schemes, readings, _, _ = exact
    ok, p, _, condition, _ = _run(engine, schemes, readings)
    assert ok and np.abs(p - TRUE).max() < 1e-12
    scaled = jacobian / np.linalg.norm(jacobian, axis=0)
    sv = np.linalg.svd(scaled, compute_uv=False)
    assert condition == pytest.approx(sv[0] / sv[-1], rel=1e-6)
    assert condition > 10  # a non-trivial figure: the paper's schemes leave a weak direction


@pytest.mark.parametrize("engine", ["python", "c"])
def test_weighted_estimate_solves_the_weighted_normal_equations(exact, engine):
    """Relative weights w_r (0.2 .. 5) on noisy records: at the estimate the weighted normal
    equations J^T W e = 0 hold (J from central differences on the Pinocchio reference, e the
    reported unweighted residuals), and sigma_a = s sqrt((J^T W J)^-1_aa) with
    s^2 = sum w_r e_r^2 / (n - p) (a weight is an inverse relative variance)."""
    schemes, readings, poses, passive = exact
    rng = np.random.default_rng(12)
    noisy = readings.copy()
    noisy[np.arange(len(schemes)), passive] += 1e-6 * rng.standard_normal(len(schemes))
    w = rng.uniform(0.2, 5.0, len(schemes))
    if engine == "python":
        res = CAL.calibrate(schemes, noisy, weights=w)
        ok, p = res.status == "converged", np.array(list(res.parameters.values()))
        sigma, e = np.array(list(res.sigma.values())), res.residuals[:, 0]
    else:
        c = PKG.c_library().calibrate(schemes, noisy, weights=w)
        ok, p, sigma, e = c["status"] == "ok", c["parameters"], c["sigma"], c["residuals"][:, 0]
    assert ok
    J = reference_jacobian((schemes, noisy, poses, passive), p)
    # e = measured - model: d e / d pi = -J; the gradient of sum w e^2 / 2 is -J^T W e
    grad = J.T @ (w * e)
    assert np.all(np.abs(grad) < 1e-7 * (np.abs(J).T @ np.abs(w * e))), grad
    s = np.sqrt(np.sum(w * e**2) / (len(e) - len(p)))
    expected = s * np.sqrt(np.diag(np.linalg.inv(J.T @ (w[:, None] * J))))
    assert np.abs(sigma / expected - 1).max() < 1e-5, sigma / expected
