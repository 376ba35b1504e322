"""The Pinocchio reference on crank and slider legs and point platforms, against closed forms.

Robots: robots/4rrr.yaml (planar frame, four R-R-R), robots/fivebar3.yaml (planar point
platform, three R-R-R), tests/data/mixed4.yaml (planar frame: R-P-R, R-R-R, two P-R-R),
tests/data/delta4.yaml (spatial point platform: R-U-S, R-S-S, P-U-S, P-S-S) and
tests/data/rus7.yaml (spatial frame: five R-U-S/R-S-S cranks, two P-U-S sliders).

Closed forms, derived by hand here (nothing of the reference and nothing of the description's
numeric helpers):

* elbow: crank E = A + Rot(n, q) c (Rodrigues; planar n = z), slider E = A + q u, q = offset +
  theta; closure g = -beta (|B - E|^2 - d^2), B = p + R b (point platform: R = I); a prismatic
  leg (beta = -1) has E = A and d = offset + theta;
* planar R-R-R inverse kinematics by the cosine law: with D = B - A = rho (cos b, sin b) and the
  crank c = a (cos c0, sin c0), the elbow angle q + c0 = b +- gamma, cos gamma = (a^2 + rho^2 -
  d^2) / (2 a rho); d(|B - E|^2)/dq = -2 a rho sin(b - q - c0), positive at b + gamma: the root
  b + gamma is branch +1, b - gamma branch -1;
* spatial crank IK: E - A = n (n.c) + cos q c_perp + sin q (n x c); with D' = B - A - n (n.c),
  D'.c_perp cos q + D'.(n x c) sin q = (|D'|^2 + |c_perp|^2 - d^2) / 2 (the same phase form);
  slider IK: q = D.u +- sqrt((D.u)^2 - |D|^2 + d^2), the + root branch +1;
* dg/dtheta = 2 beta (B - E) . dE/dq with dE/dq = n x (E - A) (crank), u (slider);
  dg/dx = -2 beta (B - E)^T [I, dR/dangles b];
* five-bar forward kinematics: the point P on the circles |P - E_i| = d_i, |P - E_j| = d_j
  (intersection of two circles);
* rates of a scheme (locked l, driver j): r_l xdot = 0, r_k xdot + g_theta,k thetadot_k = 0, so
  thetadot_i = (g_theta,j / g_theta,i) det[r_l; r_i] / det[r_l; r_j] (for prismatic legs
  g_theta = -2 l, the identity of tests/test_reference.py).
"""

from __future__ import annotations

import itertools
import math
from pathlib import Path

import numpy as np
import pytest
from test_reference import central

from mrpgen import description as d
from mrpgen import expr as ex
from mrpgen.reference.pinocchio_ref import PinocchioReference

ROOT = Path(__file__).resolve().parents[1]
ROBOTS = {"4rrr": ROOT / "robots" / "4rrr.yaml", "fivebar3": ROOT / "robots" / "fivebar3.yaml",
          "mixed4": ROOT / "tests" / "data" / "mixed4.yaml",
          "delta4": ROOT / "tests" / "data" / "delta4.yaml",
          "rus7": ROOT / "tests" / "data" / "rus7.yaml"}
N_POSES = 12
#: worst differences found, printed by the last test (for the report)
WORST: dict[str, float] = {}


def note(name: str, err: float) -> None:
    WORST[name] = max(WORST.get(name, 0.0), float(err))


@pytest.fixture(scope="module", params=sorted(ROBOTS))
def case(request):
    """(robot, reference at perturbed parameters, random valid poses)."""
    robot = d.load(ROBOTS[request.param])
    nominal = PinocchioReference(robot)
    rng = np.random.default_rng(11)
    ref = PinocchioReference(robot, nominal.random_parameters(rng))
    return robot, ref, ref.random_configurations(N_POSES, rng)


def load(name):
    robot = d.load(ROBOTS[name])
    return robot, PinocchioReference(robot)


# ----------------------------------------------------------------------------- closed forms
def rotation(robot, pose) -> np.ndarray:
    """Platform rotation (3x3): R(phi), Rz(yaw) Ry(pitch) Rx(roll), or I for a point platform."""
    if robot.platform_type == "point":
        return np.eye(3)
    if robot.space == "planar":
        c, s = math.cos(pose[2]), math.sin(pose[2])
        return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1.0]])
    r, p, y = pose[3:6]
    rx = np.array([[1, 0, 0], [0, math.cos(r), -math.sin(r)], [0, math.sin(r), math.cos(r)]])
    ry = np.array([[math.cos(p), 0, math.sin(p)], [0, 1, 0], [-math.sin(p), 0, math.cos(p)]])
    rz = np.array([[math.cos(y), -math.sin(y), 0], [math.sin(y), math.cos(y), 0], [0, 0, 1]])
    return rz @ ry @ rx


def p3(v) -> np.ndarray:
    v = np.asarray(v, dtype=float)
    return np.append(v, 0.0) if len(v) == 2 else v


def leg_geometry(robot, leg, params):
    """(A, kind data, d, offset) of a leg from the description's expressions."""
    env = robot.values(params)
    a = p3(robot.base_point(leg.base, params))
    off = ex.evaluate(leg.offset, env)
    if leg.kind == "prismatic":
        return a, ("prismatic",), math.nan, off
    if leg.kind == "crank":
        c = p3([ex.evaluate(e, env) for e in leg.crank])
        n = (np.array([0, 0, 1.0]) if robot.space == "planar"
             else np.array([ex.evaluate(e, env) for e in leg.axis]))
        return a, ("crank", c, n / np.linalg.norm(n)), ex.evaluate(leg.length, env), off
    u = p3([ex.evaluate(e, env) for e in leg.direction])
    return a, ("slider", u / np.linalg.norm(u)), ex.evaluate(leg.length, env), off


def rodrigues(n, c, q):
    return c * math.cos(q) + np.cross(n, c) * math.sin(q) + n * (n @ c) * (1 - math.cos(q))


def elbow(robot, leg, theta, params):
    """E(theta) and dE/dtheta in closed form."""
    a, geo, _, off = leg_geometry(robot, leg, params)
    q = off + theta
    if geo[0] == "prismatic":
        return a, np.zeros(3)
    if geo[0] == "crank":
        turned = rodrigues(geo[2], geo[1], q)
        return a + turned, np.cross(geo[2], turned)
    return a + q * geo[1], geo[1]


def platform_point(robot, leg, pose, params):
    pose = np.asarray(pose, dtype=float)
    return p3(pose[:robot.dim]) + rotation(robot, pose) @ p3(robot.platform_point(leg.platform,
                                                                                   params))


def closure(robot, pose, theta, params):
    out = []
    for k, leg in enumerate(robot.legs):
        e, _ = elbow(robot, leg, theta[k], params)
        v = platform_point(robot, leg, pose, params) - e
        _, geo, dist, off = leg_geometry(robot, leg, params)
        dist = off + theta[k] if geo[0] == "prismatic" else dist
        out.append(-leg.branch * (v @ v - dist * dist))
    return np.array(out)


def wrap(t, centre):
    t = centre + math.remainder(t - centre, 2 * math.pi)
    return t + 2 * math.pi if t <= centre - math.pi else t


def ik_closed_form(robot, pose, params) -> np.ndarray:
    out = []
    for leg in robot.legs:
        a, geo, dist, off = leg_geometry(robot, leg, params)
        b = platform_point(robot, leg, pose, params)
        if geo[0] == "prismatic":
            out.append(np.linalg.norm(b - a) - off)
            continue
        if geo[0] == "slider":
            D = b - a
            du = D @ geo[1]
            q = du + leg.branch * math.sqrt(du * du - D @ D + dist * dist)
            out.append(q - off)
            continue
        c, n = geo[1], geo[2]
        if robot.space == "planar":  # the cosine law
            D = b - a
            rho, beta = math.hypot(D[0], D[1]), math.atan2(D[1], D[0])
            crank = math.hypot(c[0], c[1])
            gamma = math.acos((crank**2 + rho**2 - dist**2) / (2 * crank * rho))
            q = beta + leg.branch * gamma - math.atan2(c[1], c[0])
        else:
            axial = n * (n @ c)
            perp, side = c - axial, np.cross(n, c)
            D = b - a - axial
            s = 0.5 * (D @ D + perp @ perp - dist * dist)
            cu, cv = D @ perp, D @ side
            rho, psi = math.hypot(cu, cv), math.atan2(cv, cu)
            # h(q) = const - 2 rho cos(q - psi): dh/dq = 2 rho sin(q - psi) > 0 at psi + alpha
            q = psi + leg.branch * math.acos(s / rho)
        out.append(wrap(q - off, leg.centre))
    return np.array(out)


def jacobians_closed_form(robot, pose, theta, params):
    """(dg/dx, diag dg/dtheta) in closed form."""
    pose = np.asarray(pose, dtype=float)
    rot = rotation(robot, pose)
    rows, diag = [], []
    for k, leg in enumerate(robot.legs):
        e, de = elbow(robot, leg, theta[k], params)
        v = platform_point(robot, leg, pose, params) - e
        off = leg_geometry(robot, leg, params)[3]
        diag.append(-2 * (off + theta[k]) if leg.kind == "prismatic" else 2 * leg.branch * v @ de)
        b = p3(robot.platform_point(leg.platform, params))
        lin = -2 * leg.branch * v[:robot.dim]
        if robot.platform_type == "point":
            rows.append(lin)
        elif robot.space == "planar":
            rows.append([*lin, -2 * leg.branch * v @ np.cross([0, 0, 1.0], rot @ b)])
        else:  # dR/d(euler) b by central differences of the closed-form rotation
            ang = []
            for j in range(3, 6):
                h = np.zeros(6)
                h[j] = 1e-7
                db = (rotation(robot, pose + h) - rotation(robot, pose - h)) @ b / 2e-7
                ang.append(-2 * leg.branch * v @ db)
            rows.append([*lin, *ang])
    return np.array(rows), np.array(diag)


# ----------------------------------------------------------------------------- loading
def test_robots_load_and_close_at_home():
    for name in ROBOTS:
        robot, ref = load(name)
        home = np.array(robot.home_pose)
        assert robot.home_theta and any(leg.kind != "prismatic" for leg in robot.legs)
        np.testing.assert_allclose(ref.ik(home), robot.home_theta, rtol=0, atol=1e-14)
        assert np.abs(ref.closure_residual(home, robot.home_theta)).max() < 1e-15
        per_leg = 3 if robot.space == "planar" else 6
        assert ref.model.nq == ref.model.nv == ref.n_pose + robot.m * per_leg
    kinds = {tuple(leg.joints) for n in ROBOTS for leg in d.load(ROBOTS[n]).legs}
    assert kinds == {("R", "U", "S"), ("R", "S", "S"), ("P", "U", "S"), ("P", "S", "S"),
                     ("R", "R", "R"), ("P", "R", "R"), ("R", "P", "R")}


# ----------------------------------------------------------------------------- scalar closure
def test_closure_and_jacobians_closed_form(case):
    robot, ref, poses = case
    rng = np.random.default_rng(2)
    for pose in poses:
        theta = ref.ik(pose) + rng.uniform(-0.01, 0.01, robot.m)  # off the closure too
        err = np.abs(ref.closure_residual(pose, theta) - closure(robot, pose, theta, ref.params))
        note(f"{robot.name} closure", err.max())
        rows, diag = jacobians_closed_form(robot, pose, theta, ref.params)
        note(f"{robot.name} dg/dx", np.abs(ref.closure_jacobian_pose(pose, theta) - rows).max())
        jt = ref.closure_jacobian_theta(pose, theta)
        note(f"{robot.name} dg/dtheta", np.abs(jt - np.diag(diag)).max())
    assert WORST[f"{robot.name} closure"] < 1e-15
    assert WORST[f"{robot.name} dg/dx"] < (1e-14 if robot.space == "planar"
                                           or robot.platform_type == "point" else 1e-8)
    assert WORST[f"{robot.name} dg/dtheta"] < 1e-15


def test_closure_matches_description_helper(case):
    """The description's validation helper and the reference agree (g = -beta * residual)."""
    robot, ref, poses = case
    for pose in poses[:4]:
        theta = ref.ik(pose) + 0.01
        beta = np.array([leg.branch for leg in robot.legs])
        np.testing.assert_allclose(ref.closure_residual(pose, theta),
                                   -beta * d.distance_residuals(robot, pose, theta, ref.params),
                                   rtol=0, atol=1e-15)


def test_jacobians_vs_fd(case):
    robot, ref, poses = case
    for pose in poses:
        theta = ref.ik(pose) + 0.01
        fd = central(lambda x, th=theta: ref.closure_residual(x, th), pose)
        note(f"{robot.name} dg/dx vs FD", np.abs(ref.closure_jacobian_pose(pose, theta) - fd).max())
        fd_t = central(lambda t, x=pose: ref.closure_residual(x, t), theta)
        note(f"{robot.name} dg/dtheta vs FD",
             np.abs(ref.closure_jacobian_theta(pose, theta) - fd_t).max())
    assert WORST[f"{robot.name} dg/dx vs FD"] < 1e-9
    assert WORST[f"{robot.name} dg/dtheta vs FD"] < 1e-9


def test_ik_closed_form_branch_and_range(case):
    """IK = the closed form on the leg's branch; dg/dtheta < 0 there (home branch); crank
    readings in (centre - pi, centre + pi]; the closure vanishes."""
    robot, ref, poses = case
    for pose in poses:
        theta = ref.ik(pose)
        note(f"{robot.name} ik", np.abs(theta - ik_closed_form(robot, pose, ref.params)).max())
        assert np.abs(ref.closure_residual(pose, theta)).max() < 1e-15
        assert np.all(np.diag(ref.closure_jacobian_theta(pose, theta)) < 0)
        for leg, t in zip(robot.legs, theta, strict=True):
            if leg.kind == "crank":
                assert leg.centre - math.pi < t <= leg.centre + math.pi
    assert WORST[f"{robot.name} ik"] < 1e-13


def test_ik_angle_range_under_full_turns():
    """A crank offset shifted by a full turn gives the same machine: same readings (wrapped into
    the range about the centre), not readings shifted by 2 pi."""
    for name in ("4rrr", "fivebar3", "delta4"):
        robot, ref = load(name)
        leg = next(k for k, lg in enumerate(robot.legs) if lg.kind == "crank"
                   and ex.names_in(lg.offset))
        par = next(iter(ex.names_in(robot.legs[leg].offset)))
        home = np.array(robot.home_pose)
        for turns in (1, -2):
            shifted = PinocchioReference(robot, {par: robot.nominal()[par] + turns * 2 * math.pi})
            np.testing.assert_allclose(shifted.ik(home), ref.ik(home), rtol=0, atol=1e-12)


def test_unreachable_leg_is_nan():
    robot, ref = load("fivebar3")
    theta = ref.ik([0.2, 0.9])  # 0.4 m above arm 3's base: beyond crank + link of arms 1, 2
    assert np.isnan(theta[0]) and np.isnan(theta[1])


def test_other_branch_is_the_other_root():
    """Flipping a leg's branch picks the cosine law's other root (same pose, same closure)."""
    import dataclasses

    robot, ref = load("4rrr")
    flipped = dataclasses.replace(robot, legs=tuple(dataclasses.replace(leg, branch=-leg.branch)
                                                    for leg in robot.legs))
    other = PinocchioReference(flipped)
    pose = np.array(robot.home_pose) + [0.01, -0.02, 0.05]
    theta = other.ik(pose)
    np.testing.assert_allclose(theta, ik_closed_form(flipped, pose, other.params), atol=1e-13)
    assert np.all(np.abs(theta - ref.ik(pose)) > 0.1)
    assert np.abs(other.closure_residual(pose, theta)).max() < 1e-15
    assert np.all(np.diag(other.closure_jacobian_theta(pose, theta)) < 0)


# ----------------------------------------------------------------------------- forward kinematics
def test_fivebar_fk_is_the_circle_intersection():
    robot, ref = load("fivebar3")
    poses = ref.random_configurations(10, np.random.default_rng(4))
    for pose in poses:
        theta = ref.ik(pose)
        for i, j in itertools.combinations(range(3), 2):
            ei, _ = elbow(robot, robot.legs[i], theta[i], None)
            ej, _ = elbow(robot, robot.legs[j], theta[j], None)
            di, dj = (leg_geometry(robot, robot.legs[k], None)[2] for k in (i, j))
            # circle intersection: along the centre line at distance t from E_i, offset h
            w = (ej - ei)[:2]
            dist = np.linalg.norm(w)
            t = (di**2 - dj**2 + dist**2) / (2 * dist)
            h = math.sqrt(di**2 - t**2)
            mid, perp = ei[:2] + t * w / dist, np.array([-w[1], w[0]]) / dist
            cands = [mid + h * perp, mid - h * perp]
            found, status = ref.fk(theta, [i, j], pose + [0.004, -0.003])
            assert status == "ok"
            best = min(cands, key=lambda c: np.linalg.norm(c - found))
            note("fivebar3 fk vs circle intersection", np.abs(found - best).max())
            note("fivebar3 fk vs pose", np.abs(found - pose).max())
    assert WORST["fivebar3 fk vs circle intersection"] < 1e-14
    assert WORST["fivebar3 fk vs pose"] < 1e-13


def test_fk_roundtrip_every_subset(case):
    robot, ref, poses = case
    rng = np.random.default_rng(7)
    lin, ang = (0.005, 0.01)
    span = np.array([lin] * robot.dim + [ang] * (ref.n_pose - robot.dim))
    for pose in poses:
        theta = ref.ik(pose)
        rows = ref.closure_jacobian_pose(pose)
        for subset in ref.subsets():
            found, status = ref.fk(theta, subset, pose + rng.uniform(-1, 1, ref.n_pose) * span)
            assert status == "ok"
            # as mrpgen verify: a nearly singular subset may have another assembly mode within
            # the guess's reach; only regular subsets must return the pose itself
            unit = rows[list(subset)] / np.linalg.norm(rows[list(subset)], axis=1)[:, None]
            if np.linalg.svd(unit, compute_uv=False)[-1] >= 0.02:
                note(f"{robot.name} fk", np.abs(found - pose).max())
            else:
                assert np.abs(ref.closure_residual(found, theta)[list(subset)]).max() < 1e-14
    assert WORST[f"{robot.name} fk"] < 1e-10


# ----------------------------------------------------------------------------- full chains
def test_full_chain_constraint(case):
    robot, ref, poses = case
    for pose in poses:
        q = ref.leg_joint_configuration(pose)
        note(f"{robot.name} chain residual", np.abs(ref.constraint_residual(q)).max())
        np.testing.assert_allclose(q[ref.actuator_index], ref.ik(pose), atol=1e-14)
        jac = ref.constraint_jacobian(q)
        note(f"{robot.name} chain jacobian vs FD",
             np.abs(jac - central(ref.constraint_residual, q)).max())
        sv = np.linalg.svd(jac, compute_uv=False)
        assert jac.shape[1] - jac.shape[0] == robot.dof and sv[-1] > 1e-6 * sv[0]
    assert WORST[f"{robot.name} chain residual"] < 1e-13
    assert WORST[f"{robot.name} chain jacobian vs FD"] < 1e-8


def test_scheme_rates_identity(case):
    """thetadot_i = (g_theta,j / g_theta,i) det[r_l; r_i] / det[r_l; r_j]; the rates come from
    Pinocchio's constraint Jacobian of the full chains, the right side from the scalar rows."""
    robot, ref, poses = case
    for pose in poses[:4]:
        theta = ref.ik(pose)
        jac = ref.closure_jacobian_pose(pose)
        gt = np.diag(ref.closure_jacobian_theta(pose, theta))
        for locked in itertools.combinations(range(ref.m), ref.dof - 1):
            for driver in (j for j in range(ref.m) if j not in locked):
                rates = ref.scheme_rates(pose, list(locked), driver)
                den = np.linalg.det(jac[[*locked, driver]])
                expect = np.array([gt[driver] / gt[i] * np.linalg.det(jac[[*locked, i]]) / den
                                   for i in range(ref.m)])
                note(f"{robot.name} rates", np.abs(rates - expect).max()
                     / max(1.0, np.abs(expect).max()))
    assert WORST[f"{robot.name} rates"] < 1e-9


# ----------------------------------------------------------------------------- parameters
def test_param_fd_ik_is_implicit_derivative(case):
    """d theta / d pi = -(dg/dpi) / (dg/dtheta) at the closure (implicit differentiation)."""
    robot, ref, poses = case
    pose = poses[0]
    theta = ref.ik(pose)
    dg = ref.param_fd("closure_residual", pose, theta)
    dth = ref.param_fd("ik", pose)
    gt = np.diag(ref.closure_jacobian_theta(pose, theta))
    np.testing.assert_allclose(dth, -dg / gt[:, None], rtol=0, atol=1e-7)
    # the closed-form closure differentiated over parameters agrees
    fd = central(lambda p: closure(robot, pose, theta, p), ref.params)
    np.testing.assert_allclose(dg, fd, rtol=0, atol=1e-8)


def test_report_worst_differences(capsys):
    with capsys.disabled():
        print()
        for k, v in sorted(WORST.items()):
            print(f"  worst {k}: {v:.2e}")


def test_param_fd_indicator_jacobi():
    """dF_S/dpi = F_S tr(J_S^-1 dJ_S/dpi) (Jacobi's formula), both sides on rebuilt models (the
    rows at theta = ik(x; pi): total derivatives through the readings)."""
    robot, ref = load("4rrr")
    pose = ref.random_configurations(1, np.random.default_rng(5))[0]
    djac = ref.param_fd("closure_jacobian_pose", pose)
    jac = ref.closure_jacobian_pose(pose)
    for subset in ref.subsets():
        s = list(subset)
        f = ref.indicator(pose, s)
        inv = np.linalg.inv(jac[s])
        expect = [f * np.trace(inv @ djac[s, :, p]) for p in range(len(ref.params))]
        np.testing.assert_allclose(ref.param_fd("indicator", pose, s), expect, rtol=0, atol=1e-8)
