"""Re-location of the model MRPs at the estimate (docs/calibration.md, "Re-location at the
estimate"), on records where the nominal parameters locate one record on the wrong motion
reversal and find none for three others.

The records: trial 7 of `bench/study_spatial_calibration.py --plan 90 --keep DIR` (hexapod7,
90 planned MRPs measured on the Pinocchio plant of trial 7, every reading quantised to
dx = 1e-5; DIR/train7.csv and DIR/held7.csv). The plant's true parameters are
`perturbed_params(robot, PLANT_SCALE, 7)`. Checked against references the driver does not
share: every record is a reversal of the plant, so at the true parameters each has a model
MRP (located afresh from its readings) and must be used; each fitted residual must equal the
reading minus the model MRP located afresh at the estimate (`predict`), not one followed from
the nominal start; and a least-squares minimum cannot sit above the true parameters on its
own records (a spurious minimum does: 2.1 against 0.54 dx before the re-location).
"""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest
from conftest import ROOT

from mrpgen import calibrate as C
from mrpgen import identify as I
from mrpgen.data import read_measurements
from mrpgen.description import load
from mrpgen.experiments import simulate
from mrpgen.experiments.plant import perturbed_params
from mrpgen.package import load_package

DX = 1e-5
TRAIN = ROOT / "tests" / "data" / "hexapod7_plan90_t7_train.csv"
HELD = ROOT / "tests" / "data" / "hexapod7_plan90_t7_held.csv"


@pytest.fixture(scope="module")
def hexa():
    robot = load(ROOT / "robots" / "hexapod7.yaml")
    pkg = load_package(ROOT / "generated" / "hexapod7")
    true = np.asarray(perturbed_params(robot, simulate.PLANT_SCALE, 7), dtype=float)
    return robot, pkg, true


def _weighted_rms(meas, errors):
    w = dict(zip(meas.rows, meas.weights))
    ww = np.array([w[ln] for ln in errors])
    return float(np.sqrt(np.sum(ww * np.square(list(errors.values()))) / ww.sum()))


@pytest.mark.parametrize("engine", ["c", "python"])
def test_far_records_are_relocated_at_the_estimate(hexa, engine):
    robot, pkg, true = hexa
    meas = read_measurements(str(TRAIN), robot)
    at_true = I.records_from_measurements(robot, pkg, meas, params=true)
    assert not at_true.excluded and len(at_true.lines) == len(meas.rows) == 89
    out = C.run(robot, pkg, str(TRAIN), engine=engine, dx=DX, validate=str(HELD))
    assert out["status"] == "converged" and not out["outliers"]
    assert out["records_used"] == len(meas.rows)
    reloc = out["relocation"]
    assert reloc["rounds"] >= 1 and reloc["records_used_first"] == 86
    est = np.array([out["parameters"][q] for q in pkg.PARAMETERS])
    fresh = {r["line"]: r["error"] / DX for r in C.predict(robot, pkg, meas, est)["records"]}
    fitted = {r["line"]: r["residual"] for r in out["record_residuals"]}
    assert sorted(fitted) == sorted(fresh) == sorted(meas.rows)
    worst = max(abs(fitted[ln] - fresh[ln]) for ln in fitted)
    assert worst < 1e-6, f"a fitted residual is not the fresh model MRP's: {worst:.3g} dx"
    truth = {r["line"]: r["error"] / DX for r in C.predict(robot, pkg, meas, true)["records"]}
    assert _weighted_rms(meas, fitted) <= _weighted_rms(meas, truth)
    assert out["validation"]["rms"] < 1.5 and not out["validation"]["records_excluded"]


def test_a_rerun_that_changes_nothing_keeps_the_first_estimate(tmp_path):
    """Near home the nominal start already locates every record (the paper's grid on the
    4RPR plant): the re-run is dropped and the estimate is the driver's own, bit for bit."""
    path = tmp_path / "grid.csv"
    subprocess.run([sys.executable, "-m", "mrpgen.cli", "simulate", "robots/4rpr.yaml",
                    "--points", "grid", "--dx", "1e-4", "--seed", "0", "-o", str(path)],
                   cwd=ROOT, check=True, capture_output=True)
    robot, pkg = load(ROOT / "robots" / "4rpr.yaml"), load_package(ROOT / "generated" / "fourrpr")
    meas = read_measurements(str(path), robot)
    for engine in ("c", "python"):
        out = C.run(robot, pkg, str(path), engine=engine, dx=1e-4)
        assert out["status"] == "converged" and out["relocation"]["rounds"] == 0
        first = C._drive(pkg, C._subset(meas, range(len(meas.rows))), False, None, engine, 20)
        assert first["parameters"] == out["parameters"]
