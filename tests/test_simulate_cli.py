"""`mrpgen simulate` options for any robot and `mrpgen mrp` on a reading outside its stroke
(issue 8, item 4): schemes by index or label, --watch on a rho = 2 scheme, the default plant of a
robot other than the 4RPR (perturbed, seeded, in the side file), one-line errors."""

from __future__ import annotations

import csv
import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from mrpgen import description
from mrpgen.experiments.plant import perturbed_params

ROOT = Path(__file__).resolve().parents[1]


def mrpgen(*args):
    return subprocess.run([sys.executable, "-m", "mrpgen.cli", *map(str, args)], cwd=ROOT,
                          capture_output=True, text=True, timeout=600)


def rows(path):
    return list(csv.DictReader(Path(path).open()))


def test_scheme_by_index_and_label_same_records(tmp_path):
    """--scheme 0 (an index) and its label give the same file; the default plant of the 4RPR
    stays the paper's."""
    label = "lock theta1+theta2, drive theta3, watch theta4"
    out = []
    for k, s in enumerate(("0", label)):
        path = tmp_path / f"{k}.csv"
        res = mrpgen("simulate", "robots/4rpr.yaml", "--scheme", s, "--mrps", 2, "--dx", 1e-4,
                     "--method", "events", "-o", path)
        assert res.returncode == 0, res.stderr
        out.append(path.read_text())
        plant = json.loads(Path(f"{path}.plant.json").read_text())
        assert plant["plant"] == "paper"
    assert out[0] == out[1] and len(out[0].splitlines()) == 3
    assert {r["passive"] for r in rows(tmp_path / "0.csv")} == {"theta4"}


def test_watch_on_rho2_and_perturbed_plant(tmp_path):
    """octapod8 (rho = 2): --watch picks one of the two watched actuators of a scheme; the
    default plant is nominal + 1 mm of seeded sign on every calibrated parameter, printed and
    in the side file."""
    robot = description.load(ROOT / "robots" / "octapod8.yaml")
    path = tmp_path / "o.csv"
    res = mrpgen("simulate", "robots/octapod8.yaml", "--scheme", 0, "--watch", "theta7",
                 "--mrps", 2, "--dx", 1e-5, "--method", "events", "--seed", 0, "-o", path)
    assert res.returncode == 0, res.stderr
    got = rows(path)
    assert len(got) == 2 and {r["passive"] for r in got} == {"theta7"}
    plant = json.loads(Path(f"{path}.plant.json").read_text())
    assert plant["plant"] == "perturbed" and plant["seed"] == 0
    true = np.array([plant["parameters"][n] for n in robot.parameter_names])
    np.testing.assert_array_equal(true, perturbed_params(robot, 1e-3, 0))
    assert np.allclose(np.abs(true - robot.nominal_vector()), 1e-3, rtol=1e-9, atol=0)
    assert "nominal + 1 mm / 1 mrad" in res.stdout and f"a1x = {true[0]:.6g}" in res.stdout


@pytest.mark.parametrize("args, message", [
    (["robots/4rrr.yaml", "--points", "grid"], "the paper's 4RPR point sets"),
    (["robots/4rpr.yaml", "--scheme", "99"], "scheme 99 outside 0..11"),
    (["robots/4rpr.yaml", "--scheme", "lock nothing"], "no scheme 'lock nothing'"),
    (["robots/4rpr.yaml", "--scheme", "0", "--watch", "theta2"], "watches theta4"),
    (["robots/4rpr.yaml", "--watch", "theta9"], "not an actuator"),
    (["robots/4rpr.yaml", "--scheme", "0", "--points", "circle"], "watching theta2 or theta3"),
    (["robots/4rpr.yaml", "--mrps", "0"], "outside 1..5000"),
])
def test_one_line_errors(tmp_path, args, message):
    res = mrpgen("simulate", *args, "-o", tmp_path / "x.csv")
    assert res.returncode == 2 and message in res.stderr
    assert len(res.stderr.strip().splitlines()) == 1, res.stderr


def test_mrp_reports_outside_stroke():
    """The model MRP of theta4 with theta1 = 0.05, theta2 = 0.56 needs theta3 = 0.753, beyond
    its stroke [0.02, 0.75]: status outside_stroke, exit 1, the actuator named."""
    args = ["mrp", "robots/4rpr.yaml", "--lock", "theta1=0.05", "--lock", "theta2=0.56",
            "--driver", "theta3", "--passive", "theta4"]
    res = mrpgen(*args)
    assert res.returncode == 1
    assert "outside_stroke" in res.stdout and "theta3 = 0.753028" in res.stdout
    out = json.loads(mrpgen(*args, "--json").stdout)
    assert out["status"] == "outside_stroke" and out["outside_stroke"] == ["theta3"]
    ok = mrpgen("mrp", "robots/4rpr.yaml", "--lock", "theta1=0.2987", "--lock",
                "theta4=0.2987", "--driver", "theta3", "--passive", "theta2", "--json")
    assert ok.returncode == 0 and json.loads(ok.stdout)["outside_stroke"] == []
