"""Forward kinematics reports the pose in its canonical range: planar phi in (-pi, pi]; spatial
pitch in [-pi/2, pi/2], roll and yaw in (-pi, pi] — whatever equivalent start it is given."""

from __future__ import annotations

import math

import numpy as np
import pytest
from conftest import ROOT

from mrpgen.description import load
from mrpgen.package import load_package


def _pkg(name):
    return load_package(ROOT / "generated" / load(ROOT / "robots" / f"{name}.yaml").name)


def _rotation(r, p, y):
    """Rz(y) Ry(p) Rx(r), written out here (independent of the generated code)."""
    cr, sr, cp, sp, cy, sy = math.cos(r), math.sin(r), math.cos(p), math.sin(p), \
        math.cos(y), math.sin(y)
    return np.array([[cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
                     [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
                     [-sp, cp * sr, cp * cr]])


@pytest.mark.parametrize("engine", ["python", "c"])
def test_planar_phi_wrapped(engine):
    pkg = _pkg("4rpr")
    fk = pkg.fk if engine == "python" else pkg.c_library().fk
    x0 = np.array(pkg.HOME) + [0.01, -0.02, 0.1]
    theta = pkg.ik(x0)
    for turns in (-3, -1, 1, 2):
        guess = x0 + [0.0, 0.0, 2 * math.pi * turns + 0.05]
        res = fk(theta, [0, 1, 2], guess)
        assert res.status == pkg.OK
        assert -math.pi < res.x[2] <= math.pi
        assert np.abs(res.x - x0).max() < 1e-12


@pytest.mark.parametrize("engine", ["python", "c"])
def test_spatial_equivalent_euler_angles_give_one_pose(engine):
    pkg = _pkg("hexapod7")
    fk = pkg.fk if engine == "python" else pkg.c_library().fk
    x0 = np.array(pkg.HOME) + [0.01, -0.01, 0.02, 0.05, -0.04, 0.1]
    theta = pkg.ik(x0)
    r, p, y = x0[3:]
    for guess_angles in ([r + math.pi, math.pi - p, y + math.pi],          # the other branch
                         [r - math.pi, -math.pi - p, y + 3 * math.pi],
                         [r + 2 * math.pi, p, y - 4 * math.pi]):
        guess = np.r_[x0[:3], guess_angles]
        assert np.abs(_rotation(*guess_angles) - _rotation(r, p, y)).max() < 1e-12
        res = fk(theta, list(range(6)), guess)
        assert res.status == pkg.OK
        assert -math.pi / 2 <= res.x[4] <= math.pi / 2
        assert -math.pi < res.x[3] <= math.pi and -math.pi < res.x[5] <= math.pi
        assert np.abs(res.x - x0).max() < 1e-12


def test_c_and_python_canonical_poses_agree():
    pkg = _pkg("hexapod7")
    lib = pkg.c_library()
    rng = np.random.default_rng(2)
    x0 = np.array(pkg.HOME)
    theta = pkg.ik(x0 + [0, 0, 0.01, 0.02, 0.03, 0.04])
    for _ in range(10):
        guess = x0 + np.r_[rng.uniform(-0.01, 0.01, 3), rng.uniform(-1, 1, 3) * 0.05
                           + 2 * math.pi * rng.integers(-2, 3, 3)]
        a, b = pkg.fk(theta, list(range(6)), guess), lib.fk(theta, list(range(6)), guess)
        assert a.status == b.status == pkg.OK
        assert np.array_equal(a.x, b.x)
