"""The build's architecture check when no random sample near home closes every leg
(``closure.check_architecture``): `mrpgen build` refuses the robot with one line naming the
file, no traceback, nothing written.

The robot is fivebar3's geometry with arm 3 a crank of 0.28 m and a distal link of 1e-7 m:
home (0.2, 0.22) lies 0.28 m from A3, so that arm closes there (the loader accepts the file),
but its reach is an annulus 2e-7 m wide, and every sample the check draws (within 0.02 m of
home, parameters 1e-3 off) leaves it: a math domain error, skipped, for every draw."""

from __future__ import annotations

import math
import subprocess
import sys

from fuzz.runner import ROOT, TRACEBACK

from mrpgen import description
from mrpgen.model.closure import ARCHITECTURE_DRAWS

D3 = 1e-7  # the distal link of arm 3 (m)
# arm 3's home reading: the elbow 0.28 m from A3, D3 from P = home (isosceles triangle)
THETA3 = -math.pi / 2 + 2 * math.asin(D3 / (2 * 0.28))

ROBOT = f"""\
mrpgen: 1
name: outofreach
title: Five-bar whose third arm reaches a 2e-7 m annulus only
space: planar
dof: 2
platform_type: point

parameters:
  LB: {{nominal: 0.4, unit: m, calibrate: false, doc: scale reference}}
  a1: {{nominal: 0.2, unit: m, doc: crank 1}}
  a2: {{nominal: 0.2, unit: m, doc: crank 2}}
  a3: {{nominal: 0.28, unit: m, doc: crank 3}}
  d1: {{nominal: 0.25, unit: m, doc: link 1}}
  d2: {{nominal: 0.3, unit: m, doc: link 2}}

base:
  A1: [0, 0]
  A2: [LB, 0]
  A3: [0.2, 0.5]

platform:
  P: [0, 0]

legs:
  - {{name: arm1, base: A1, platform: P, joints: [R, R, R], actuated: 1, actuator: theta1,
     offset: 0, crank: [a1, 0], length: d1, stroke: [-1.4, 1.1]}}
  - {{name: arm2, base: A2, platform: P, joints: [R, R, R], actuated: 1, actuator: theta2,
     offset: 0, crank: [a2, 0], length: d2, stroke: [-3.98, -1.48]}}
  - {{name: arm3, base: A3, platform: P, joints: [R, R, R], actuated: 1, actuator: theta3,
     offset: 0, crank: [a3, 0], length: {D3!r}, stroke: [-2.5, -0.5]}}

home:
  pose: [0.2, 0.22]
  theta: {{theta1: -0.15051655430094613, theta2: -2.732551597565303, theta3: {THETA3!r}}}
"""


def test_no_sample_near_home_closes_is_one_line(tmp_path):
    path = tmp_path / "outofreach.yaml"
    path.write_text(ROBOT)
    description.load(path)  # the loader accepts it: every leg closes at home
    out = tmp_path / "out"
    res = subprocess.run([sys.executable, "-m", "mrpgen.cli", "build", str(path), "-o",
                          str(out)], cwd=ROOT, capture_output=True, text=True, timeout=600)
    assert TRACEBACK not in res.stderr + res.stdout
    assert res.returncode == 2, (res.returncode, res.stderr)
    assert res.stderr == (
        f"mrpgen: error: {path}: home: no leg configuration closes near the home pose "
        f"(every one of {ARCHITECTURE_DRAWS * 20} samples within 0.02 of it leaves some "
        "leg's reach)\n"), res.stderr
    assert not out.exists()
