"""Re-location of the model MRPs at the estimate (docs/calibration.md, "Re-location at the
estimate"), on two sets of far records: in trial 7 the nominal parameters locate one record
on the wrong motion reversal and find none for three others (the fit converges in a spurious
minimum); in trial 9 a record loses its model MRP on the way and holds every step back (the
fit ends no_convergence at 39 dx).

The records: trials 7 and 9 of `bench/study_spatial_calibration.py --plan 90 --keep DIR`
(hexapod7, 90 planned MRPs measured on the Pinocchio plant of the trial, every reading
quantised to dx = 1e-5; DIR/train<t>.csv and DIR/held<t>.csv; trial 7 from the plan before
its refinement was fixed, trial 9 after). The plant's true parameters are
`perturbed_params(robot, PLANT_SCALE, t)`. Checked against references the driver does not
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
DATA = ROOT / "tests" / "data"
# trial: (records, what the nominal start gave: status, records used)
CASES = {7: (89, "converged", 86), 9: (87, "no_convergence", 87)}


@pytest.fixture(scope="module")
def hexa():
    return load(ROOT / "robots" / "hexapod7.yaml"), load_package(ROOT / "generated" / "hexapod7")


def _weighted_rms(meas, errors):
    w = dict(zip(meas.rows, meas.weights))
    ww = np.array([w[ln] for ln in errors])
    return float(np.sqrt(np.sum(ww * np.square(list(errors.values()))) / ww.sum()))


@pytest.mark.parametrize("engine,t", [("c", 7), ("python", 7), ("c", 9)])
def test_far_records_are_relocated_at_the_estimate(hexa, engine, t):
    robot, pkg = hexa
    true = np.asarray(perturbed_params(robot, simulate.PLANT_SCALE, t), dtype=float)
    train, held = DATA / f"hexapod7_plan90_t{t}_train.csv", DATA / f"hexapod7_plan90_t{t}_held.csv"
    n, first_status, first_used = CASES[t]
    meas = read_measurements(str(train), robot)
    at_true = I.records_from_measurements(robot, pkg, meas, params=true)
    assert not at_true.excluded and len(at_true.lines) == len(meas.rows) == n
    out = C.run(robot, pkg, str(train), engine=engine, dx=DX, validate=str(held))
    assert out["status"] == "converged" and not out["outliers"]
    assert out["records_used"] == len(meas.rows)
    reloc = out["relocation"]
    assert reloc["rounds"] >= 1 and reloc["records_used_first"] == first_used
    assert reloc["first_status"] == first_status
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
