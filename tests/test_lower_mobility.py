"""Lower-mobility RA-PKM (issue 8): passive constraint rows h(x) = 0 besides the legs' g.

robots/3rps4.yaml: a 3-RPS (each base revolute keeps its leg in a plane: three rows h) with a
fourth, redundant U-P-S leg; dof = 6 - rank H = 3. Every number is checked against the Pinocchio
reference, whose R-P-S legs are real revolute-prismatic-spherical chains: its mobility and its
scheme rates come from the full-chain constraint Jacobian, where the planes are those of the
revolute joints, never from the formula (B - A) . n.
"""

from __future__ import annotations

import json
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from conftest import ROOT

from mrpgen import description as D
from mrpgen.codegen.build import generate
from mrpgen.errors import RobotFileError
from mrpgen.package import c_library, load_package
from mrpgen.reference import calibration_ref
from mrpgen.reference.pinocchio_ref import PinocchioReference
from mrpgen.verify import compare

ROBOT = ROOT / "robots" / "3rps4.yaml"
BAD = ROOT / "tests" / "bad_robots"


@pytest.fixture(scope="module")
def setup():
    robot = D.load(ROBOT)
    return robot, load_package(ROOT / "generated" / robot.name), PinocchioReference(robot)


def _mobility(ref, q) -> int:
    """nv - rank of the full-chain constraint Jacobian (Pinocchio's joints only)."""
    return ref.model.nv - np.linalg.matrix_rank(ref.constraint_jacobian(q), 1e-9)


def test_dof_from_rank(setup):
    robot, pkg, ref = setup
    rows = D.constraint_rows(robot, robot.home_pose)
    assert robot.npassive == 3 and np.linalg.matrix_rank(rows, 1e-7) == 3
    assert robot.dof == pkg.DOF == 6 - 3 and pkg.NPASSIVE == 3
    # independent: the Pinocchio chains (revolute, prismatic, spherical; U-P-S) at home and at
    # random configurations; with all actuated joints locked as well nothing moves
    poses = [np.array(robot.home_pose)] + list(ref.random_configurations(3,
                                                                         np.random.default_rng(2)))
    for x in poses:
        q = ref.leg_joint_configuration(x)
        assert np.abs(ref.constraint_residual(q)).max() < 1e-12
        assert _mobility(ref, q) == 3
        lock = np.zeros((robot.m, ref.model.nv))
        lock[range(robot.m), ref.actuator_index] = 1.0
        jac = np.vstack([ref.constraint_jacobian(q), lock])
        assert np.linalg.matrix_rank(jac, 1e-9) == ref.model.nv


def _sweep(ref, sc, theta0, stop, n):
    """Pinocchio trace of scheme sc: the locked readings held, the driver from theta0 to stop in
    n steps, each pose by the reference's Newton FK from the previous one: (driver readings,
    poses, readings of every actuator)."""
    legs = [*sc.locked, sc.driver]
    drive = np.linspace(theta0[sc.driver], stop, n)
    x, poses, readings = np.array(ref.robot.home_pose, dtype=float), [], []
    for t in drive:
        th = theta0.copy()
        th[sc.driver] = t
        x, status = ref.fk(th, legs, x)
        assert status == "ok"
        poses.append(x)
        readings.append(ref.ik(x))
    return drive, np.array(poses), np.array(readings)


def _extremum(ref, sc, theta0, lo, hi, i):
    """Golden-section search of the watched reading along the Pinocchio curve: (driver, x, th_i)
    at the reversal, bracketed by driver readings lo, hi."""
    legs = [*sc.locked, sc.driver]
    x0 = _sweep(ref, sc, theta0, lo, 2)[1][-1]

    def at(t):
        th = theta0.copy()
        th[sc.driver] = t
        x, status = ref.fk(th, legs, x0)
        assert status == "ok"
        return x, ref.ik(x)[i]

    sign = 1.0 if at(0.5 * (lo + hi))[1] > at(lo)[1] else -1.0  # a maximum or a minimum
    r = (math.sqrt(5.0) - 1.0) / 2.0
    for _ in range(80):
        a, b = hi - r * (hi - lo), lo + r * (hi - lo)
        if sign * at(a)[1] > sign * at(b)[1]:
            hi = b
        else:
            lo = a
    x, value = at(0.5 * (lo + hi))
    return 0.5 * (lo + hi), x, value


# scheme: (driver reading to sweep to): reversals found on the nominal curves from home
REVERSALS = {4: 0.6, 3: 0.45, 11: 0.61}


@pytest.mark.parametrize("s", sorted(REVERSALS))
def test_indicator_zero_is_reversal(setup, s):
    """Along a Pinocchio trace the watched reading turns back exactly where the generated
    indicator of locked + watched changes sign, and the generated MRP locator (Python and C)
    finds that reversal: its reading and pose agree with a golden-section search on the trace."""
    robot, pkg, ref = setup
    sc = pkg.SCHEMES[s]
    i, si = sc.passive[0], sc.indicators[0]
    theta0 = ref.ik(robot.home_pose)
    drive, poses, readings = _sweep(ref, sc, theta0, REVERSALS[s], 120)
    rate = np.diff(readings[:, i])
    turns = np.flatnonzero(np.sign(rate[1:]) != np.sign(rate[:-1]))
    F = np.array([pkg.indicators(x)[si] for x in poses])
    zeros = np.flatnonzero(np.sign(F[1:]) != np.sign(F[:-1]))
    assert len(turns) == 1 and len(zeros) == 1, (turns, zeros)
    assert zeros[0] in (turns[0], turns[0] + 1)  # the same step of the sweep
    # the driver's own indicator stays away from zero along the sweep (a regular scheme)
    Fj = np.array([pkg.indicators(x)[sc.driver_subset] for x in poses])
    assert np.all(np.sign(Fj) == np.sign(Fj[0]))
    t_star, x_star, th_star = _extremum(ref, sc, theta0, drive[turns[0]], drive[turns[0] + 2], i)
    for impl in (pkg, c_library(pkg)):
        res = impl.mrp(s, theta0, guess=poses[turns[0] + 1])
        assert res.status == 0
        assert abs(res.theta[i] - th_star) < 1e-9
        assert abs(res.theta[sc.driver] - t_star) < 1e-5
        assert np.abs(res.x - x_star).max() < 1e-5
        assert np.abs(pkg.closure(res.x, res.theta)).max() < 1e-12  # legs and planes closed
        assert np.abs(ref.passive_residual(res.x)).max() < 1e-12
        # the full-chain rate of the watched actuator vanishes there
        rates = ref.scheme_rates(res.x, list(sc.locked), sc.driver)
        assert abs(rates[i]) < 1e-8 * np.abs(rates).max()


def test_fk_matches_pinocchio(setup):
    robot, pkg, ref = setup
    c = c_library(pkg)
    rng = np.random.default_rng(5)
    for x in ref.random_configurations(6, rng):
        th = ref.ik(x)
        for s in pkg.SUBSETS:
            guess = x + rng.uniform(-0.01, 0.01, 6)
            xr, status = ref.fk(th, list(s), guess)
            assert status == "ok" and np.abs(xr - x).max() < 1e-10
            for impl in (pkg, c):
                res = impl.fk(th, list(s), guess)
                assert res.status == 0 and np.abs(res.x - xr).max() < 1e-10
    # FK closes the passive constraints: a pose off them is never returned
    assert np.abs(ref.passive_residual(pkg.fk(th, [0, 1, 3], robot.home_pose).x)).max() < 1e-13


def test_gradients_against_finite_differences(setup):
    robot, pkg, ref = setup
    rng = np.random.default_rng(7)
    x = ref.random_configurations(1, rng)[0]
    h = 1e-6
    for si, s in enumerate(pkg.SUBSETS):
        F, gx, gp = pkg.indicators_gradient(si, x)
        fd_x = [(ref.indicator(x + h * e, s) - ref.indicator(x - h * e, s)) / (2 * h)
                for e in np.eye(6)]
        fd_p = ref.param_fd("indicator", x, s)
        scale = abs(F[si]) + np.abs(fd_x).max()
        assert np.abs(gx - fd_x).max() < 1e-7 * scale
        assert np.abs(gp - fd_p).max() < 1e-7 * scale
    jp = pkg.jacobian_params(x, ref.ik(x)).reshape(robot.m + robot.npassive, -1)
    assert np.abs(jp - ref.param_fd("closure_residual", x, ref.ik(x))).max() < 1e-8
    # MRP sensitivities dtheta/dparams (implicit differentiation) against re-located MRPs
    sc = pkg.SCHEMES[4]
    theta0 = ref.ik(robot.home_pose)
    guess = _sweep(ref, sc, theta0, 0.6, 120)[1][100]
    res = pkg.mrp(4, theta0, guess=guess)
    assert res.status == 0
    for p in range(len(robot.parameters)):
        e = np.zeros(len(robot.parameters))
        e[p] = 1e-6
        up = pkg.mrp(4, theta0, guess=res.x, params=robot.nominal_vector() + e)
        dn = pkg.mrp(4, theta0, guess=res.x, params=robot.nominal_vector() - e)
        fd = (up.theta - dn.theta) / 2e-6
        assert np.abs(res.dtheta_dparams[:, p] - fd).max() < 1e-6, robot.parameters[p].name
    # and against MRPs located on rebuilt Pinocchio models only (no generated code)
    fd = calibration_ref.sensitivities(robot, robot.nominal_vector(), sc.locked, sc.passive[0],
                                       theta0, res.x)
    assert np.abs(res.dtheta_dparams - fd).max() < 1e-6 * max(1.0, np.abs(fd).max())


PASSIVE_LEGS = """passive_legs:
  - {name: rod5, base: A5, platform: B5, joints: [S, S], length: ROD}
"""


def test_passive_rod_through_the_pipeline(tmp_path, monkeypatch):
    """A passive S-S rod (no actuator) adds a row: dof 2, rho 2; the generated code against a
    Pinocchio model in which the rod is a U-S chain of that length."""
    text = ROBOT.read_text()
    text = text.replace("dof: 3", "dof: 2").replace("  b4y: {nominal: 0.129904, unit: m}\n",
                                                    "  b4y: {nominal: 0.129904, unit: m}\n"
                                                    "  ROD: 0.43\n")
    text = text.replace("  A4: [a4x, a4y, 0]\n", "  A4: [a4x, a4y, 0]\n  A5: [-0.25, 0.2, 0]\n")
    text = text.replace("  B4: [b4x, b4y, 0]\n", "  B4: [b4x, b4y, 0]\n  B5: [-0.1, 0.05, 0]\n")
    home = np.array([0.0, 0.0, 0.4, 0, 0, 0])
    rod = float(np.linalg.norm(home[:3] + [-0.1, 0.05, 0] - np.array([-0.25, 0.2, 0])))
    text = text.replace("  ROD: 0.43", f"  ROD: {rod!r}").replace("\nhome:",
                                                                 PASSIVE_LEGS + "\nhome:")
    path = tmp_path / "rod.yaml"
    path.write_text(text)
    robot = D.load(path)
    assert (robot.dof, robot.m, robot.npassive, robot.rho) == (2, 4, 4, 2)
    ref = PinocchioReference(robot)
    assert _mobility(ref, ref.leg_joint_configuration(robot.home_pose)) == 2
    monkeypatch.chdir(tmp_path)
    out = tmp_path / "gen"
    result = generate("rod.yaml")
    out.mkdir()
    for name, body in result.files.items():
        (out / name).write_text(body)
    rep = compare(robot, load_package(out), samples=6, seed=1, fd_groups=2)
    assert not rep.failures(), rep.failures()
    assert rep.errors["python"]["rate at indicator zero (relative)"] < 1e-8


def test_bad_lower_mobility_files_one_line():
    files = sorted(BAD.glob("lowmob_*.yaml"))
    assert len(files) >= 10
    for path in files:
        with pytest.raises(RobotFileError) as info:
            D.load(path)
        msg = str(info.value)
        assert msg.startswith(str(path)) and "\n" not in msg, msg
    res = subprocess.run([sys.executable, "-m", "mrpgen.cli", "build",
                          str(BAD / "lowmob_dof_mismatch.yaml"), "-o", "/nonexistent/never"],
                         capture_output=True, text=True, cwd=ROOT)
    assert res.returncode == 2 and res.stderr.count("\n") == 1, res.stderr
    assert "declared dof 4 but the mobility at the home pose is 3" in res.stderr


PRS_LEGS = """  - {name: leg1, base: A1, platform: B1, joints: [P, R, S], actuated: 1,
     direction: [0, 0, 1], axis: [-1, 0, 0], length: 0.25, actuator: theta1, offset: L1}
  - {name: leg2, base: A2, platform: B2, joints: [P, R, S], actuated: 1,
     direction: [0, 0, 1], axis: [0.5, -sqrt(3)/2, 0], length: 0.25, actuator: theta2,
     offset: L2}
  - {name: leg3, base: A3, platform: B3, joints: [P, R, S], actuated: 1,
     direction: [0, 0, 1], axis: [0.5, sqrt(3)/2, 0], length: 0.25, actuator: theta3,
     offset: L3}
"""


def test_3prs_with_a_redundant_leg(tmp_path, monkeypatch):
    """3-PRS + U-P-S (vertical sliders, a revolute on each slider keeps its link in a plane):
    the same plane rows as the R-P-S legs; the generated code against a Pinocchio model with
    prismatic-revolute-spherical chains (its mobility 3 from the joints)."""
    text = ROBOT.read_text()
    legs = text[text.index("  - {name: leg1"):text.index("  - {name: leg4")]
    text = text.replace(legs, PRS_LEGS).replace("name: threerps4", "name: threeprs4")
    text = text.replace("  pose: [0, 0, 0.4, 0, 0, 0]", "  pose: [0, 0, 0.4, 0, 0, 0]\n"
                        "  theta: {theta1: 0.2, theta2: 0.2, theta3: 0.2}")
    path = tmp_path / "prs.yaml"
    path.write_text(text)
    robot = D.load(path)
    assert robot.dof == 3 and robot.npassive == 3 and robot.legs[0].kind == "slider"
    assert robot.constraints[0].kind == "plane" and robot.constraints[0].leg == "leg1"
    x = np.array(robot.home_pose) + [0.01, 0.0, 0.0, 0, 0, 0]  # off the plane of leg 1 by 1 cm
    assert abs(D.constraint_residuals(robot, x)[0] + 0.01) < 1e-12
    ref = PinocchioReference(robot)
    assert _mobility(ref, ref.leg_joint_configuration(robot.home_pose)) == 3
    monkeypatch.chdir(tmp_path)
    out = tmp_path / "gen"
    out.mkdir()
    for name, body in generate("prs.yaml").files.items():
        (out / name).write_text(body)
    rep = compare(robot, load_package(out), samples=6, seed=1, fd_groups=2)
    assert not rep.failures(), rep.failures()
    assert rep.errors["c"]["scheme rates (relative)"] < 1e-8


def test_self_calibration_from_the_pinocchio_plant(tmp_path):
    """simulate (the Pinocchio plant: nominal + 1 mm on every parameter, MRPs found by sweeping
    its full-chain kinematics, encoders quantised to dx = 1e-5 m) -> calibrate (generated C
    driver): full rank, the estimate within 4 sigma of the plant's true parameters and far
    closer to them than the nominal values."""
    dx = 1e-5
    data = tmp_path / "mrp.csv"

    def run(*args):
        res = subprocess.run([sys.executable, "-m", "mrpgen.cli", *map(str, args)],
                             capture_output=True, text=True, cwd=ROOT)
        assert res.returncode == 0, res.stderr
        return res

    run("simulate", ROBOT, "--dx", dx, "--mrps", 30, "--seed", 0, "-o", data)
    plant = json.loads(Path(f"{data}.plant.json").read_text())
    robot = D.load(ROBOT)
    true = np.array([plant["parameters"][n] for n in robot.parameter_names])
    out = json.loads(run("calibrate", ROBOT, data, "--engine", "c", "--dx", dx,
                         "--json").stdout)
    assert out["status"] == "converged" and out["rank"] == len(true)
    assert out["records_used"] >= 20
    est = np.array([out["parameters"][n] for n in robot.parameter_names])
    sigma = np.array([out["sigma"][n] for n in robot.parameter_names])
    err = np.abs(est - true)
    assert np.all(err <= 4 * sigma + dx), dict(zip(robot.parameter_names, err / sigma))
    start = np.abs(robot.nominal_vector() - true)
    assert err.mean() < 0.25 * start.mean(), (err.mean(), start.mean())
    print(f"\nthreerps4: {out['records_used']} MRPs, rank {out['rank']}, mean |error| "
          f"{err.mean():.3g} m (nominal {start.mean():.3g} m), max error/sigma "
          f"{(err / sigma).max():.2f}")
