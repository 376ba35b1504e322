"""A build is all or nothing: killed at any moment it leaves the old or the new package, never
a mix; concurrent builds and first-time compilations end with a valid package and library;
a rebuild in the same process is seen by the loader."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from conftest import ROOT

from mrpgen.codegen.build import build
from mrpgen.package import load_package

ROBOT = ROOT / "robots" / "4rpr.yaml"


def _variant(tmp_path: Path, title: str) -> Path:
    path = tmp_path / f"{title}.yaml"
    path.write_text(ROBOT.read_text().replace(
        "title: Planar 4RPR RA-PKM (3 DOF, 4 prismatic actuators)", f"title: {title}"))
    return path


def _snapshot(folder: Path) -> dict[str, bytes]:
    """The package's files; the casadi extras (*.casadi) are built, not kept in the repository."""
    return {p.name: p.read_bytes() for p in sorted(folder.iterdir())
            if not p.name.endswith(".casadi")}


def _cli(*args, env=None):
    return subprocess.Popen([sys.executable, "-m", "mrpgen.cli", *args], cwd=ROOT,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            env={**os.environ, **(env or {})})


def test_kill_during_build_leaves_old_or_new(tmp_path):
    env = {"MRPGEN_CACHE": str(tmp_path / "cache")}
    old_robot, new_robot = _variant(tmp_path, "old"), _variant(tmp_path, "new")
    out = tmp_path / "gen" / "pkg"
    states = {}
    for which, robot in (("old", old_robot), ("new", new_robot)):
        assert _cli("build", str(robot), "-o", str(out), env=env).wait(300) == 0
        states[which] = _snapshot(out)
    assert states["old"] != states["new"]
    seen = set()
    for delay in (0.3, 0.6, 0.9, 1.2, 1.5, 2.0, 3.0, 15.0):
        assert _cli("build", str(old_robot), "-o", str(out), env=env).wait(300) == 0
        proc = _cli("build", str(new_robot), "-o", str(out), env=env)
        time.sleep(delay)
        proc.send_signal(signal.SIGKILL)
        proc.wait(60)
        now = _snapshot(out)
        assert now in (states["old"], states["new"]), f"a mix after {delay} s"
        seen.add("old" if now == states["old"] else "new")
    assert seen == {"old", "new"}  # killed before and after the swap
    assert load_package(out).NAME == "fourrpr"


def test_concurrent_builds_and_first_compilations(tmp_path):
    env = {"MRPGEN_CACHE": str(tmp_path / "cache")}
    out = tmp_path / "pkg"
    procs = [_cli("build", str(ROBOT), "-o", str(out), env=env) for _ in range(2)]
    for proc in procs:
        _, err = proc.communicate(timeout=300)
        assert proc.returncode == 0, err
    assert _snapshot(out) == {k: v for k, v in _snapshot(ROOT / "generated" / "fourrpr").items()
                              if k in _snapshot(out)}
    code = ("import sys; from mrpgen.package import load_package; "
            "lib = load_package(sys.argv[1]).c_library(); print(lib.ik([0.2, 0.2, 0.0])[0])")
    env2 = {**os.environ, "MRPGEN_CACHE": str(tmp_path / "cache2")}
    loads = [subprocess.Popen([sys.executable, "-c", code, str(out)], env=env2,
                              stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
             for _ in range(3)]
    values = set()
    for proc in loads:
        stdout, err = proc.communicate(timeout=300)
        assert proc.returncode == 0, err
        values.add(stdout.strip())
    assert len(values) == 1
    libs = list((tmp_path / "cache2").rglob("*.so"))
    assert len(libs) == 1 and not [p for p in (tmp_path / "cache2").rglob("*") if p.is_dir()
                                   and p.parent != tmp_path / "cache2"]


@pytest.mark.parametrize("compile_c", [False])
def test_rebuild_in_the_same_process_is_seen(tmp_path, compile_c):
    out = tmp_path / "pkg"
    build(_variant(tmp_path, "first"), out, compile=compile_c)
    first = load_package(out)
    build(_variant(tmp_path, "second"), out, compile=compile_c)
    second = load_package(out)
    assert first.MODEL_HASH != second.MODEL_HASH
    assert "(second)" in second.__doc__ and "(first)" in first.__doc__
