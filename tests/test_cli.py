"""The command line: build, schemes, verify, and one-line errors without tracebacks."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest
from conftest import ROOT

BAD = sorted((ROOT / "tests" / "bad_robots").glob("*"))


def mrpgen(*args: str, cwd: Path = ROOT) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "mrpgen.cli", *args], cwd=cwd,
                          capture_output=True, text=True, timeout=300)


@pytest.mark.parametrize("robot,count,indicators", [("4rpr", 12, 4), ("hexapod7", 42, 7)])
def test_schemes(robot, count, indicators):
    res = mrpgen("schemes", f"robots/{robot}.yaml", "--json")
    assert res.returncode == 0, res.stderr
    data = json.loads(res.stdout)
    assert len(data["schemes"]) == count and len(data["indicators"]) == indicators
    text = mrpgen("schemes", f"robots/{robot}.yaml").stdout
    assert f"{count} actuation schemes" in text


def test_build_writes_and_compiles(tmp_path):
    res = mrpgen("build", "robots/4rpr.yaml", "-o", str(tmp_path / "out"))
    assert res.returncode == 0, res.stderr
    assert "m = 4 actuators, dof = 3, rho = 1, 12 schemes" in res.stdout
    assert "compile" in res.stdout
    for name in ("fourrpr.c", "fourrpr.h", "__init__.py", "cbinding.py"):
        assert (tmp_path / "out" / name).read_text() == (ROOT / "generated" / "fourrpr"
                                                          / name).read_text()


def test_verify_passes_and_detects_a_stale_package(tmp_path):
    res = mrpgen("verify", "robots/4rpr.yaml", "--samples", "10")
    assert res.returncode == 0, res.stdout + res.stderr
    assert "all within tolerance" in res.stdout
    # a package generated from another robot file is refused, not silently compared
    res = mrpgen("verify", "robots/4rpr.yaml", "-g", "generated/hexapod7", "--samples", "2")
    assert res.returncode == 1 and "is stale" in res.stdout


@pytest.mark.parametrize("path", BAD, ids=lambda p: p.name)
def test_bad_robot_gives_one_line_error(path):
    res = mrpgen("build", str(path.relative_to(ROOT)), "--no-compile", "-o", "/nonexistent")
    assert res.returncode == 2, res.stdout + res.stderr
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1, res.stderr
    assert "Traceback" not in res.stderr
    assert lines[0].startswith(f"mrpgen: error: {path.relative_to(ROOT)}")


def test_missing_file():
    res = mrpgen("schemes", "robots/nope.yaml")
    assert res.returncode == 2 and "cannot read file" in res.stderr
