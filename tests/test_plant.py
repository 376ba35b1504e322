"""The simulated plant (docs/method.md §5, §8) against the 4RPR closed form, legs 1 and 4 locked.

With theta1, theta4 locked, C is fixed (intersection of the circles about A1 and A4) and the
platform turns about C by phi. Then theta2(phi) = |C + k e(phi) - A2| is smallest, theta2* =
|C - A2| - k, at phi* = atan2(A2 - C) (B on the segment C A2), and the driver theta3(phi) =
|C + k e(phi + 60 deg) - A3| is regular there. Taylor about the true MRP t* of the driver gives,
for a sample at distance |t - t*| <= step / 2,
    theta2(t) - theta2* = kappa / 2 (t - t*)^2,   kappa = d2theta2/dtheta3^2 = rho k / (rho - k)
                                                           / (dtheta3/dphi)^2
(rho = |C - A2|; theta2'' = rho k / (rho - k) in phi at the minimum), so the exact-encoder
record is within kappa / 8 * step^2 (+ fk tolerance) of theta2*. We assert that with a 10 %
margin for the variation of kappa over half a step; for the configuration below it is ~3e-11.
"""

from __future__ import annotations

import ast
import csv
import math
from pathlib import Path

import numpy as np
import pytest

from mrpgen import description
from mrpgen.experiments import plant as plant_mod
from mrpgen.experiments.plant import (
    Encoder,
    MrpRecord,
    Plant,
    SweepFailure,
    find_reversal,
    paper_plant_params,
    write_csv,
)
from mrpgen.reference.pinocchio_ref import PinocchioReference

ROOT = Path(__file__).resolve().parent.parent
C = np.array([0.2, 0.25])  # the fixed platform point C of the test scheme
LOCKED_LEGS, DRIVER, PASSIVE = (0, 3), 2, 1


@pytest.fixture(scope="module")
def robot():
    return description.load(ROOT / "robots" / "4rpr.yaml")


@pytest.fixture(scope="module")
def case(robot):
    """True parameters, locked values and the closed-form MRP of theta2 (scheme 1+4 / 3 / 2)."""
    params = paper_plant_params(robot)
    L1, L4, LH, LV, k = params
    A1, A2, A3, A4 = (np.array(p, float) for p in ([0, 0], [LH, 0], [LH, LV], [0, LV]))
    th1, th4 = np.linalg.norm(C - A1) - L1, np.linalg.norm(C - A4) - L4
    # closed form of C from the locked lengths (circle intersection, x > 0: inside the rectangle)
    r1, r4 = L1 + th1, L4 + th4
    y = (r1**2 - r4**2 + LV**2) / (2 * LV)
    c = np.array([math.sqrt(r1**2 - y**2), y])
    rho = np.linalg.norm(A2 - c)
    phi = math.atan2(*(A2 - c)[::-1])
    a = phi + math.pi / 3
    dvec = c + k * np.array([math.cos(a), math.sin(a)]) - A3
    dth3 = float(dvec @ (k * np.array([-math.sin(a), math.cos(a)]))) / np.linalg.norm(dvec)
    kappa = rho * k / (rho - k) / dth3**2
    return {"params": params, "locked": {0: th1, 3: th4}, "C": c, "phi": phi,
            "theta2": rho - k, "dth3_dphi": dth3, "kappa": kappa,
            "start": np.array([c[0], c[1], phi + 0.01])}


def sweep(robot, case, encoder=None, span=1.5e-3, step=2e-6, start=None, refine=True):
    p = Plant(robot, case["params"], encoder or Encoder())
    return p.sweep_mrp(case["locked"], DRIVER, PASSIVE,
                       case["start"] if start is None else start, span, step, refine=refine)


def test_closed_form_is_consistent(case):
    """The closed-form C reproduces the chosen one, so the locked lengths are the true ones."""
    np.testing.assert_allclose(case["C"], C, atol=1e-15)
    assert abs(case["dth3_dphi"]) > 0.02  # the driver is regular at the MRP


def test_exact_encoders_match_closed_form(robot, case):
    step = 2e-6
    rec = sweep(robot, case, step=step, refine=False)
    assert isinstance(rec, MrpRecord) and rec.ok
    assert (rec.locked, rec.driver, rec.passive, rec.kind) == (("theta1", "theta4"), "theta3",
                                                               "theta2", "min")
    bound = 1.1 * case["kappa"] * step**2 / 8 + 1e-13
    err = rec.readings["theta2"] - case["theta2"]
    assert 0 <= err + 1e-13 and err <= bound, (err, bound)
    assert bound < 1e-10
    # the pose: C stays put, phi within half a driver step of phi*
    np.testing.assert_allclose(rec.pose[:2], case["C"], atol=1e-12)
    assert abs(rec.pose[2] - case["phi"]) <= 1.1 * step / 2 / abs(case["dth3_dphi"])
    # locked readings are the locked true values; exact encoders read the true values
    for k, name in ((0, "theta1"), (3, "theta4")):
        assert abs(rec.readings[name] - case["locked"][k]) < 1e-12
    assert rec.readings == rec.theta_true
    assert rec.plateau[0] == rec.plateau[1] == rec.driver_value


def test_exact_encoders_refined_to_rounding(robot, case):
    """With exact encoders the extremum is located by golden section: exact to rounding."""
    rec = sweep(robot, case)
    assert abs(rec.readings["theta2"] - case["theta2"]) < 1e-14
    assert rec.plateau[0] - 2e-6 <= rec.driver_value <= rec.plateau[1] + 2e-6


def test_quantised_reading_and_plateau_midpoint(robot, case):
    dx, step = 1e-4, 1e-5
    rec = sweep(robot, case, Encoder(dx=dx), span=3e-3, step=step)
    assert isinstance(rec, MrpRecord)
    for name, value in rec.readings.items():
        assert abs(value / dx - round(value / dx)) < 1e-9, name
    assert abs(rec.readings["theta2"] - case["theta2"]) <= dx / 2 + 1e-12
    # midpoint rule: driver at the middle of the plateau, which is a maximal run of equal readings
    t_first, t_last = rec.plateau
    assert t_last - t_first > 10 * step
    assert abs(rec.driver_value - 0.5 * (t_first + t_last)) < 1e-15
    ref = PinocchioReference(robot, case["params"])
    theta = np.zeros(4)
    theta[list(LOCKED_LEGS)] = [case["locked"][k] for k in LOCKED_LEGS]

    def reading2(t):
        theta[DRIVER] = t
        pose, status = ref.fk(theta, [*LOCKED_LEGS, DRIVER], rec.pose)
        assert status == "ok"
        return Encoder(dx=dx).read(ref.ik(pose))[PASSIVE]

    level = rec.readings["theta2"]
    assert reading2(t_first) == reading2(t_last) == level
    assert reading2(t_first - step) > level and reading2(t_last + step) > level
    # the recorded pose is the plant at the recorded driver value
    np.testing.assert_allclose(ref.ik(rec.pose)[DRIVER], rec.driver_value, atol=1e-13)


@pytest.mark.parametrize("values, expected", [
    ([5, 4, 3, 3, 3, 3, 4, 5], (2, 5, "min")),   # even plateau: midpoint 3.5
    ([5, 4, 3, 3, 3, 4], (2, 4, "min")),         # odd plateau: midpoint 3
    ([1, 2, 2, 1], (1, 2, "max")),
    ([3, 2, 1, 2], (2, 2, "min")),               # strict extremum
    ([1, 1, 2, 2, 3], "no_reversal"),            # monotone with plateaus
    ([2, 1, 1], "no_reversal"),                  # plateau at the end of the sweep
    ([1, 2, 1, 2], "multiple_reversals"),
])
def test_find_reversal(values, expected):
    assert find_reversal(values) == expected


def test_readings_depend_only_on_the_plant(robot, case):
    offsets = np.array([1e-3, -2e-3, 3e-3, -4e-3])
    a = sweep(robot, case, Encoder(offsets=offsets))
    b = sweep(robot, case, Encoder(offsets=offsets))
    plain = sweep(robot, case)
    assert a.readings == b.readings and a.driver_value == plain.driver_value
    true = PinocchioReference(robot, case["params"]).ik(a.pose)
    np.testing.assert_array_equal(list(a.readings.values()), true + offsets)
    np.testing.assert_array_equal(list(a.readings.values()),
                                  np.array(list(plain.readings.values())) + offsets)
    # the plant module imports none of the code it is meant to check
    tree = ast.parse(Path(plant_mod.__file__).read_text())
    imported = {n.module for n in ast.walk(tree) if isinstance(n, ast.ImportFrom)}
    imported |= {a.name for n in ast.walk(tree) if isinstance(n, ast.Import) for a in n.names}
    assert not {m for m in imported if m and m.startswith(("mrpgen.model", "mrpgen.codegen",
                                                           "mrpgen.package", "generated"))}


def test_sweep_without_reversal_reports_it(robot, case):
    start = case["start"].copy()
    start[2] = case["phi"] + 0.05  # the MRP lies ~2e-3 m of driver travel away
    res = sweep(robot, case, span=5e-4, step=1e-5, start=start)
    assert isinstance(res, SweepFailure) and not res.ok
    assert res.status == "no_reversal" and "theta2" in res.reason


def test_sweep_through_driver_reversal_reports_fk_failure(robot, case):
    res = sweep(robot, case, span=0.03, step=1e-4)
    assert isinstance(res, SweepFailure) and res.status == "fk_failed"


def test_paper_params_and_csv(robot, case, tmp_path):
    np.testing.assert_allclose(paper_plant_params(robot, 1e-3),
                               [1e-3, -1e-3, 0.5 - 1e-3, 0.5 - 1e-3, 0.15 + 1e-3], atol=1e-16)
    rec = sweep(robot, case, Encoder(dx=1e-4), span=3e-3, step=1e-5)
    path = tmp_path / "mrp.csv"
    write_csv([rec, rec], path, robot)
    rows = list(csv.reader(path.open()))
    assert rows[0] == ["locked", "driver", "passive", "theta1", "theta2", "theta3", "theta4",
                       "dx"]
    assert rows[1][:3] == ["theta1+theta4", "theta3", "theta2"] and len(rows) == 3
    assert [float(v) for v in rows[1][3:7]] == [rec.readings[n] for n in robot.actuator_names]
    assert float(rows[1][7]) == 1e-4


@pytest.mark.parametrize("dx", [0.0, 1e-4, 1e-3])
def test_event_mode_is_the_limit_of_the_dense_sweep(robot, case, dx):
    """mrp_events (bisection on the count boundaries) agrees with a fine dense sweep."""
    enc = Encoder(dx=dx, phase=0.37 * dx)
    span = 8e-3 if dx >= 1e-3 else 3e-3
    dense = sweep(robot, case, enc, span=span, step=2e-6)
    plant = Plant(robot, case["params"], enc)
    fast = plant.mrp_events(case["locked"], DRIVER, PASSIVE, case["start"], span)
    assert isinstance(dense, MrpRecord) and isinstance(fast, MrpRecord), (dense, fast)
    # exact encoders: the extremum's value, to rounding (the events mode reads it where the
    # rate vanishes, the dense sweep at its best sample)
    assert abs(fast.readings["theta2"] - dense.readings["theta2"]) <= (1e-15 if dx == 0 else 0)
    assert abs(fast.driver_value - dense.driver_value) <= 2e-6
    for name in ("theta1", "theta3", "theta4"):
        assert abs(fast.readings[name] - dense.readings[name]) <= max(dx, 1e-9)


def test_noisy_encoder_reversal_with_hysteresis(robot, case):
    """Gaussian encoder noise: the detector ignores direction changes smaller than the noise
    band and still finds the one reversal, within a few sigma of the exact MRP reading."""
    sigma = 2e-6
    enc = Encoder(dx=0.0, sigma=sigma, rng=np.random.default_rng(3))
    rec = sweep(robot, case, enc, span=3e-3, step=1e-5)
    assert isinstance(rec, MrpRecord), rec
    assert abs(rec.readings["theta2"] - case["theta2"]) < 6 * sigma
    assert find_reversal([3.0, 2.0, 2.1, 1.0, 1.05, 1.02, 2.5], hysteresis=0.2) == (3, 5, "min")
    assert find_reversal([1.0, 1.1, 1.05, 1.2], hysteresis=0.5) == "no_reversal"
