"""Diagnostics (issue 8, item 6): the loader warns of delta-subsets nearly singular at home;
verify names the sample, subset and quantity of a failure and compares poses as placements
(angles modulo 2 pi, equivalent roll/pitch/yaw triples)."""

from __future__ import annotations

import math
import subprocess
import sys

import numpy as np
import pytest
from conftest import ROBOT_FILES, ROOT
from test_verify_engines import _Pkg

from mrpgen import description as D
from mrpgen.verify import compare, pose_error

FOURRPR = (ROOT / "robots" / "4rpr.yaml").read_text()
#: A2 moved onto the line through B and C at home: legs 1, 2 and 4 meet at C (singular subset)
NEARLY_SINGULAR = FOURRPR.replace("A2: [LH, 0]", "A2: [LH, 0.2005]")


def write(tmp_path, text, name="robot.yaml"):
    path = tmp_path / name
    path.write_text(text)
    return path


def test_library_robots_load_without_warnings():
    for path in [*ROBOT_FILES, ROOT / "tests" / "data" / "decapod10.yaml"]:
        robot = D.load(path)
        assert robot.warnings == (), (path.name, robot.warnings)
        worst = min(s for _, s in D.subset_conditioning(robot))
        assert worst >= D.NEAR_SINGULAR, path.name


def test_subset_conditioning_of_a_chain_robot_is_a_clear_error():
    """Chain legs have no distance rows: a ValueError naming the robot and the chain function,
    not an AttributeError from inside the expression evaluator."""
    robot = D.load(ROOT / "tests" / "data" / "hexapod7u.yaml")
    with pytest.raises(ValueError, match="hexapod7u has chain legs.*chain_subset_warnings"):
        D.subset_conditioning(robot)


def test_nearly_singular_subset_is_warned(tmp_path):
    robot = D.load(write(tmp_path, NEARLY_SINGULAR))
    assert len(robot.warnings) == 1, robot.warnings
    (w,) = robot.warnings
    assert "3-subset theta1+theta2+theta4 is nearly singular at the home pose" in w
    sigma = float(w.split("normalised sigma_min ")[1].split()[0])
    assert 0 < sigma < D.NEAR_SINGULAR
    assert "\n" not in w
    # the warning is not part of the model: same description otherwise
    assert D.load(write(tmp_path, FOURRPR, "ok.yaml")).warnings == ()


def test_many_nearly_singular_subsets_are_capped():
    robot = D.load(ROOT / "robots" / "octapod8.yaml")
    lines = D.subset_warnings(robot, threshold=1.0)  # every subset is "nearly singular"
    assert len(lines) == D.MAX_SUBSET_WARNINGS + 1
    assert lines[-1].startswith(f"legs: {28 - D.MAX_SUBSET_WARNINGS} more nearly singular")


def test_build_prints_the_warning_on_stderr(tmp_path):
    path = write(tmp_path, NEARLY_SINGULAR)
    res = subprocess.run([sys.executable, "-m", "mrpgen.cli", "build", str(path), "--no-compile",
                          "-o", str(tmp_path / "out")], cwd=ROOT, capture_output=True, text=True)
    assert res.returncode == 0, res.stderr
    lines = res.stderr.splitlines()
    assert len(lines) == 1 and lines[0].startswith(f"mrpgen: warning: {path}: legs: the "
                                                   "3-subset theta1+theta2+theta4"), lines


def test_pose_error_modulo_two_pi_and_equivalent_euler_triples():
    spatial = D.load(ROOT / "robots" / "hexapod7.yaml")
    planar = D.load(ROOT / "robots" / "4rpr.yaml")
    point = D.load(ROOT / "robots" / "fivebar3.yaml")
    x = np.array([0.01, -0.02, 0.5, 0.1, -0.2, 0.3])
    r, p, y = x[3:]
    other = np.r_[x[:3], r + math.pi, math.pi - p, y + math.pi]  # the other rpy branch
    assert np.abs(D.rotation("spatial", x) - D.rotation("spatial", other)).max() < 1e-15
    assert pose_error(spatial, x, other) < 1e-14
    assert pose_error(spatial, x, x + np.r_[0, 0, 0, 2 * math.pi, -4 * math.pi, 2 * math.pi]) \
        < 1e-14
    assert abs(pose_error(spatial, x, x + np.r_[0, 0, 0, 0, 0, 1e-6]) - 1e-6) < 1e-12
    assert abs(pose_error(spatial, x, x + np.r_[0, 3e-6, 0, 0, 0, 0]) - 3e-6) < 1e-15
    assert pose_error(planar, [0.2, 0.2, 0.1], [0.2, 0.2, 0.1 - 2 * math.pi]) < 1e-14
    assert abs(pose_error(planar, [0.2, 0.2, 3.1], [0.2, 0.2, -3.1]) - (2 * math.pi - 6.2)) \
        < 1e-12
    assert abs(pose_error(point, [0.1, 0.2], [0.1, 0.2 + 1e-3]) - 1e-3) < 1e-15
    assert math.isinf(pose_error(spatial, x, np.r_[x[:5], np.nan]))


class _WrongFK:
    """The C library with fk of one subset off by 1e-6 in x, and every fk result moved to an
    equivalent roll/pitch/yaw triple (modulo 2 pi): only the first is an error."""

    def __init__(self, lib, subset, spatial):
        self._lib, self._subset, self._spatial = lib, tuple(subset), spatial

    def __getattr__(self, name):
        return getattr(self._lib, name)

    def fk(self, theta, select, guess=None, params=None):
        res = self._lib.fk(theta, select, guess, params)
        x = np.array(res.x)
        if self._spatial:
            x[3:] = [x[3] + math.pi, math.pi - x[4], x[5] - math.pi]
        if tuple(select) == self._subset:
            x[0] += 1e-6
        return type(res)(x, res.status, res.iterations)


def test_verify_names_sample_subset_and_quantity():
    from mrpgen.package import load_package

    robot = D.load(ROOT / "robots" / "hexapod7.yaml")
    pkg = load_package(ROOT / "generated" / robot.name)
    bad = _Pkg(pkg, _WrongFK(pkg.c_library(), pkg.SUBSETS[2], True))
    failures = compare(robot, bad, samples=2, seed=1, fd_groups=1).failures()
    fk = [f for f in failures if f.startswith("c: fk ")]
    assert fk and all("(worst at sample " in f for f in fk), failures
    names = "+".join(robot.actuator_names[i] for i in pkg.SUBSETS[2])
    assert all(f"subset 2 ({names})" in f for f in fk), fk
    # the equivalent Euler triples of every other subset are not errors
    assert not any(f.startswith("python:") for f in failures), failures
    assert all(f.startswith("c: fk") for f in failures), failures
