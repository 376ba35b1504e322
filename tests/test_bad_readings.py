"""Bad readings (hardening item 6): the Python and the C calibration driver exclude the same
records for the same reasons (CSV line and text), fit the rest to the same estimate, and end
with a clear status, never a traceback or a made-up estimate, when too few records remain.

The measurements come from the Pinocchio plant (`mrpgen simulate`), then single readings are
corrupted; both engines run through `mrpgen calibrate --json` or the generated functions."""

from __future__ import annotations

import csv
import json
import re
import shutil
import subprocess

import numpy as np
import pytest
from conftest import ROOT
from test_c_library import STRICT
from test_cli import mrpgen

from mrpgen.data import read_measurements
from mrpgen.description import load
from mrpgen.package import load_package

PKG = load_package(ROOT / "generated" / "fourrpr")
CAL = __import__(PKG.__name__ + ".calibration", fromlist=["calibrate"])
ROBOT = load(ROOT / "robots" / "4rpr.yaml")
NAMES = ["L1", "L4", "LH", "LV", "k"]
ENGINES = ("python", "c")
STROKE = "stroke [0.02, 0.75]"


def simulate(path, dx):
    res = mrpgen("simulate", "robots/4rpr.yaml", "--points", "grid", "--dx", str(dx), "--seed",
                 "0", "--method", "events", "-o", str(path))
    assert res.returncode == 0, res.stderr
    return path


@pytest.fixture(scope="module")
def plant(tmp_path_factory):
    """32 MRP records of the paper's grid measured on the Pinocchio plant, dx = 1e-4."""
    return simulate(tmp_path_factory.mktemp("plant") / "mrp.csv", 1e-4)


def corrupt(src, dst, edits):
    """Copy the CSV `src` to `dst` with edits {line: {column: text}} (lines counted from 1)."""
    rows = list(csv.reader(open(src, newline="")))
    for line, cells in edits.items():
        for col, text in cells.items():
            rows[line - 1][rows[0].index(col)] = text
    with open(dst, "w", newline="") as f:
        csv.writer(f).writerows(rows)
    return dst


def calibrate(csv_path, engine, robot="robots/4rpr.yaml", *extra):
    res = mrpgen("calibrate", str(robot), str(csv_path), "--json", "--engine", engine, *extra)
    assert "Traceback" not in res.stderr and res.returncode in (0, 1), res.stderr
    out = json.loads(res.stdout)
    assert res.returncode == (0 if out["status"] == "converged" else 1)
    return out


def estimate(out):
    return np.array([out["parameters"][n] for n in NAMES])


@pytest.fixture(scope="module")
def clean(plant):
    outs = {e: calibrate(plant, e) for e in ENGINES}
    for out in outs.values():
        assert out["status"] == "converged" and out["records_excluded"] == []
    assert np.abs(estimate(outs["python"]) - estimate(outs["c"])).max() < 1e-9
    return outs["python"]


def both_engines(path, *extra, robot="robots/4rpr.yaml"):
    py, c = (calibrate(path, e, robot, *extra) for e in ENGINES)
    assert py["records_excluded"] == c["records_excluded"]
    assert py["status"] == c["status"] and py["records_used"] == c["records_used"]
    assert py["record_lost"] == c["record_lost"]
    return py, c


CASES = {
    "1e6": ({3: {"theta1": "1e6"}, 7: {"theta1": "1e6"}, 11: {"theta1": "1e6"}},
            {3: f"outside stroke: theta1 = 1000000.0, {STROKE}"}),
    "1e300": ({3: {"theta2": "1e300"}, 7: {"theta2": "1e300"}, 11: {"theta2": "1e300"}},
              {3: f"outside stroke: theta2 = 1e+300, {STROKE}"}),
    # the mirror solution of |B - A|^2 - (L + theta)^2 = 0 matched this reading before
    "mirror": ({3: {"theta3": "-0.25"}, 7: {"theta3": "-0.25"}, 11: {"theta3": "-0.25"}},
               {3: f"outside stroke: theta3 = -0.25, {STROKE}"}),
    "just outside": ({20: {"theta4": "0.7500001"}, 25: {"theta2": "0.0199"}},
                     {20: f"outside stroke: theta4 = 0.7500001, {STROKE}",
                      25: f"outside stroke: theta2 = 0.0199, {STROKE}"}),
    "mixed": ({2: {"theta1": "-1e6"}, 9: {"theta4": "1e300", "theta2": "-0.25"},
               33: {"theta3": "7"}},
              {2: f"outside stroke: theta1 = -1000000.0, {STROKE}",
               9: f"outside stroke: theta2 = -0.25, {STROKE}",  # the first actuator at fault
               33: f"outside stroke: theta3 = 7.0, {STROKE}"}),
}


@pytest.mark.parametrize("case", CASES)
def test_absurd_readings_excluded_alike(plant, clean, tmp_path, case):
    edits, reasons = CASES[case]
    path = corrupt(plant, tmp_path / "bad.csv", edits)
    py, c = both_engines(path)
    expected = [{"line": line, "reason": reasons.get(line, reasons[min(reasons)])}
                for line in sorted(edits)]
    assert py["records_excluded"] == expected
    assert py["status"] == "converged" and py["records_used"] == 32 - len(edits)
    assert np.abs(estimate(py) - estimate(c)).max() < 1e-9
    # the rest gives nearly the clean estimate (within half its standard deviation)
    sigma = np.array([clean["sigma"][n] for n in NAMES])
    assert np.all(np.abs(estimate(py) - estimate(clean)) < 0.5 * sigma)


def test_non_finite_readings_weights_and_indices(plant, clean):
    """NaN and inf cannot be written in a measurement file (the reader rejects them): through
    the generated functions, with bad weights and scheme/passive indices too."""
    meas = read_measurements(plant, ROBOT)
    readings, schemes = meas.readings.copy(), meas.schemes.copy()
    passive, weights = meas.passive.copy(), meas.weights.copy()
    readings[1, 1], readings[5, 0], readings[9, 3] = np.nan, np.inf, -np.inf
    readings[13, 2] = np.nan
    readings[13, 0] = 1e6  # not finite wins over outside the stroke
    weights[[2, 6, 10, 14]] = [0.0, -1.0, np.nan, np.inf]
    schemes[3], schemes[7], passive[11] = -1, len(PKG.SCHEMES), 1
    expected = {1: "reading not finite: theta2 = nan", 5: "reading not finite: theta1 = inf",
                9: "reading not finite: theta4 = -inf", 13: "reading not finite: theta3 = nan",
                **{r: "weight is not a finite number > 0" for r in (2, 6, 10, 14)},
                **{r: "bad scheme or passive index" for r in (3, 7, 11)}}
    py = CAL.calibrate(schemes, readings, passive, weights)
    c = PKG.c_library().calibrate(schemes, readings, passive, weights)
    assert py.records_excluded == c["records_excluded"] == sorted(expected.items())
    assert np.array_equal(py.record_status, c["record_status"])
    assert py.record_status[1] == CAL.RECORD_NOT_FINITE + 1
    assert py.status == "converged" and c["status"] == "ok"
    est = np.array([py.parameters[n] for n in NAMES])
    assert np.abs(est - c["parameters"]).max() < 1e-9
    sigma = np.array([clean["sigma"][n] for n in NAMES])
    assert np.all(np.abs(est - estimate(clean)) < sigma)  # 11 of 32 records left out


def test_too_few_records_fail_clearly(plant, tmp_path):
    bad = {"theta1": "1e6"}
    few = corrupt(plant, tmp_path / "few.csv", {line: bad for line in range(5, 34)})
    py, c = both_engines(few)  # 3 records for 5 parameters
    assert py["status"] == "rank_deficient" and py["records_used"] == 3
    none = corrupt(plant, tmp_path / "none.csv", {line: bad for line in range(2, 34)})
    py2, c2 = both_engines(none)
    assert py2["status"] == "no_records" and py2["records_used"] == 0
    assert py2["message"] == c2["message"] == "no usable records: all 32 excluded"
    for out in (py, c, py2, c2):  # no estimate: the parameters stay at the nominal values
        assert np.array_equal(estimate(out), PKG.NOMINAL)
        assert all(v is None for v in out["sigma"].values())  # NaN in the JSON
    text = mrpgen("calibrate", "robots/4rpr.yaml", str(none)).stdout
    assert "no_records: 5 parameters NOT estimated from 0 MRPs" in text


def variant(tmp_path, name, text):
    """Build a variant of robots/4rpr.yaml (another stroke) into tmp_path; (yaml, folder)."""
    path = tmp_path / f"{name}.yaml"
    path.write_text(text)
    out = tmp_path / f"gen_{name}"
    res = mrpgen("build", str(path), "-o", str(out))
    assert res.returncode == 0, res.stderr
    return path, out


def test_without_strokes_the_mirror_branch_is_excluded(plant, tmp_path):
    """A robot file without strokes: a reading with offset + reading < 0 is the mirror solution
    of the squared closure; absurd readings find no model MRP. Both engines alike."""
    text = re.sub(r",\s*stroke: \[[^\]]*\]", "", (ROOT / "robots" / "4rpr.yaml").read_text())
    robot, folder = variant(tmp_path, "free", text)
    assert np.all(np.isinf(load_package(folder).STROKES))
    path = corrupt(plant, tmp_path / "bad.csv", {3: {"theta3": "-0.25"}, 7: {"theta3": "-0.25"},
                                                 11: {"theta1": "1e6"}, 12: {"theta2": "1e300"}})
    py, c = both_engines(path, "-g", str(folder), robot=robot)
    reasons = {e["line"]: e["reason"] for e in py["records_excluded"]}
    mirror = ("negative leg length: theta3 = -0.25 (offset + reading <= 0, the mirror solution "
              "of the closure)")
    assert reasons[3] == reasons[7] == mirror
    assert sorted(reasons) == [3, 7, 11, 12]
    assert reasons[11].startswith("no model MRP near the readings (")
    assert py["status"] == "converged"
    assert np.abs(estimate(py) - estimate(c)).max() < 1e-9


def test_model_mrp_leaving_the_stroke_is_not_used(tmp_path):
    """A stroke bound that every measured reading and every model MRP at the nominal parameters
    respects, but the model MRP of one record crosses at the estimate: no engine uses it there.
    The steps that would take it out are cut back; both end with no_convergence, name the
    record, and return parameters at which every model MRP is inside the strokes."""
    data = simulate(tmp_path / "mrp.csv", 1e-3)
    meas = read_measurements(data, ROBOT)
    res = CAL.calibrate(meas.schemes, meas.readings)
    est = np.array(list(res.parameters.values()))
    at_nominal, at_estimate = [], []
    for s, t in zip(meas.schemes, meas.readings, strict=True):
        x0 = PKG.mrp(s, t, CAL.fit_pose(t)[0]).x
        at_nominal.append(PKG.mrp(s, t, x0).theta)
        at_estimate.append(PKG.mrp(s, t, x0, est).theta)
    at_nominal, at_estimate = np.array(at_nominal), np.array(at_estimate)
    best = None  # (margin, actuator, side, bound)
    for a in range(PKG.M):
        for side in (1, -1):  # upper, lower bound
            need = max((side * meas.readings[:, a]).max(), (side * at_nominal[:, a]).max())
            margin = (side * at_estimate[:, a]).max() - need
            if best is None or margin > best[0]:
                best = (margin, a, side, side * (need + 0.5 * margin))
    margin, a, side, bound = best[0], best[1], best[2], float(best[3])
    assert margin > 1e-4, "no stroke bound separates the data from the estimate"
    name = PKG.ACTUATORS[a]
    text = (ROOT / "robots" / "4rpr.yaml").read_text()
    lo, hi = map(float, PKG.STROKES[a])
    lo, hi = (lo, bound) if side > 0 else (bound, hi)
    text, count = re.subn(rf"(actuator: {name},\s*offset: \w+, stroke: )\[[^\]]*\]",
                          rf"\g<1>[{lo!r}, {hi!r}]", text)
    assert count == 1
    robot, folder = variant(tmp_path, "tight", text)
    py, c = both_engines(data, "-g", str(folder), robot=robot)
    assert py["records_excluded"] == []  # the screening at the nominal parameters passes
    assert py["status"] == "no_convergence"
    reason = f"model MRP outside stroke: {name}, stroke [{lo!r}, {hi!r}]"
    assert py["record_lost"]["reason"] == reason and reason in py["message"]
    assert py["message"] == c["message"]
    p_py, p_c = (np.array(list(o["parameters"].values())) for o in (py, c))
    assert np.abs(p_py - p_c).max() < 1e-9 and np.abs(p_py - est).max() > 1e-5
    tight = load_package(folder)
    for s, t in zip(meas.schemes, meas.readings, strict=True):  # all inside at the result
        th = tight.mrp(s, t, CAL.fit_pose(t)[0], p_py).theta
        assert np.all((th >= tight.STROKES[:, 0]) & (th <= tight.STROKES[:, 1]))


@pytest.mark.skipif(shutil.which("gcc") is None, reason="no C compiler")
def test_standalone_program_names_the_reason(plant, tmp_path):
    folder = ROOT / "generated" / "fourrpr"
    exe = tmp_path / "fourrpr_calibrate"
    res = subprocess.run(["gcc", *STRICT, str(folder / "fourrpr_calibrate.c"),
                          str(folder / "fourrpr.c"), "-lm", "-o", str(exe)],
                         capture_output=True, text=True)
    assert res.returncode == 0, res.stderr
    path = corrupt(plant, tmp_path / "bad.csv", {3: {"theta3": "-0.25"}})
    res = subprocess.run([str(exe), str(path)], capture_output=True, text=True)
    assert res.returncode == 0, res.stderr
    assert f"{path}:3: excluded: outside stroke: theta3\n" in res.stderr  # record 2, CSV line 3
