"""Generated MRP locator (C and Python) against closed forms, Pinocchio and finite differences."""

from __future__ import annotations

import numpy as np
import pytest

from mrpgen.reference.pinocchio_ref import PinocchioReference
from mrpgen.verify import is_regular


def closed_form_4rpr(params, t1, t4):
    """method §7: legs 1, 4 locked fix C; the MRP of actuator 2 is where B is closest to A2."""
    L1, L4, LH, LV, k = params
    r1, r4 = L1 + t1, L4 + t4
    cy = (r1**2 - r4**2 + LV**2) / (2 * LV)
    c = np.array([np.sqrt(r1**2 - cy**2), cy])
    return np.linalg.norm(c - [LH, 0.0]) - k


def is_simple(pkg, sc, rows, x) -> bool:
    """A simple, well-conditioned MRP: its Newton system {g_locked, F} has a normalised
    condition <= 30. Near a degenerate one (two MRPs merging) the readings' third parameter
    derivatives blow up and central differences are off by C h^2 (seen: 3e-3 at h = 1e-6),
    whatever the generated code does."""
    dFdx = pkg.indicators_gradient(sc.indicators[0], x)[1]
    system = np.vstack([rows[list(sc.locked) + list(range(pkg.M, len(rows)))], dFdx])
    return np.linalg.cond(system / np.linalg.norm(system, axis=1)[:, None]) <= 30


def on_indicator_zero(pkg, subset, x0):
    """A zero of the indicator near x0 (gradient steps); nan where the steps leave the
    reach of a crank or slider leg (the C binding raises on its bad_argument status)."""
    x = np.array(x0, dtype=float)
    for _ in range(50):
        try:
            F, gx, _ = pkg.indicators_gradient(subset, x)
            th = pkg.ik(x)
            g = pkg.closure(x, th)
        except RuntimeError:
            return np.full(len(x), np.nan)
        if len(g) == len(th):
            x = x - F[subset] * gx / (gx @ gx)
            continue
        # lower mobility: onto F = 0 and the passive constraints (rows after the legs) together
        H = pkg.jacobian_pose(x, th).reshape(len(g), -1)[len(th):]
        x = x - np.linalg.lstsq(np.vstack([gx, H]), np.r_[F[subset], g[len(th):]],
                                rcond=None)[0]
    return x


def test_4rpr_mrp_matches_closed_form_and_its_derivatives(shipped):
    robot, pkg = shipped
    if robot.name != "fourrpr":
        pytest.skip("closed form for the 4RPR")
    s = next(i for i, sc in enumerate(pkg.SCHEMES)
             if sc.locked == (0, 3) and sc.driver == 2)  # lock 1+4, drive 3, watch 2
    rng = np.random.default_rng(1)
    for impl in (pkg, pkg.c_library()):
        for _ in range(10):
            t1, t4 = rng.uniform(0.27, 0.33, 2)
            p = pkg.NOMINAL + rng.uniform(-1e-3, 1e-3, 5)
            res = impl.mrp(s, [t1, 0, 0, t4], [0.16, 0.25, -0.5], p)
            assert res.status == pkg.OK
            assert abs(res.theta[1] - closed_form_4rpr(p, t1, t4)) < 1e-13
            h = 1e-6
            fd = [(closed_form_4rpr(p + h * e, t1, t4) - closed_form_4rpr(p - h * e, t1, t4))
                  / (2 * h) for e in np.eye(5)]
            assert np.abs(res.dtheta_dparams[1] - fd).max() < 1e-8


def test_mrp_is_a_reversal_of_the_pinocchio_model(shipped):
    """At the located MRP, Pinocchio's passive rate vanishes, the locked legs close, C = Python,
    and the sensitivities match central differences of the re-solved MRP."""
    robot, pkg = shipped
    if robot.npassive:
        pytest.skip("lower mobility: near random poses every MRP fails this test's regularity "
                    "filter (unscaled angular columns); tests/test_lower_mobility.py checks "
                    "its MRPs along Pinocchio traces")
    lib = pkg.c_library()
    rng = np.random.default_rng(2)
    ref0 = PinocchioReference(robot)
    poses = ref0.random_configurations(6, rng)
    checked = 0
    for x0 in poses:
        for sc_index in range(0, len(pkg.SCHEMES), max(1, len(pkg.SCHEMES) // 6)):
            sc = pkg.SCHEMES[sc_index]
            xz = on_indicator_zero(pkg, sc.indicators[0], x0)
            if not np.abs(xz - x0).max() <= 1.0:  # hexapod7: its MRPs lie ~0.5 (rad) away
                continue
            theta = pkg.ik(xz)
            if not np.all(np.isfinite(theta)):  # a crank / slider leg cannot reach xz
                continue
            guess = xz + 0.01 * rng.uniform(-1, 1, len(xz))
            res = pkg.mrp(sc_index, theta, guess)
            if res.status != pkg.OK:
                # an honest failure; NO_CONVERGENCE where the driver is nearly singular there
                # (octapod8: sigma_min 1e-3 of the driver's system at some MRPs)
                assert res.status in (pkg.SINGULAR, pkg.MRP_NOT_FOUND, pkg.NO_CONVERGENCE), \
                    pkg.STATUS[res.status]
                assert np.all(np.isnan(res.theta))
                continue
            # well-conditioned MRPs only: the driver clear of its own reversal
            rows = pkg.jacobian_pose(res.x, res.theta).reshape(-1, len(res.x))
            legs = list(sc.locked) + [sc.driver] + list(range(robot.m, len(rows)))  # + passive
            if not is_regular(rows[legs]):
                continue
            if not is_simple(pkg, sc, rows, res.x):
                continue
            cres = lib.mrp(sc_index, theta, guess)
            assert cres.status == pkg.OK
            assert np.abs(cres.x - res.x).max() < 1e-12
            assert np.abs(cres.dtheta_dparams - res.dtheta_dparams).max() < 1e-9
            ref = PinocchioReference(robot)
            rates = ref.scheme_rates(res.x, list(sc.locked), sc.driver)
            assert abs(rates[sc.passive[0]]) < 1e-9 * max(1.0, np.abs(rates).max())
            assert np.abs(ref.ik(res.x)[list(sc.locked)] - theta[list(sc.locked)]).max() < 1e-12
            h = 1e-7  # central differences converge as h^2 to the implicit derivative
            for j in rng.choice(len(pkg.NOMINAL), 3, replace=False):
                e = np.zeros(len(pkg.NOMINAL))
                e[j] = h
                plus = pkg.mrp(sc_index, theta, res.x, pkg.NOMINAL + e).theta
                minus = pkg.mrp(sc_index, theta, res.x, pkg.NOMINAL - e).theta
                fd = (plus - minus) / (2 * h)
                assert np.abs(fd - res.dtheta_dparams[:, j]).max() < 1e-7 * max(
                    1.0, np.abs(fd).max())
            checked += 1
    assert checked >= 3


def test_mrp_failures_are_reported(shipped):
    robot, pkg = shipped
    theta = pkg.ik(pkg.HOME)
    for impl in (pkg, pkg.c_library()):
        bad = impl.mrp(len(pkg.SCHEMES), theta)
        assert bad.status == pkg.BAD_ARGUMENT
        # a tiny trust radius around a far guess: no MRP there, and no made-up numbers
        far = impl.mrp(0, theta, pkg.HOME, radius=1e-6)
        assert far.status in (pkg.MRP_NOT_FOUND, pkg.SINGULAR)
        assert np.all(np.isnan(far.theta))


def test_sensitivities_match_the_pinocchio_reference(shipped):
    """Generated d(theta0)/d(params) (Python and C) vs central differences of MRPs located on
    rebuilt Pinocchio models (mrpgen.reference.calibration_ref: no generated code), for every
    scheme that has a simple, regular MRP near the sampled configurations: all 12 schemes of
    the 4RPR; of hexapod7's 42, the dozen whose driver is regular at the MRPs near home (8
    random parameter columns each, to keep the rebuilt-model differences cheap)."""
    from mrpgen.reference import calibration_ref

    robot, pkg = shipped
    if robot.npassive:
        pytest.skip("lower mobility: near random poses every MRP fails this test's regularity "
                    "filter (unscaled angular columns); tests/test_lower_mobility.py checks "
                    "its MRPs along Pinocchio traces")
    lib = pkg.c_library()
    rng = np.random.default_rng(5)
    ref = PinocchioReference(robot)
    nparams = len(pkg.NOMINAL)
    pool = ref.random_configurations(30, rng)
    checked = []
    for sc_index, sc in enumerate(pkg.SCHEMES):
        for x0 in np.roll(pool, -sc_index, axis=0):
            xz = on_indicator_zero(lib, sc.indicators[0], x0)
            if not np.abs(xz - x0).max() <= 1.0:
                continue
            theta = pkg.ik(xz)
            if not np.all(np.isfinite(theta)) or lib.mrp(sc_index, theta, xz).status != pkg.OK:
                continue
            res = pkg.mrp(sc_index, theta, xz)
            rows = pkg.jacobian_pose(res.x, res.theta).reshape(-1, len(res.x))
            legs = list(sc.locked) + [sc.driver] + list(range(robot.m, len(rows)))  # + passive
            if not is_regular(rows[legs]):
                continue
            if not is_simple(pkg, sc, rows, res.x):
                continue
            cres = lib.mrp(sc_index, theta, xz)
            assert cres.status == pkg.OK
            x, th = calibration_ref.mrp(ref, sc.locked, sc.passive[0], theta, xz)
            assert np.abs(x - res.x).max() < 1e-10 and np.abs(th - res.theta).max() < 1e-12
            cols = (np.arange(nparams) if nparams <= 20
                    else np.sort(rng.choice(nparams, 8, replace=False)))
            h = 1e-6
            for j in cols:
                e = np.zeros(nparams)
                e[j] = h
                tp = calibration_ref.mrp(PinocchioReference(robot, pkg.NOMINAL + e), sc.locked,
                                         sc.passive[0], theta, x)[1]
                tm = calibration_ref.mrp(PinocchioReference(robot, pkg.NOMINAL - e), sc.locked,
                                         sc.passive[0], theta, x)[1]
                fd = (tp - tm) / (2 * h)
                tol = 1e-7 * max(1.0, np.abs(fd).max())
                assert np.abs(fd - res.dtheta_dparams[:, j]).max() < tol, (sc.label, j)
                assert np.abs(fd - cres.dtheta_dparams[:, j]).max() < tol, (sc.label, j)
            checked.append(sc_index)
            break
    if robot.name == "fourrpr":
        assert checked == list(range(len(pkg.SCHEMES)))
    else:
        assert len(checked) >= min(8, len(pkg.SCHEMES) // 2), checked


def test_trace_c_and_python_agree_and_pass_reversals(shipped):
    """The 1-DOF curve: locked legs closed at every point, C = Python, and the trace runs
    through the passive actuator's reversal (its indicator changes sign on the way)."""
    robot, pkg = shipped
    lib = pkg.c_library()
    s = 0
    sc = pkg.SCHEMES[s]
    theta = pkg.ik(pkg.HOME)
    n = 200 if robot.name == "fourrpr" else 60
    for direction in (1, -1):
        py = pkg.trace(s, theta, None, None, 0.01, n, direction)
        c = lib.trace(s, theta, None, None, 0.01, n, direction)
        assert py.status == c.status and len(py.poses) == len(c.poses)
        assert np.abs(py.poses - c.poses).max() < 1e-12
        g = np.array([pkg.closure(q, theta)[list(sc.locked)] for q in py.poses])
        assert np.abs(g).max() < 1e-12
    if robot.name == "fourrpr":
        f = py.indicators[:, 0]
        assert np.any(f[:-1] * f[1:] < 0)  # an MRP of the passive actuator on the way
        ms = pkg.find_mrps(s, theta)
        assert ms and all(m.ok for m in ms)
