"""Every library robot self-calibrates end to end on exact simulated data (issue 8 item 4,
issue 9 item 5): Pinocchio plant (nominal + 1 mm / 1 mrad of seeded sign on every calibrated
parameter; the 4RPR the paper's plant) -> MRP records (`mrpgen simulate`'s default points,
``--method events``, encoders without quantisation) -> `mrpgen calibrate` (C driver, gauge
fixed automatically) on all records but the last HELD -> the estimate against the plant's true
parameters by value, the plant moved into the estimate's gauge first
(:func:`mrpgen.experiments.plant.in_gauge`: rigid motions of base and platform for the U-P-S
robots, the length scale for the angle-encoder 4RRR), and the held-out records predicted from
their readings. Quantised data: tests/test_library.py and bench/study_spatial_calibration.py.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from mrpgen import calibrate, description
from mrpgen.experiments import simulate
from mrpgen.experiments.plant import Encoder, in_gauge, write_csv
from mrpgen.package import load_package

ROOT = Path(__file__).resolve().parents[1]
HELD = 6  # records held out and predicted
TOL = 1e-9  # m / rad: exact data, condition <= ~1e3

# robot file: generated folder, MRPs designed (None: the paper's grid), use the driver reading,
# gauges of the estimate (docs/calibration.md, "Every library robot")
LIBRARY = {
    "4rpr": ("fourrpr", None, False, ()),
    "4rrr": ("fourrrr", 24, False, ("scale",)),
    "fivebar3": ("fivebar3", 24, True, ()),
    "hexapod7": ("hexapod7", 50, False, ("base", "platform")),
    "octapod8": ("octapod8", 64, False, ("base", "platform")),
}


def run_library_robot(name: str, tmp: Path) -> tuple:
    folder, mrps, use_driver, gauges = LIBRARY[name]
    robot = description.load(ROOT / "robots" / f"{name}.yaml")
    pkg = load_package(ROOT / "generated" / folder)
    plant = simulate.plant(robot, pkg, {}, 0)
    points = simulate.default_points(robot, None, mrps)
    todo = simulate.pairs(robot, pkg, None, None)
    res = simulate.run(robot, pkg, plant.params, points, todo, Encoder(dx=0.0), mrps=mrps,
                       seed=0, method="events")
    recs = res.records
    train, held = tmp / "train.csv", tmp / "held.csv"
    write_csv(recs[:-HELD], train, robot)
    write_csv(recs[-HELD:], held, robot)
    out = calibrate.run(robot, pkg, str(train), engine="c", use_driver=use_driver,
                        validate=str(held))
    est = np.array([out["parameters"][n] for n in robot.parameter_names])
    true = in_gauge(robot, plant.params, est, (out["held"] or {}).get("parameters", []),
                    gauges)
    return robot, pkg, plant, recs, out, est, true


@pytest.mark.parametrize("name", list(LIBRARY))
def test_self_calibrates_to_the_plant(name, tmp_path):
    robot, pkg, plant, recs, out, est, true = run_library_robot(name, tmp_path)
    assert out["status"] == "converged", out["message"]
    nominal = np.asarray(pkg.NOMINAL, dtype=float)
    cal = [robot.parameter_names.index(n) for n in out["sigma"]]
    # the plant is 1 mm / 1 mrad away from nominal on every calibrated parameter (the 4RPR's
    # k and L... too): the estimate moved there, to within TOL of the plant by value
    assert np.median(np.abs(true - nominal)[cal]) > 5e-4
    err = np.abs(est - true)
    assert err.max() <= TOL, dict(zip(robot.parameter_names, err))
    v = out["validation"]
    assert len(v["records"]) == HELD and v["max"] <= 1e-10, v
    held = (out["held"] or {}).get("parameters", [])
    print(f"\n{name}: {out['records_used']} MRPs, {len(cal)} calibrated, {len(held)} held "
          f"({', '.join(held) or 'none'}), condition {out['condition']:.3g}: |est - plant| "
          f"max {err.max():.2e}, held-out max {v['max']:.2e}")
