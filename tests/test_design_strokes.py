"""`mrpgen identify --design` refuses design points outside the actuator strokes, as
`plan.read` does (one shared check, ``identify.check_strokes``): one line naming the file, the
point and the actuator with its stroke, exit 2, no traceback."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest
from fuzz.runner import ROOT, TRACEBACK

ROBOT = ROOT / "robots" / "4rpr.yaml"
GEN = ROOT / "generated" / "fourrpr"
# scheme 0 locks theta1 + theta2 (strokes [0.02, 0.75] m); its MRP at (0.3, 0.3) lies inside
GOOD = {"scheme": 0, "locked": {"theta1": 0.3, "theta2": 0.3}}


def _identify(path):
    return subprocess.run([sys.executable, "-m", "mrpgen.cli", "identify", str(ROBOT), "-g",
                           str(GEN), "--design", str(path)], cwd=ROOT, capture_output=True,
                          text=True, timeout=300)


@pytest.mark.parametrize("bad, needle", [
    # a locked reading beyond its stroke (its model MRP exists: it was analysed silently)
    ({"scheme": 0, "locked": {"theta1": 0.9, "theta2": 0.3}},
     "points[1]: the locked reading has theta1 = 0.9, outside its stroke [0.02, 0.75]"),
    # locked readings inside, but the MRP's driver reading theta2 = 0.758 is beyond the stroke
    ({"scheme": 2, "locked": {"theta1": 0.74, "theta3": 0.3}},
     "points[1]: the model MRP has theta2 = 0.758056, outside its stroke [0.02, 0.75]"),
])
def test_identify_design_outside_strokes_is_refused(tmp_path, bad, needle):
    path = tmp_path / "design.json"
    path.write_text(json.dumps({"points": [GOOD, bad]}))
    res = _identify(path)
    assert TRACEBACK not in res.stderr
    assert res.returncode == 2 and res.stdout == "", (res.returncode, res.stderr)
    assert res.stderr == f"mrpgen: error: {path}: {needle}\n", res.stderr


def test_identify_design_inside_strokes_runs(tmp_path):
    path = tmp_path / "design.json"
    path.write_text(json.dumps({"points": [GOOD]}))
    res = _identify(path)
    assert res.returncode == 0 and TRACEBACK not in res.stderr, res.stderr
