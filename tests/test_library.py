"""Self-calibration of every robot of the library (issue 8, item 4), from the command line.

For each robot: `mrpgen simulate` on the Pinocchio plant (default plant: nominal + 1 mm / 1 mrad
of seeded sign on every calibrated parameter, the 4RPR the paper's plant; default points: MRPs
designed near home; encoders of dx = 1e-5, `--method events`), `mrpgen calibrate --engine c`
(gauge fixed automatically on rank-deficient sets) on the first 3/4 of the records, and the
estimate checked against the plant by value:

* the held-out quarter of the records is predicted from its readings (model MRP at the estimate:
  fit_pose, then mrp): every record within its own quantisation (dx/2 on the passive reading
  and on every locked one, times its sensitivity) + 2 dx, the rms within the rms of those
  bounds, where the nominal model misses by more than 10 dx;
* a full-rank set (nothing held) has every parameter within 4 predicted sigma (+ dx) of the
  plant; a gauge-fixed set is checked on its predictions only (the estimate is the plant in
  another frame).

fivebar3 (point platform, revolute encoders) is calibrated with ``--use-driver``: its passive
readings alone see the distal lengths only as elbow distances (docs/calibration.md, "Point
platforms"); the driver reading at a quantised MRP (the midpoint of the passive reading's
extremal plateau) errs by up to a few dx, so its noise is given as dx, the others dx/sqrt(12).
"""

from __future__ import annotations

import csv
import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from mrpgen import description
from mrpgen.package import load_package

ROOT = Path(__file__).resolve().parents[1]
DX = 1e-5


def mrpgen(*args, check=True):
    res = subprocess.run([sys.executable, "-m", "mrpgen.cli", *map(str, args)], cwd=ROOT,
                         capture_output=True, text=True, timeout=600)
    if check and res.returncode != 0:
        raise AssertionError(f"mrpgen {' '.join(map(str, args))}: exit {res.returncode}\n"
                             f"{res.stdout[-2000:]}\n{res.stderr[-2000:]}")
    return res


def split_csv(path: Path, train: Path, held: Path) -> int:
    rows = list(csv.reader(path.open()))
    head, body = rows[0], rows[1:]
    cut = (3 * len(body)) // 4
    for out, part in ((train, body[:cut]), (held, body[cut:])):
        with out.open("w", newline="") as fh:
            csv.writer(fh).writerows([head, *part])
    return len(body)


def predicted_misses(robot, pkg, path: Path, params) -> tuple[np.ndarray, np.ndarray]:
    """For every record of a CSV: |measured passive reading - model MRP reading at params|
    (inf where the model finds no MRP from the readings), and the part of it the record's own
    quantisation can explain, dx/2 (1 + sum_l |d theta0_i / d theta_l|) (the locked readings'
    sensitivities by central differences of the model MRP)."""
    cal = __import__(pkg.__name__ + ".calibration", fromlist=["fit_pose"])
    lib = pkg.c_library()
    names = list(robot.actuator_names)
    labels = [s.label for s in pkg.SCHEMES]
    miss, own = [], []
    for row in csv.DictReader(path.open()):
        theta = np.array([float(row[n]) for n in names])
        label = f"lock {row['locked']}, drive {row['driver']}, watch "
        s = next(j for j, lab in enumerate(labels) if lab.startswith(label)
                 and row["passive"] in lab[len(label):].split("+"))
        sc = pkg.SCHEMES[s]
        k = [names[i] for i in sc.passive].index(row["passive"])
        guess, _ = cal.fit_pose(theta, params=params)
        res = lib.mrp(s, theta, guess, params, k)
        i = names.index(row["passive"])
        if res.status != pkg.OK:
            miss.append(np.inf)
            own.append(np.inf)
            continue
        miss.append(abs(res.theta[i] - theta[i]))
        gain = 1.0
        for q in sc.locked:
            th = [theta.copy(), theta.copy()]
            th[0][q] += 1e-7
            th[1][q] -= 1e-7
            a, b = (lib.mrp(s, t, res.x, params, k).theta[i] for t in th)
            gain += abs(a - b) / 2e-7
        own.append(DX / 2 * gain)
    return np.array(miss), np.array(own)


# robot file, generated folder, --mrps, extra calibrate options
LIBRARY = {
    "4rpr": ("fourrpr", 24, []),
    "4rrr": ("fourrrr", 40, []),
    "fivebar3": ("fivebar3", 40, ["--use-driver", "--noise", f"{DX / np.sqrt(12)},driver={DX}"]),
    "hexapod7": ("hexapod7", 120, []),
    # 140: 3/4 of them (~94 records for 44 identifiable parameters) leave the estimate's share
    # of a held-out prediction below the 2 dx allowed for it below, as hexapod7's 120 do
    "octapod8": ("octapod8", 140, []),
}


_CACHE: dict = {}


@pytest.fixture(scope="module")
def plant_data(tmp_path_factory):
    """calibrate_from_plant(name), once per robot for the module."""
    def get(name):
        if name not in _CACHE:
            _CACHE[name] = calibrate_from_plant(tmp_path_factory.mktemp(name), name)
        return _CACHE[name]
    return get


def calibrate_from_plant(tmp_path, name):
    """simulate -> split -> calibrate the first 3/4 (C engine), as the module docstring."""
    folder, mrps, extra = LIBRARY[name]
    robot = description.load(ROOT / "robots" / f"{name}.yaml")
    pkg = load_package(ROOT / "generated" / folder)
    data = tmp_path / "mrp.csv"
    sim = mrpgen("simulate", f"robots/{name}.yaml", "--dx", DX, "--mrps", mrps, "--method",
                 "events", "--seed", 0, "-o", data)
    plant = json.loads(Path(f"{data}.plant.json").read_text())
    true = np.array([plant["parameters"][n] for n in robot.parameter_names])
    train, held = tmp_path / "train.csv", tmp_path / "held.csv"
    n = split_csv(data, train, held)
    res = mrpgen("calibrate", f"robots/{name}.yaml", train, "--engine", "c", "--dx", DX,
                 *extra, "--json", check=False)
    out = json.loads(res.stdout)
    return robot, pkg, sim, plant, true, n, held, out, tmp_path


def check_against_plant(robot, pkg, true, held, out):
    assert out["status"] == "converged", out["message"]
    est = np.array([out["parameters"][n] for n in robot.parameter_names])
    miss, own = predicted_misses(robot, pkg, held, est)
    nominal, _ = predicted_misses(robot, pkg, held, np.asarray(pkg.NOMINAL, dtype=float))
    assert len(miss) >= 3
    # every held-out record within its own quantisation + 2 dx (the estimate's own error: with
    # as few records as here a held-out record's prediction error is of the order of dx),
    # the rms within the rms of the own-quantisation bounds (a uniform error's rms is 1/sqrt(3)
    # of its bound: the rest is left for the estimate's error)
    assert np.all(miss <= own + 2 * DX), np.c_[miss, own].round(7)
    assert np.sqrt(np.mean(miss**2)) <= np.sqrt(np.mean(own**2)), (miss / DX).round(2)
    assert np.median(nominal[np.isfinite(nominal)]) > 10 * DX  # the plant is not nominal
    print(f"\n{robot.name}: {out['records_used']} MRPs calibrated, rank {out['rank']}, "
          f"{len((out.get('held') or {}).get('parameters', []))} held; {len(miss)} held out: "
          f"max {miss.max() / DX:.2f} dx, rms {np.sqrt(np.mean(miss**2)) / DX:.2f} dx (own "
          f"quantisation rms bound {np.sqrt(np.mean(own**2)) / DX:.2f} dx), nominal model "
          f"median {np.median(nominal[np.isfinite(nominal)]) / DX:.0f} dx")
    if not out.get("held"):
        sigma = np.array([out["sigma"].get(n, 0.0) for n in robot.parameter_names])
        err = np.abs(est - true)
        assert np.all(err <= 4 * sigma + DX), dict(zip(robot.parameter_names, err / sigma))
    return miss


def test_4rpr(plant_data):
    """Full rank (5 parameters): the estimate matches the paper's plant within 4 sigma."""
    robot, pkg, sim, plant, true, n, held, out, folder = plant_data("4rpr")
    assert plant["plant"] == "paper" and n == 24
    assert not out.get("held") and out["rank"] == 5
    check_against_plant(robot, pkg, true, held, out)


def test_hexapod7(plant_data):
    """7 U-P-S, 49 parameters: gauge fixed (rank < 49), held-out MRPs predicted to <= 3 dx."""
    robot, pkg, sim, plant, true, n, held, out, folder = plant_data("hexapod7")
    assert plant["plant"] == "perturbed" and n >= 60
    check_against_plant(robot, pkg, true, held, out)


def test_octapod8(plant_data):
    """8 U-P-S, rho = 2 (every watched actuator of a scheme measured), 56 parameters: gauge
    fixed, held-out MRPs predicted."""
    robot, pkg, sim, plant, true, n, held, out, folder = plant_data("octapod8")
    assert plant["plant"] == "perturbed" and n >= 60
    rows = list(csv.DictReader((folder / "mrp.csv").open()))
    watched = {(r["locked"], r["driver"]) for r in rows}
    both = [w for w in watched if len({r["passive"] for r in rows
                                       if (r["locked"], r["driver"]) == w}) == 2]
    assert both  # schemes with both watched actuators measured
    check_against_plant(robot, pkg, true, held, out)


def test_4rrr(plant_data):
    """Planar 4 R-R-R (crank legs, revolute encoders in rad: dx = 1e-5 rad). Limitation: near
    home most draws of most schemes are rejected (driver near its own reversal, or too little
    clearance), so only 5 of the 12 schemes give records (most of them two schemes); they
    identify 13 of the 14 parameters (LV held); held-out MRPs predicted."""
    robot, pkg, sim, plant, true, n, held, out, folder = plant_data("4rrr")
    assert plant["plant"] == "perturbed" and n == 40
    check_against_plant(robot, pkg, true, held, out)


def test_fivebar3(plant_data):
    """Point platform, 3 R-R-R arms (d2 != d1, LB the scale reference): MRPs near home on at
    least 4 of the 6 schemes, all three indicator subsets; with the driver readings full rank
    (10 parameters), every parameter within 4 predicted sigma of the plant, held-out MRPs
    predicted."""
    robot, pkg, sim, plant, true, n, held, out, folder = plant_data("fivebar3")
    assert plant["plant"] == "perturbed" and n == 40
    rows = list(csv.DictReader((folder / "mrp.csv").open()))
    assert len({(r["locked"], r["driver"]) for r in rows}) >= 4
    assert len({frozenset((r["locked"], r["passive"])) for r in rows}) == 3
    assert not out.get("held") and out["rank"] == 10 == len(out["sigma"])
    check_against_plant(robot, pkg, true, held, out)
