"""The standalone C calibration program generated beside the library (<robot>_calibrate)."""

from __future__ import annotations

import shutil
import subprocess

import numpy as np
import pytest
from conftest import ROOT
from test_c_library import SANITIZE, STRICT
from test_calibration import PKG, TRUE, exact_records

CC = shutil.which("gcc") or shutil.which("cc")
pytestmark = pytest.mark.skipif(CC is None, reason="no C compiler")
FOLDER = ROOT / "generated" / "fourrpr"


@pytest.fixture(scope="module", params=["strict", "sanitized"])
def program(request, tmp_path_factory):
    exe = tmp_path_factory.mktemp("prog") / "fourrpr_calibrate"
    flags = STRICT + (SANITIZE if request.param == "sanitized" else [])
    res = subprocess.run([CC, *flags, str(FOLDER / "fourrpr_calibrate.c"),
                          str(FOLDER / "fourrpr.c"), "-lm", "-o", str(exe)],
                         capture_output=True, text=True)
    assert res.returncode == 0, res.stderr
    return exe


def write_csv(path, schemes, readings, extra_column=True):
    names = PKG.ACTUATORS
    with open(path, "w") as f:
        f.write("locked,driver,passive," + ",".join(names) + (",comment" if extra_column else "")
                + "\n")
        for s, t in zip(schemes, readings, strict=True):
            sc = PKG.SCHEMES[s]
            f.write(f"{'+'.join(names[i] for i in reversed(sc.locked))},{names[sc.driver]},"
                    f"{names[sc.passive[0]]}," + ",".join(repr(float(v)) for v in t)
                    + (",x" if extra_column else "") + "\n")


def test_program_recovers_the_true_geometry(program, tmp_path):
    schemes, readings = exact_records(TRUE)
    write_csv(tmp_path / "m.csv", schemes, readings)
    res = subprocess.run([str(program), str(tmp_path / "m.csv")], capture_output=True, text=True)
    assert res.returncode == 0, res.stderr
    lines = res.stdout.strip().splitlines()
    assert lines[0] == "parameter,estimate,sigma,calibrated"
    est = np.array([float(line.split(",")[1]) for line in lines[1:]])
    assert np.abs(est - TRUE).max() < 1e-12
    assert "5 parameters from 32 MRPs" in res.stderr


@pytest.mark.parametrize("body,fragment", [
    ("theta1+theta4,theta3,theta2,0.3,abc,0.2,0.3", "column theta2: not a finite number"),
    ("theta1+theta5,theta3,theta2,0.3,0.3,0.2,0.3", "column locked: unknown actuator theta5"),
    ("theta1,theta3,theta2,0.3,0.3,0.2,0.3", "expected 2 locked actuators"),
    ("theta1+theta4,theta4,theta2,0.3,0.3,0.2,0.3", "no scheme with this lock set and driver"),
    ("theta1+theta4,theta3,theta2,0.3,0.3,0.2", "wrong number of fields"),
    ("theta1+theta4,theta3,theta2,0.3,nan,0.2,0.3", "not a finite number"),
])
def test_program_rejects_bad_rows(program, tmp_path, body, fragment):
    path = tmp_path / "bad.csv"
    path.write_text("locked,driver,passive,theta1,theta2,theta3,theta4\n" + body + "\n")
    res = subprocess.run([str(program), str(path)], capture_output=True, text=True)
    assert res.returncode == 2
    assert res.stderr.strip().splitlines() == [res.stderr.strip()]
    assert res.stderr.startswith(f"{path}:2: ") and fragment in res.stderr


def test_program_names_rank_deficiency(program, tmp_path):
    schemes, readings = exact_records(TRUE, 2)
    write_csv(tmp_path / "few.csv", schemes[:3], readings[:3], extra_column=False)
    res = subprocess.run([str(program), str(tmp_path / "few.csv")], capture_output=True,
                         text=True)
    assert res.returncode == 1 and "rank_deficient" in res.stderr and "L1" in res.stderr
