"""Run-time commands stay lean: calibrate, mrp, identify and simulate never import sympy
(calibrate, mrp and identify on a CSV or a spatial robot not pinocchio either); they run the
generated package, not the symbolic model."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest
from conftest import ROOT

PROBE = ("import json, sys; from mrpgen.cli import main; rc = main(sys.argv[1:]); "
         "print(json.dumps([rc, sorted({m.split('.')[0] for m in sys.modules} & "
         "{'sympy', 'pinocchio', 'jinja2', 'matplotlib'})]))")


def _modules(*args: str, cwd=ROOT) -> tuple[int, list[str]]:
    res = subprocess.run([sys.executable, "-c", PROBE, *args], cwd=cwd, capture_output=True,
                         text=True, timeout=300)
    rc, mods = json.loads(res.stdout.strip().splitlines()[-1])
    assert rc == 0, res.stderr
    return rc, mods


@pytest.fixture(scope="module")
def csv_file(tmp_path_factory):
    path = tmp_path_factory.mktemp("lean") / "mrp.csv"
    subprocess.run([sys.executable, "-m", "mrpgen.cli", "simulate", "robots/4rpr.yaml",
                    "--points", "grid", "--method", "events", "-o", str(path)], cwd=ROOT,
                   check=True, capture_output=True, timeout=300)
    return path


def test_calibrate_is_lean(csv_file):
    for engine in ("python", "c"):
        assert _modules("calibrate", "robots/4rpr.yaml", str(csv_file), "--engine", engine)[1] \
            == []


def test_mrp_is_lean():
    assert _modules("mrp", "robots/4rpr.yaml", "--lock", "theta1=0.2987", "--lock",
                    "theta4=0.2987", "--driver", "theta3", "--passive", "theta2")[1] == []


def test_simulate_needs_only_pinocchio(tmp_path):
    assert _modules("simulate", "robots/4rpr.yaml", "--points", "grid", "--method", "events",
                    "-o", str(tmp_path / "x.csv"))[1] == ["pinocchio"]


def test_identify_is_lean(csv_file):
    """On a CSV and on the spatial candidate sampler: neither sympy nor pinocchio."""
    assert _modules("identify", "robots/4rpr.yaml", str(csv_file), "--dx", "1e-4")[1] == []
    assert _modules("identify", "robots/hexapod7.yaml", "--per-scheme", "1")[1] == []


def test_identify_candidates_of_a_planar_robot_need_only_pinocchio():
    """The planar candidate set is mrpgen.experiments.design's, which imports the plant."""
    assert _modules("identify", "robots/4rpr.yaml", "--per-scheme", "2")[1] == ["pinocchio"]
