"""End to end from the Pinocchio plant: `mrpgen simulate` (MRPs measured on the simulated
machine, Pinocchio at the plant parameters; no generated code in the measurement) ->
measurement CSV -> `mrpgen calibrate --engine python / c --json`. The other self-calibration
tests fit records made by the generated `mrp` they then fit; here the data come from the
plant and its reference kinematics only.

Plant: the paper's pi0 + (1, -1, -1, -1, 1) mm (docs/method.md section 8); `--method events`
(the exact limit of an infinitely fine driver sweep).
"""

from __future__ import annotations

import json
from concurrent.futures import ThreadPoolExecutor

import numpy as np
import pytest
from test_cli import mrpgen

NAMES = ("L1", "L4", "LH", "LV", "k")
TRUE = np.array([1e-3, -1e-3, 0.499, 0.499, 0.151])
DX = 1e-4


@pytest.fixture(scope="module")
def measured(tmp_path_factory):
    """dx -> measurement CSV: exact encoders on the circle (40 MRPs), dx = 1e-4 on the grid
    (32 MRPs, every reading quantised, the locked ones too)."""
    folder = tmp_path_factory.mktemp("plant")
    runs = {0.0: "circle", DX: "grid"}
    out = {dx: folder / f"mrp_{dx:g}.csv" for dx in runs}
    with ThreadPoolExecutor(2) as pool:  # the two simulations in parallel processes
        done = pool.map(lambda dx: mrpgen("simulate", "robots/4rpr.yaml", "--points", runs[dx],
                                          "--dx", repr(dx), "--method", "events",
                                          "-o", str(out[dx])), runs)
        for res in done:
            assert res.returncode == 0, res.stderr
            assert "plant parameters L1 = 0.001, L4 = -0.001, LH = 0.499, LV = 0.499, " \
                "k = 0.151" in res.stdout
    return out


def calibrate(csv, engine, *extra):
    res = mrpgen("calibrate", "robots/4rpr.yaml", str(csv), "--engine", engine, "--json",
                 *extra)
    assert res.returncode == 0, res.stdout + res.stderr
    out = json.loads(res.stdout)
    assert out["status"] == "converged" and out["rank"] == 5 and not out["records_excluded"]
    return out, np.array([out["parameters"][n] for n in NAMES])


@pytest.mark.parametrize("engine", ["python", "c"])
def test_exact_encoders_recover_the_plant(measured, engine):
    out, est = calibrate(measured[0.0], engine)
    assert out["records_used"] == 40
    assert np.abs(est - TRUE).max() < 1e-10, est - TRUE


def test_quantised_encoders_end_within_a_few_dx(measured):
    """dx = 1e-4: every parameter within 6 dx of the plant, the mean within 4 dx (3.2 dx in
    docs/calibration.md), each error within 3 reported sigma; both engines the same."""
    (py, est), (c, est_c) = (calibrate(measured[DX], e) for e in ("python", "c"))
    assert py["records_used"] == c["records_used"] == 32
    err = np.abs(est - TRUE)
    assert err.max() < 6 * DX and err.mean() < 4 * DX, err / DX
    assert err.mean() > 0.1 * DX  # quantisation does show: the data are not exact
    sigma = np.array([py["sigma"][n] for n in NAMES])
    assert np.all(err < 3 * sigma), err / sigma
    assert np.abs(est_c - est).max() < 1e-12
    assert np.abs(np.array([c["sigma"][n] for n in NAMES]) / sigma - 1).max() < 1e-8


def test_exact_encoders_with_the_driver_readings(measured):
    """The plant reads the driver where the passive rate vanishes (exact to rounding), so
    --use-driver on exact data recovers the plant too."""
    _, est = calibrate(measured[0.0], "c", "--use-driver")
    assert np.abs(est - TRUE).max() < 1e-10, est - TRUE
