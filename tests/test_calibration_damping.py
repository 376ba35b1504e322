"""The calibration tries a damped first step where weak directions dominate the undamped one
(docs/calibration.md, "Calibration driver").

hexapod7u (U joints with an offset between their axes) has weakly identified directions near
home: the base heights and the offsets trade (planned sigma of a5z about 9 mm at dx = 1e-5).
From the nominal parameters an undamped first step threw a5z 8.6 cm out (the linear model of a
weak direction is poor while the other parameters are still 1 mm off), and the damped steps
then took 146 iterations back along a curved valley; `mrpgen calibrate`'s default 20 stopped
short of the minimum (held-out records predicted to 2.8 dx instead of 1.8 dx).

The records: trial 1 of `bench/study_spatial_calibration.py --robot-file
tests/data/hexapod7u.yaml --design PLAN --keep DIR` (the 90 MRPs of `mrpgen plan
tests/data/hexapod7u.yaml --mrps 90 --dx 1e-5 --criterion A`, measured on the Pinocchio plant of
trial 1, every reading quantised to dx = 1e-5; DIR/train1.csv). Checked without the driver's
Jacobian: the estimate is a minimum of the cost, by the cost alone (a move of a tenth of its
sigma along any of the most weakly identified parameters, either way, raises it), reached
within the default 20 iterations.
"""

from __future__ import annotations

import numpy as np
import pytest
from conftest import ROOT

from mrpgen import calibrate as C
from mrpgen.codegen.build import build
from mrpgen.data import read_measurements
from mrpgen.description import load
from mrpgen.package import c_library, load_package

DX = 1e-5
DATA = ROOT / "tests" / "data"
TRAIN = DATA / "hexapod7u_plan90_t1_train.csv"
WEAKEST = 8  # the parameters of the largest sigma are moved (a cost costs 0.4 s)


@pytest.fixture(scope="module")
def hexa_u(tmp_path_factory):
    path = ROOT / "tests" / "data" / "hexapod7u.yaml"
    out = tmp_path_factory.mktemp("hexapod7u") / "pkg"
    build(path, out)
    return load(path), load_package(out)


def test_weak_directions_converge_within_the_default_iterations(hexa_u):
    robot, pkg = hexa_u
    out = C.run(robot, pkg, str(TRAIN), engine="c", dx=DX)
    assert out["status"] == "converged", out["message"]
    assert len(out["iterations"]) <= 21  # 20 iterations (and the start), below the default 50
    assert out["rank"] == 46 and out["records_used"] >= 88
    names = list(out["sigma"])
    p = np.array([out["parameters"][q] for q in pkg.PARAMETERS])
    sig = np.array([out["sigma"][q] for q in names])
    col = [list(pkg.PARAMETERS).index(q) for q in names]
    assert pkg.PARAMETERS[col[int(np.argmax(sig))]] in {"a4z", "a5z", "a6z"}
    assert sig.max() > 3e-3  # a weak direction (mm), the others well below

    meas = read_measurements(str(TRAIN), robot)
    lib = c_library(pkg)

    def at_start(params):
        """The C driver's screening and cost at params (max_iter = 0)."""
        return lib.calibrate(meas.schemes, meas.readings, meas.passive, meas.weights,
                             params0=params, calibrate=names, max_iter=0)

    def cost(params):
        """(sum of squared weighted residuals / records, records used) at params."""
        c = at_start(params)
        return c["history"][0][-1] ** 2, c["records_used"]

    ok = np.flatnonzero(np.asarray(at_start(p)["record_status"]) == 0)
    assert len(ok) == out["records_used"]
    meas = C._subset(meas, ok)  # the records of the estimate, at every move
    at, used = cost(p)
    assert np.isfinite(at) and used == len(ok)
    for i in np.argsort(-sig)[:WEAKEST]:
        j, s = col[i], sig[i]
        for sign in (1.0, -1.0):
            moved = p.copy()
            moved[j] += sign * s / 10.0
            c2, used2 = cost(moved)
            assert used2 == used and c2 > at, (pkg.PARAMETERS[j], sign, c2, at)
