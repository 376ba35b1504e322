"""The simulated plant on robots with revolute actuators (R-R-R legs): MRP sweeps find the reversal
where the reference indicator vanishes.

fivebar3, arm 3 locked at theta3 = -1.5, arm 2 driven, arm 1 watched: with E3 fixed the point
P moves on the circle |P - E3| = d3, and theta1 is extremal where the two distal links 1 and 3
are collinear (r_1 parallel to r_3, F_{13} = 0). Closed form of the stretched one: |E1 - E3| =
d1 + d3, i.e. a1^2 + |E3|^2 - 2 a1 |E3| cos(q1 - angle(E3)) = (d1 + d3)^2 (A1 at the origin),
and P = E3 + d3 (E1 - E3) / (d1 + d3). (At the home reading of arm 3 the same MRP lies within
5 mrad of driver travel of the driver's own reversal; theta3 = -1.5 is well conditioned: the
normalised driver indicator is 0.72 there.)

4rrr, legs 1 and 3 locked, leg 2 driven, leg 4 watched: no closed form; the MRP is located on the
reference (Newton on {g_l = 0, F_{l+i} = 0}) and the plant's sweep must find it.
Revolute encoders read the joint angle; their resolution dx is in radians.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from mrpgen import description as d
from mrpgen.experiments.plant import Encoder, MrpRecord, Plant
from mrpgen.reference import calibration_ref
from mrpgen.reference.pinocchio_ref import PinocchioReference

ROOT = Path(__file__).resolve().parents[1]


def locate_mrp(ref, lock, theta_lock, passive, x):
    """The reference MRP (Newton on {g_l = 0, F_{l+i} = 0}, mrpgen.reference.calibration_ref)."""
    theta = np.zeros(ref.m)
    theta[list(lock)] = theta_lock
    return calibration_ref.mrp(ref, lock, passive, theta, x)[0]


@pytest.fixture(scope="module")
def fivebar():
    """(robot, lock, driver, passive, locked readings, MRP point, theta1 there)."""
    robot = d.load(ROOT / "robots" / "fivebar3.yaml")
    nom = robot.nominal()
    a1, a3, d1, d3 = nom["a1"], nom["a3"], nom["d1"], nom["d3"]
    th3 = -1.5
    e3 = np.array([nom["cx"], nom["cy"]]) + a3 * np.array([math.cos(th3), math.sin(th3)])
    r3, ang = float(np.linalg.norm(e3)), math.atan2(e3[1], e3[0])
    gamma = math.acos((a1**2 + r3**2 - (d1 + d3) ** 2) / (2 * a1 * r3))
    ref = PinocchioReference(robot)
    # of the two stretched configurations, the one on arm 1's assembly branch
    for q1 in (ang - gamma, ang + gamma):
        e1 = a1 * np.array([math.cos(q1), math.sin(q1)])
        P = e3 + d3 * (e1 - e3) / (d1 + d3)
        if abs(ref.ik(P)[0] - q1) < 1e-9:
            break
    else:
        raise AssertionError("no stretched configuration on the branch")
    return robot, (2,), 1, 0, [th3], P, q1


def test_fivebar_closed_form_is_an_indicator_zero(fivebar):
    robot, lock, driver, passive, th_lock, P, q1 = fivebar
    ref = PinocchioReference(robot)
    theta = ref.ik(P)
    assert theta[2] == pytest.approx(th_lock[0], abs=1e-14)
    assert all(leg.stroke[0] < t < leg.stroke[1] for leg, t in zip(robot.legs, theta))
    rows = ref.closure_jacobian_pose(P)
    assert abs(ref.indicator(P, [0, 2])) < 1e-15 * np.prod(np.linalg.norm(rows[[0, 2]], axis=1))
    assert abs(ref.scheme_rates(P, list(lock), driver)[passive]) < 1e-13
    x = locate_mrp(ref, lock, th_lock, passive, P + [0.003, -0.002])
    np.testing.assert_allclose(x, P, rtol=0, atol=1e-14)


@pytest.mark.parametrize("dx", [0.0, 1e-4])
def test_fivebar_sweep_finds_the_reversal(fivebar, dx):
    robot, lock, driver, passive, th_lock, P, q1 = fivebar
    plant = Plant(robot, None, Encoder(dx=dx, phase=0.3 * dx))
    start = P + np.array([0.002, 0.001])
    if dx == 0:
        rec = plant.sweep_mrp(dict(zip(lock, th_lock)), driver, passive, start, 0.03, 1e-4)
    else:
        rec = plant.mrp_events(dict(zip(lock, th_lock)), driver, passive, start, 0.2)
    assert isinstance(rec, MrpRecord), rec
    assert (rec.locked, rec.driver, rec.passive) == (("theta3",), "theta2", "theta1")
    ref = plant.ref
    if dx == 0:
        assert abs(rec.readings["theta1"] - q1) < 1e-13
        np.testing.assert_allclose(rec.pose, P, rtol=0, atol=1e-6)
        assert abs(ref.indicator(rec.pose, [0, 2])) < 1e-6
    else:
        # quantised in radians: the extremal count, the true extremum within half a count
        assert abs(rec.readings["theta1"] - q1) <= dx / 2 + 1e-12
        for name in robot.actuator_names:
            v = rec.readings[name] + 0.3 * dx
            assert abs(v / dx - round(v / dx)) < 1e-6, name
        np.testing.assert_allclose(rec.pose, P, rtol=0, atol=5e-3)
    # the dense sweep with a quantising encoder agrees with the event mode
    if dx > 0:
        dense = plant.sweep_mrp(dict(zip(lock, th_lock)), driver, passive, start, 0.2, 2e-4)
        assert isinstance(dense, MrpRecord), dense
        assert dense.readings["theta1"] == rec.readings["theta1"]
        assert abs(dense.driver_value - rec.driver_value) < 5e-4


@pytest.fixture(scope="module")
def fourrrr():
    robot = d.load(ROOT / "robots" / "4rrr.yaml")
    ref = PinocchioReference(robot)
    lock, driver, passive = (0, 2), 1, 3
    guess = np.array([0.4668, 0.3979, 0.2603])  # found by tracing the locked curve
    th_lock = ref.ik(guess)[list(lock)]
    x = locate_mrp(ref, lock, th_lock, passive, guess)
    return robot, lock, driver, passive, th_lock, x


def test_4rrr_sweep_finds_the_reversal(fourrrr):
    robot, lock, driver, passive, th_lock, x = fourrrr
    ref = PinocchioReference(robot)
    theta = ref.ik(x)
    assert all(leg.stroke[0] < t < leg.stroke[1] for leg, t in zip(robot.legs, theta))
    rows = ref.closure_jacobian_pose(x)[[0, 2, 3]]
    assert abs(ref.indicator(x, [0, 2, 3])) < 1e-14 * np.prod(np.linalg.norm(rows, axis=1))
    assert abs(ref.scheme_rates(x, list(lock), driver)[passive]) < 1e-12
    plant = Plant(robot, None, Encoder())
    start = x + np.array([0.001, -0.001, 0.002])
    rec = plant.sweep_mrp(dict(zip(lock, th_lock)), driver, passive, start, 0.03, 1e-4)
    assert isinstance(rec, MrpRecord), rec
    assert abs(rec.readings["theta4"] - theta[passive]) < 1e-13
    np.testing.assert_allclose(rec.pose, x, rtol=0, atol=1e-6)
    # perturbed plant (1 mm / 1 mrad on every parameter): the reversal moves, still found
    true = ref.random_parameters(np.random.default_rng(0))
    moved = Plant(robot, true, Encoder(dx=1e-4))
    rec = moved.mrp_events(dict(zip(lock, th_lock)), driver, passive, start, 0.05)
    assert isinstance(rec, MrpRecord), rec
    xt = locate_mrp(moved.ref, lock, th_lock, passive, x)
    assert abs(rec.readings["theta4"] - moved.ref.ik(xt)[passive]) <= 0.5e-4 + 1e-12


def test_perturbed_params():
    from mrpgen.experiments.plant import perturbed_params

    robot = d.load(ROOT / "robots" / "4rrr.yaml")
    p = perturbed_params(robot, 1e-3, seed=3)
    delta = p - robot.nominal_vector()
    calibrated = np.array([q.calibrate for q in robot.parameters])
    assert np.allclose(np.abs(delta[calibrated]), 1e-3, rtol=0, atol=1e-15)
    assert np.all(delta[~calibrated] == 0)
    assert np.any(delta > 0) and np.any(delta < 0)
    np.testing.assert_array_equal(p, perturbed_params(robot, 1e-3, seed=3))
