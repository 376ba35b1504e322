"""mrpgen as a user installs it: a wheel in a fresh virtual environment, used in an empty folder
outside the repository (templates ship inside the package; nothing reads the checkout)."""

from __future__ import annotations

import ast
import os
import shutil
import subprocess
import sys

import pytest
import tomllib
from conftest import ROOT

pytestmark = pytest.mark.skipif(shutil.which("gcc") is None, reason="needs gcc")


def test_every_subpackage_ships():
    config = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["setuptools"]
    packages = set(config["packages"])
    on_disk = {".".join(p.parent.relative_to(ROOT).parts)
               for p in (ROOT / "mrpgen").rglob("__init__.py")}
    assert on_disk <= packages, on_disk - packages
    templates = {".".join(("mrpgen", "templates", *p.relative_to(ROOT / "templates").parts))
                 for p in (ROOT / "templates").rglob("*") if p.is_dir()} | {"mrpgen.templates"}
    assert templates <= packages, templates - packages
    runtime = {".".join(p.relative_to(ROOT).parts) for p in (ROOT / "mrpgen" / "runtime").rglob("*")
               if p.is_dir() and p.name != "__pycache__"} | {"mrpgen.runtime"}
    assert runtime <= packages, runtime - packages


def run(cmd, cwd, env=None, timeout=900):
    res = subprocess.run(cmd, cwd=cwd, capture_output=True, text=True, timeout=timeout,
                         env={**os.environ, **(env or {})})
    assert res.returncode == 0, f"{cmd}: {res.stdout[-2000:]}\n{res.stderr[-2000:]}"
    return res


def test_wheel_in_a_fresh_venv(tmp_path):
    dist, venv, work = tmp_path / "dist", tmp_path / "venv", tmp_path / "work"
    run([sys.executable, "-m", "pip", "wheel", "-q", "--no-deps", "-w", str(dist), str(ROOT)],
        cwd=tmp_path)
    wheel = next(dist.glob("mrpgen-*.whl"))
    run([sys.executable, "-m", "venv", str(venv)], cwd=tmp_path)
    py = venv / "bin" / "python"
    run([str(py), "-m", "pip", "install", "-q", str(wheel)], cwd=tmp_path)
    work.mkdir()
    shutil.copy(ROOT / "robots" / "4rpr.yaml", work / "4rpr.yaml")
    env = {"MRPGEN_CACHE": str(tmp_path / "cache"), "PYTHONPATH": ""}
    mrpgen = str(venv / "bin" / "mrpgen")
    version = run([mrpgen, "--version"], work, env).stdout
    assert version.strip() == f"mrpgen {_version()}"
    where = run([str(py), "-c", "import mrpgen; print(mrpgen.__file__)"], work, env).stdout
    assert str(venv) in where and str(ROOT) not in where
    run([mrpgen, "build", "4rpr.yaml"], work, env)
    assert (work / "generated" / "fourrpr" / "fourrpr.c").read_text() == \
        (ROOT / "generated" / "fourrpr" / "fourrpr.c").read_text()
    run([mrpgen, "verify", "4rpr.yaml", "--samples", "10"], work, env)
    run([mrpgen, "simulate", "4rpr.yaml", "--points", "grid", "--method", "events",
         "-o", "mrp.csv"], work, env)
    out = run([mrpgen, "calibrate", "4rpr.yaml", "mrp.csv"], work, env).stdout
    assert "5 parameters from 32 MRPs" in out


def _version() -> str:
    tree = ast.parse((ROOT / "mrpgen" / "__init__.py").read_text())
    return next(n.value.value for n in tree.body if isinstance(n, ast.Assign)
                and n.targets[0].id == "__version__")
