"""Seeded, bounded fuzz of valid robots (tests/fuzz/geometry.py): random planar and spatial,
frame and point platforms on 3 to 9 prismatic, crank and slider legs. Each must build, or be
refused with one line naming the file (an architectural singularity, a near-singular home);
never an internal error. A built one must close at the generator's home pose and readings and
give those readings back by inverse kinematics, in Python and in C.

Grown from a bug: spatial-frame crank robots failed to build with two internal errors (a crank
out of reach at a sample of the architecture check, a name shared by two program values).
"""

from __future__ import annotations

import os
from collections import Counter

import numpy as np
import pytest
from fuzz.geometry import geometry_cases

from mrpgen.codegen.build import build
from mrpgen.errors import MrpgenError
from mrpgen.package import c_library, load_package

SEED = int(os.environ.get("MRPGEN_FUZZ_SEED", "20261215"))
CASES = int(os.environ.get("MRPGEN_FUZZ_GEOMETRY_CASES", "24"))
COMPILE_EVERY = 4  # every 4th built robot is compiled and its C checked too
GEOMETRY = geometry_cases(CASES, SEED)
OUTCOMES: Counter = Counter()


@pytest.mark.parametrize("case", GEOMETRY, ids=[c.id for c in GEOMETRY])
def test_random_geometry_builds_and_closes_at_home(case, tmp_path):
    path = tmp_path / "robot.yaml"
    path.write_text(case.text, encoding="utf-8")
    compiled = int(case.id.split("-")[1]) % COMPILE_EVERY == 0
    try:
        res = build(path, tmp_path / "out", compile=compiled)
    except MrpgenError as exc:
        msg = str(exc)
        assert "\n" not in msg and str(path) in msg, msg
        assert "internal error" not in msg, f"{msg}\n{case.text}"
        OUTCOMES["refused"] += 1
        return
    OUTCOMES["built"] += 1
    pkg = load_package(res.out_dir)
    x0, t0 = np.array(case.home_pose), np.array(case.home_theta)
    engines = {"python": pkg}
    if compiled:
        engines["c"] = c_library(pkg)
    for name, eng in engines.items():
        assert np.abs(eng.closure(x0, t0)).max() < 1e-12, (name, case.text)
        assert np.abs(eng.ik(x0) - t0).max() < 1e-10, (name, case.text)


def test_most_random_geometries_build():
    """The generator makes robots the builder takes (else the fuzz tests the loader only)."""
    if sum(OUTCOMES.values()) < CASES:
        pytest.skip("run with the whole file")
    assert OUTCOMES["built"] >= CASES // 2, OUTCOMES
