"""Tests of the Pinocchio reference against closed forms and against itself.

Nothing here touches generated code: the reference is the independent check of that code, so it is
validated on its own (closed-form leg geometry, finite differences, fk/ik round trips, the scheme
rate determinant identity, and the 4RPR motion reversal point of docs/method.md section 7).
"""

from __future__ import annotations

import itertools
import math
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

from mrpgen import description as d
from mrpgen.errors import NumericalFailure
from mrpgen.reference.pinocchio_ref import PinocchioReference

ROOT = Path(__file__).resolve().parents[1]
ROBOTS = {"4rpr": ROOT / "robots" / "4rpr.yaml", "hexapod7": ROOT / "robots" / "hexapod7.yaml"}
N_POSES = 20


@pytest.fixture(scope="module", params=sorted(ROBOTS))
def case(request):
    """(robot, nominal reference, 20 random valid poses)."""
    robot = d.load(ROBOTS[request.param])
    ref = PinocchioReference(robot)
    poses = ref.random_configurations(N_POSES, np.random.default_rng(20240601))
    return robot, ref, poses


@pytest.fixture(scope="module")
def fourrpr():
    robot = d.load(ROBOTS["4rpr"])
    return robot, PinocchioReference(robot)


# ----------------------------------------------------------------------------- closed forms
def rotation(space: str, pose) -> np.ndarray:
    """Closed form of the pose convention: R(phi), or Rz(yaw) Ry(pitch) Rx(roll)."""
    if space == "planar":
        c, s = math.cos(pose[2]), math.sin(pose[2])
        return np.array([[c, -s], [s, c]])
    r, p, y = pose[3:6]
    rx = np.array([[1, 0, 0], [0, math.cos(r), -math.sin(r)], [0, math.sin(r), math.cos(r)]])
    ry = np.array([[math.cos(p), 0, math.sin(p)], [0, 1, 0], [-math.sin(p), 0, math.cos(p)]])
    rz = np.array([[math.cos(y), -math.sin(y), 0], [math.sin(y), math.cos(y), 0], [0, 0, 1]])
    return rz @ ry @ rx


def leg_vectors(robot, pose, params=None) -> np.ndarray:
    """Closed form B_k - A_k = p + R b_k - a_k (rows)."""
    rot = rotation(robot.space, pose)
    p = np.asarray(pose[:robot.dim])
    return np.array([p + rot @ robot.platform_point(leg.platform, params)
                     - robot.base_point(leg.base, params) for leg in robot.legs])


def offsets(robot, params=None) -> np.ndarray:
    return np.array([robot.offset(leg, params) for leg in robot.legs])


def central(fun, x: np.ndarray, h: float = 1e-6) -> np.ndarray:
    """Central finite differences of ``fun`` at ``x``; derivative index last."""
    cols = []
    for j in range(len(x)):
        e = np.zeros_like(x)
        e[j] = h
        cols.append((np.asarray(fun(x + e)) - np.asarray(fun(x - e))) / (2 * h))
    return np.stack(cols, axis=-1)


def schemes(ref: PinocchioReference):
    """Every actuation scheme (locked legs, driver)."""
    for locked in itertools.combinations(range(ref.m), ref.dof - 1):
        for driver in range(ref.m):
            if driver not in locked:
                yield list(locked), driver


# ----------------------------------------------------------------------------- model layout
def test_model_layout(case):
    robot, ref, poses = case
    per_leg = 3 if robot.space == "planar" else 6
    assert ref.model.nq == ref.model.nv == ref.n_pose + robot.m * per_leg
    pose = poses[0]
    q = ref.q_of_pose(pose)
    ref_data = ref.model.createData()
    pin.forwardKinematics(ref.model, ref_data, q)
    placement = ref_data.oMi[ref.n_pose]
    rot = rotation(robot.space, pose)
    if robot.space == "planar":
        assert np.allclose(placement.translation, [pose[0], pose[1], 0.0], atol=1e-15)
        assert np.allclose(placement.rotation[:2, :2], rot, atol=1e-15)
    else:
        assert np.allclose(placement.translation, pose[:3], atol=1e-15)
        assert np.allclose(placement.rotation, rot, atol=1e-15)


# ----------------------------------------------------------------------------- scalar closure
def test_ik_matches_closed_form_and_closes(case):
    robot, ref, poses = case
    worst = 0.0
    for pose in poses:
        theta = ref.ik(pose)
        closed = np.linalg.norm(leg_vectors(robot, pose), axis=1) - offsets(robot)
        assert np.allclose(theta, closed, rtol=0, atol=1e-14)
        g = ref.closure_residual(pose, theta)
        worst = max(worst, np.abs(g).max())
    assert worst < 1e-14


def test_fk_roundtrip_every_subset(case):
    robot, ref, poses = case
    rng = np.random.default_rng(7)
    lin, ang = (0.01, 0.02) if robot.space == "planar" else (0.005, 0.01)
    span = np.array([lin] * robot.dim + [ang] * (ref.n_pose - robot.dim))
    worst = 0.0
    for pose in poses:
        theta = ref.ik(pose)
        for subset in ref.subsets():
            guess = pose + rng.uniform(-1, 1, ref.n_pose) * span
            found, status = ref.fk(theta, subset, guess)
            assert status == "ok"
            worst = max(worst, np.abs(found - pose).max())
    assert worst < 1e-10
    # the delta readings of the chosen legs alone give the same answer
    subset = ref.subsets()[0]
    found, status = ref.fk(ref.ik(poses[0])[list(subset)], subset, poses[0] + 0.3 * span)
    assert status == "ok" and np.allclose(found, poses[0], atol=1e-10)


def test_closure_jacobians_vs_fd(case):
    robot, ref, poses = case
    worst = 0.0
    for pose in poses:
        theta = ref.ik(pose) + 0.01
        fd = central(lambda x, th=theta: ref.closure_residual(x, th), pose)
        worst = max(worst, np.abs(ref.closure_jacobian_pose(pose) - fd).max())
        fd_t = central(lambda t, x=pose: ref.closure_residual(x, t), theta)
        assert np.allclose(ref.closure_jacobian_theta(pose, theta), fd_t, rtol=0, atol=1e-8)
    assert worst < 1e-8


def test_indicator_is_subset_determinant(case):
    """F_S = det of the indicator rows, S sorted. Planar: the pose gradients. Spatial: the twist
    rows, and det of the Euler-angle pose gradients is F_S times det of the Euler-rate map
    omega = E(x) d(roll, pitch, yaw)/dt, cos(pitch) for R = Rz Ry Rx."""
    robot, ref, poses = case
    pose = poses[1]
    jac = ref.closure_jacobian_pose(pose)
    rows = ref.indicator_rows(pose)
    factor = math.cos(pose[4]) if robot.space == "spatial" else 1.0
    for subset in ref.subsets():
        f = ref.indicator(pose, subset[::-1])
        assert f == pytest.approx(np.linalg.det(rows[list(subset)]), rel=1e-12)
        assert f * factor == pytest.approx(np.linalg.det(jac[list(subset)]), rel=1e-9)


# ----------------------------------------------------------------------------- full chains
def test_full_chain_constraint(case):
    robot, ref, poses = case
    worst_res = worst_jac = 0.0
    for pose in poses:
        q = ref.leg_joint_configuration(pose)
        worst_res = max(worst_res, np.abs(ref.constraint_residual(q)).max())
        # prismatic coordinates are the actuator readings
        assert np.allclose(q[ref.prismatic_index], ref.ik(pose), atol=1e-14)
        jac = ref.constraint_jacobian(q)
        worst_jac = max(worst_jac, np.abs(jac - central(ref.constraint_residual, q)).max())
        # constraint rows independent, dof-dimensional null space
        sv = np.linalg.svd(jac, compute_uv=False)
        assert jac.shape[1] - jac.shape[0] == robot.dof and sv[-1] > 1e-6 * sv[0]
    assert worst_res < 1e-13
    assert worst_jac < 1e-8


def test_scheme_rates_determinant_identity(case):
    """theta_dot_i = (l_j / l_i) det[r_l; r_i] / det[r_l; r_j] on the full chain.

    With leg lengths l_k, each leg obeys r_k x_dot = 2 l_k theta_dot_k. Locked legs give
    r_l x_dot = 0, so x_dot = c n with w . n = det[r_l; w] for every row w (n: the cofactor vector
    of the last row). The driver (theta_dot_j = 1) fixes c det[r_l; r_j] = 2 l_j, hence
    theta_dot_i = c det[r_l; r_i] / (2 l_i) = (l_j / l_i) det[r_l; r_i] / det[r_l; r_j].
    The reference computes the rates from Pinocchio's constraint Jacobian of the full chains; the
    right-hand side comes from the scalar closure rows, so the two are independent.
    """
    robot, ref, poses = case
    worst = 0.0
    for pose in poses[:10]:
        jac = ref.closure_jacobian_pose(pose)
        length = ref.offsets + ref.ik(pose)
        for locked, driver in schemes(ref):
            rates = ref.scheme_rates(pose, locked, driver)
            den = np.linalg.det(jac[[*locked, driver]])
            expect = np.array([length[driver] / length[i] * np.linalg.det(jac[[*locked, i]]) / den
                               for i in range(ref.m)])
            assert np.all(rates[locked] == pytest.approx(0.0, abs=1e-12))
            assert rates[driver] == pytest.approx(1.0, abs=1e-12)
            worst = max(worst, np.abs(rates - expect).max() / max(1.0, np.abs(expect).max()))
    assert worst < 1e-8


def test_scheme_rates_along_the_motion(case):
    """The rates equal finite differences along the 1-DOF curve traced with fk (driver +-h).

    h is small because near a turning point of the driver (det[r_l; r_j] small) theta_i(theta_j)
    has large higher derivatives: the O(h^2) error reached 5e-4 at h = 1e-6 on one 4RPR pose.
    """
    robot, ref, poses = case
    h = 1e-7
    for pose in poses[:3]:
        theta = ref.ik(pose)
        for locked, driver in list(schemes(ref))[:6]:
            ends = []
            for sign in (1.0, -1.0):
                th = theta.copy()
                th[driver] += sign * h
                found, status = ref.fk(th, sorted([*locked, driver]), pose)
                assert status == "ok"
                ends.append(ref.ik(found))
            fd = (ends[0] - ends[1]) / (2 * h)
            rates = ref.scheme_rates(pose, locked, driver)
            assert np.abs(rates - fd).max() <= 1e-5 * max(1.0, np.abs(rates).max())


# ----------------------------------------------------------------------------- 4RPR MRP
@pytest.mark.parametrize("perturbed", [False, True])
def test_4rpr_mrp_of_actuator_2(fourrpr, perturbed):
    """Legs 1, 4 locked: C fixed, the platform turns about C; theta2 reverses where B lies on the
    segment C -> A2 (closest to A2). Closed form along the motion, driver 3:
    theta_dot_2 = (dl2/dphi) / (dl3/dphi), dl/dphi = (P - A) . (dP/dphi) / l.
    """
    robot, ref = fourrpr
    params = ref.random_parameters(np.random.default_rng(3)) if perturbed else None
    ref = PinocchioReference(robot, params)
    a2, a3 = robot.base_point("A2", params), robot.base_point("A3", params)
    k = dict(zip(robot.parameter_names, ref.params, strict=True))["k"]
    for c in ([0.2, 0.2], [0.15, 0.25], [0.24, 0.17]):
        c = np.array(c)
        to_a2 = a2 - c
        phi_star = math.atan2(to_a2[1], to_a2[0])
        # closed form of both rates as functions of phi
        for phi in phi_star + np.array([-0.3, -0.05, 0.0, 0.05, 0.3]):
            e, de = np.array([math.cos(phi), math.sin(phi)]), np.array([-math.sin(phi),
                                                                         math.cos(phi)])
            b, db = c + k * e, k * de
            w, dw = 0.5 * e + math.sqrt(3) / 2 * de, 0.5 * de - math.sqrt(3) / 2 * e
            dd, ddd = c + k * w, k * dw
            dl2 = (b - a2) @ db / np.linalg.norm(b - a2)
            dl3 = (dd - a3) @ ddd / np.linalg.norm(dd - a3)
            rates = ref.scheme_rates(np.array([*c, phi]), [0, 3], 2)
            assert rates[1] == pytest.approx(dl2 / dl3, rel=1e-9, abs=1e-13)
        pose = np.array([*c, phi_star])
        b = c + k * np.array([math.cos(phi_star), math.sin(phi_star)])
        assert np.linalg.norm(b - a2) == pytest.approx(np.linalg.norm(to_a2) - k, abs=1e-15)
        assert abs(ref.scheme_rates(pose, [0, 3], 2)[1]) < 1e-12
        assert abs(ref.indicator(pose, (0, 1, 3))) < 1e-15
        before = ref.scheme_rates(np.array([*c, phi_star - 0.05]), [0, 3], 2)[1]
        after = ref.scheme_rates(np.array([*c, phi_star + 0.05]), [0, 3], 2)[1]
        assert before * after < 0
        # theta2 is minimal there along the motion
        th2 = [ref.ik(np.array([*c, phi_star + s]))[1] for s in (-1e-3, 0.0, 1e-3)]
        assert th2[1] < th2[0] and th2[1] < th2[2]


def test_4rpr_singular_cases(fourrpr):
    robot, ref = fourrpr
    c = np.array([0.2, 0.2])
    a2 = robot.base_point("A2")
    pose = np.array([*c, math.atan2(a2[1] - c[1], a2[0] - c[0])])
    # fk from legs 1, 2, 4 at their common singularity, and a scheme driven by the passive leg
    assert ref.fk(ref.ik(pose), [0, 1, 3], pose)[1] == "singular"
    with pytest.raises(NumericalFailure) as info:
        ref.scheme_rates(pose, [0, 3], 1)
    assert info.value.status == "singular"
    assert ref.fk(ref.ik(pose), [0, 1, 2], pose + 0.05, max_iter=1)[1] == "no_convergence"
    with pytest.raises(ValueError):
        ref.scheme_rates(pose, [0, 1], 1)
    with pytest.raises(ValueError):
        ref.fk(ref.ik(pose), [0, 1], pose)


# ----------------------------------------------------------------------------- parameters
def closure_param_derivative(robot, ref: PinocchioReference, pose, theta) -> np.ndarray:
    """Closed form dg/dpi by the chain rule through the points: dg/dA = -2 v, dg/db = 2 R^T v,
    dg/doffset = -2 l, with the points' parameter dependence by central differences of the
    description's point expressions (linear here, so exact up to rounding)."""
    v = leg_vectors(robot, pose, ref.params)
    rot = rotation(robot.space, pose)
    length = ref.offsets + theta
    out = np.zeros((robot.m, len(ref.params)))
    for k, leg in enumerate(robot.legs):
        da = central(lambda p, n=leg.base: robot.base_point(n, p), ref.params)
        db = central(lambda p, n=leg.platform: robot.platform_point(n, p), ref.params)
        doff = central(lambda p, lg=leg: np.array([robot.offset(lg, p)]), ref.params)[0]
        out[k] = -2 * v[k] @ da + 2 * (rot.T @ v[k]) @ db - 2 * length[k] * doff
    return out


def test_param_fd_closure_and_ik(case):
    robot, ref, poses = case
    for pose in poses[:2]:
        theta = ref.ik(pose)
        dg = ref.param_fd("closure_residual", pose, theta)
        assert dg.shape == (robot.m, len(ref.params))
        assert np.allclose(dg, closure_param_derivative(robot, ref, pose, theta), atol=1e-8)
        # implicit differentiation of g(x, theta(pi), pi) = 0: dtheta/dpi = dg/dpi / (2 l)
        dth = ref.param_fd("ik", pose)
        assert np.allclose(dth, dg / (2 * (ref.offsets + theta))[:, None], atol=1e-8)


def test_param_fd_indicator_jacobi(fourrpr):
    """dF_S/dpi = F_S tr(J_S^-1 dJ_S/dpi) (Jacobi's formula) from the two param_fd outputs."""
    robot, ref = fourrpr
    pose = ref.random_configurations(1, np.random.default_rng(5))[0]
    djac = ref.param_fd("closure_jacobian_pose", pose)
    assert djac.shape == (robot.m, ref.n_pose, len(ref.params))
    jac = ref.closure_jacobian_pose(pose)
    for subset in ref.subsets():
        s = list(subset)
        f = ref.indicator(pose, s)
        inv = np.linalg.inv(jac[s])
        expect = [f * np.trace(inv @ djac[s, :, p]) for p in range(len(ref.params))]
        assert np.allclose(ref.param_fd("indicator", pose, s), expect, atol=1e-8)
    with pytest.raises(ValueError):
        ref.param_fd("fk", pose)


# ----------------------------------------------------------------------------- sampling
def test_random_configurations_and_parameters(case):
    robot, ref, poses = case
    assert poses.shape == (N_POSES, ref.n_pose)
    lin, ang = (0.08, 0.4) if robot.space == "planar" else (0.05, 0.15)
    span = np.array([lin] * robot.dim + [ang] * (ref.n_pose - robot.dim))
    assert np.all(np.abs(poses - np.array(robot.home_pose)) <= span)
    for pose in poses:
        theta = ref.ik(pose)
        for leg, t in zip(robot.legs, theta, strict=True):
            assert leg.stroke[0] + 0.01 <= t <= leg.stroke[1] - 0.01
        assert ref.subset_quality(pose) >= 1e-3
    p = ref.random_parameters(np.random.default_rng(1), scale=1e-3)
    assert p.shape == robot.nominal_vector().shape
    assert np.all(np.abs(p - robot.nominal_vector()) <= 1e-3) and np.any(p != ref.params)
