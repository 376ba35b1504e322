"""Issue 3 from the command line: mrp, simulate -> calibrate, fig4 (the paper's claims)."""

from __future__ import annotations

import json

import numpy as np
import pytest
from conftest import ROOT
from test_cli import mrpgen

TRUE = np.array([1e-3, -1e-3, 0.499, 0.499, 0.151])


def test_mrp_command():
    res = mrpgen("mrp", "robots/4rpr.yaml", "--lock", "theta1=0.2987", "--lock", "theta4=0.2987",
                 "--driver", "theta3", "--passive", "theta2", "--json")
    assert res.returncode == 0, res.stderr
    out = json.loads(res.stdout)
    assert out["status"] == "ok"
    c = np.array([np.sqrt(0.2987**2 - 0.25**2), 0.25])  # C from the locked legs (closed form)
    assert abs(out["theta"]["theta2"] - (np.linalg.norm(c - [0.5, 0]) - 0.15)) < 1e-13
    bad = mrpgen("mrp", "robots/4rpr.yaml", "--lock", "theta1=0.3", "--driver", "theta3",
                 "--passive", "theta2")
    assert bad.returncode == 2 and "--lock: expected 2 actuator names" in bad.stderr


def test_simulate_then_calibrate(tmp_path):
    csv = tmp_path / "mrp.csv"
    res = mrpgen("simulate", "robots/4rpr.yaml", "--points", "grid", "--dx", "0",
                 "--method", "events", "-o", str(csv))
    assert res.returncode == 0, res.stderr
    assert "32 MRP records" in res.stdout
    for engine in ("python", "c"):
        res = mrpgen("calibrate", "robots/4rpr.yaml", str(csv), "--json", "--engine", engine,
                     "--plot", str(tmp_path / f"{engine}.png"))
        assert res.returncode == 0, res.stderr
        out = json.loads(res.stdout)
        for key in ("parameters", "sigma", "iterations", "rank", "condition", "records_used",
                    "records_excluded"):
            assert key in out
        est = np.array([out["parameters"][n] for n in ("L1", "L4", "LH", "LV", "k")])
        assert np.abs(est - TRUE).mean() < 1e-12 and out["rank"] == 5
        assert (tmp_path / f"{engine}.png").stat().st_size > 10_000
    text = mrpgen("calibrate", "robots/4rpr.yaml", str(csv)).stdout
    assert "5 parameters from 32 MRPs, rms residual before" in text


def test_fig4_reproduces_the_paper(tmp_path):
    res = mrpgen("fig4", "robots/4rpr.yaml", "-o", str(tmp_path))
    assert res.returncode == 0, res.stderr
    data = json.loads((tmp_path / "fig4.json").read_text())
    assert (tmp_path / "fig4.png").stat().st_size > 20_000
    for curve in data["curves"].values():
        err = curve["mean_abs_error"]
        assert err[0] == 1e-3 or abs(err[0] - 1e-3) < 1e-15
        if curve["dx"] == 0:
            assert min(err[:5]) <= 1e-12  # exact data: computational accuracy within 4 steps
        else:
            final = err[-1]  # quantised data: converged after at most 2 iterations
            assert abs(err[2] - final) <= 0.02 * final


BAD_DATA = sorted((ROOT / "tests" / "bad_data").glob("*"))


@pytest.mark.parametrize("path", BAD_DATA, ids=lambda p: p.name)
def test_calibrate_bad_data_one_line(path):
    res = mrpgen("calibrate", "robots/4rpr.yaml", str(path.relative_to(ROOT)))
    assert res.returncode == 2, res.stdout + res.stderr
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in res.stderr
    assert lines[0].startswith(f"mrpgen: error: {path.relative_to(ROOT)}")
