"""Robust estimation in mrpgen calibrate (docs/calibration.md, "Noise model", "Outliers",
"Held-out validation"), checked by value.

* outliers: the paper's 32-record grid simulated on the Pinocchio plant (Δx = 1e-4), 1, 2 and 5
  records corrupted by 5·Δx .. 5 cm: every corrupted CSV line flagged (outlier test or
  screening), no clean line flagged, the estimate's error within 2x of the clean fit's; both
  engines; the clean file flags nothing;
* sigma propagated from a per-kind noise model against a seeded Monte Carlo of calibrations
  (C driver, noise on every reading, locked and passive of different size): ratio 0.8..1.25
  for the 5 parameters of the 4RPR (also with --use-driver: correlated rows) and the 14 base
  parameters of fourrpr20 (gauge-fixed); the
  predicted standard deviation of every residual (hat matrix, locked propagation) against the
  Monte Carlo spread of the driver's residuals;
* --validate: the expected sd of every held-out prediction error against a Monte Carlo; the
  prediction errors of the training file are its residuals; exact fourrpr20
  records held out are predicted to 1e-10 by a gauge-fixed estimate that differs from the
  plant by a rigid motion (gauge-invariant);
* bad --noise / --validate input: one-line errors.
"""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest
from conftest import ROOT
from test_identify import _exact_records, f20, f20_records  # noqa: F401 (fixtures)

from mrpgen import calibrate as C
from mrpgen import identify as I
from mrpgen.data import write_measurements
from mrpgen.description import load
from mrpgen.experiments.plant import paper_plant_params
from mrpgen.package import load_package

DX = 1e-4
TRIALS = 300


@pytest.fixture(scope="module")
def rpr():
    return load(ROOT / "robots" / "4rpr.yaml"), load_package(ROOT / "generated" / "fourrpr")


@pytest.fixture(scope="module")
def grid_csv(tmp_path_factory):
    """The paper's grid on the plant, quantised to Δx (the command of docs/calibration.md,
    with the sweep's exact limit, 2.5x faster; the same calibration figures)."""
    path = tmp_path_factory.mktemp("robust") / "mrp.csv"
    subprocess.run([sys.executable, "-m", "mrpgen.cli", "simulate", "robots/4rpr.yaml",
                    "--points", "grid", "--dx", str(DX), "--seed", "0", "--method", "events",
                    "-o", str(path)],
                   cwd=ROOT, check=True, capture_output=True)
    return path


def _error(out, pkg, true):
    """Mean |pi - pi_true| in Δx (as fig4)."""
    est = np.array([out["parameters"][q] for q in pkg.PARAMETERS])
    return float(np.mean(np.abs(est - true))) / DX


def _corrupt(src, dst, lines, offsets):
    """Add offsets [m] to the passive reading of the records at CSV ``lines``."""
    text = src.read_text().splitlines()
    head = text[0].split(",")
    for ln, off in zip(lines, offsets):
        f = text[ln - 1].split(",")
        col = head.index(f[head.index("passive")])
        f[col] = repr(float(f[col]) + off)
        text[ln - 1] = ",".join(f)
    dst.write_text("\n".join(text) + "\n")


@pytest.fixture(scope="module")
def clean(rpr, grid_csv):
    robot, pkg = rpr
    out = C.run(robot, pkg, str(grid_csv), engine="c", dx=DX)
    return out, _error(out, pkg, paper_plant_params(robot))


def test_clean_file_flags_nothing(clean):
    out, err = clean
    assert out["status"] == "converged" and out["outliers"] == [] and out["records_used"] == 32
    assert out["outlier_threshold"] == C.OUTLIER_THRESHOLD
    assert max(abs(r["normalised"]) for r in out["record_residuals"]) < 3.0
    assert 1.0 < err < 6.0  # the paper's grid: ~3.2 dx (docs/calibration.md)


CASES = [
    ([5], [5 * DX]),
    ([17], [0.03]),
    ([5, 20], [5 * DX, 0.05]),
    ([3, 9, 14, 22, 30], [5 * DX] * 5),
    ([3, 9, 14, 22, 30], [5 * DX, -50 * DX, 1e-3, -0.01, 0.05]),
]


@pytest.mark.parametrize("engine", ["python", "c"])
@pytest.mark.parametrize("lines, offsets", CASES)
def test_corrupted_records_are_flagged_and_the_estimate_holds(rpr, grid_csv, clean, tmp_path,
                                                              lines, offsets, engine):
    if engine == "python" and len(lines) < 5 and offsets[-1] < 0.01:
        pytest.skip("the two engines agree bit for bit; python on the heavy cases only")
    robot, pkg = rpr
    path = tmp_path / "bad.csv"
    _corrupt(grid_csv, path, lines, offsets)
    out = C.run(robot, pkg, str(path), engine=engine, dx=DX)
    assert out["status"] == "converged", out["message"]
    flagged = {f["line"] for f in out["outliers"]}
    screened = {e["line"] for e in out["records_excluded"]}
    assert flagged | screened == set(lines), (flagged, screened)
    assert out["records_used"] == 32 - len(lines)
    err = _error(out, pkg, paper_plant_params(robot))
    assert err <= 2 * clean[1], (err, clean[1])
    for f in out["outliers"]:  # reported at the final estimate, in dx, with its scheme
        off = offsets[lines.index(f["line"])] / DX
        assert f["scheme"].startswith("lock theta1+theta4") and f["reason"]
        if np.isfinite(f["residual"]):
            assert abs(f["residual"] - off) < 0.5 * abs(off) + 2
    # nothing left beyond the threshold
    assert max(abs(r["normalised"]) for r in out["record_residuals"]) <= C.OUTLIER_THRESHOLD


def test_outlier_test_off_keeps_the_bad_record(rpr, grid_csv, clean, tmp_path):
    """The same 50 dx record with the test off: used, and the estimate ruined (the issue's
    85 dx case; this is what the test prevents)."""
    robot, pkg = rpr
    path = tmp_path / "bad.csv"
    _corrupt(grid_csv, path, [5], [50 * DX])
    out = C.run(robot, pkg, str(path), engine="c", dx=DX, outlier_test=False)
    assert out["outliers"] == [] and out["records_used"] == 32
    assert _error(out, pkg, paper_plant_params(robot)) > 10 * clean[1]
    # without a noise model the test runs on request, normalised by a robust scale
    out = C.run(robot, pkg, str(path), engine="c", outlier_threshold=4.0)
    assert [f["line"] for f in out["outliers"]] == [5] and out["residual_unit"] == "m"


def test_a_fit_that_does_not_converge_excludes_nothing_without_an_outlier(rpr, grid_csv):
    """One iteration only: not converged, no residual stands out: every record kept."""
    robot, pkg = rpr
    out = C.run(robot, pkg, str(grid_csv), engine="c", dx=DX, max_iter=1)
    assert out["status"] == "no_convergence" and out["outliers"] == []
    assert out["records_used"] == 32


# ----------------------------------------------------------------------------- sigma


def _monte_carlo(pkg, schemes, passive, exact, names, sig, trials, seed, use_driver=False):
    """Calibrations (C driver) of ``exact`` readings with Gaussian noise per kind: the spread
    of the estimate of ``names`` and of every record's residual."""
    lib = pkg.c_library()
    rng = np.random.default_rng(seed)
    cols = [list(pkg.PARAMETERS).index(q) for q in names]
    s = np.zeros_like(exact)
    for r, sc in enumerate(pkg.SCHEMES[j] for j in schemes):
        s[r, list(sc.locked)] = sig["locked"]
        s[r, sc.passive[passive[r]]] = sig["passive"]
        s[r, sc.driver] = sig["driver"]
    est, res = [], []
    for _ in range(trials):
        noisy = exact + s * rng.standard_normal(exact.shape)
        c = lib.calibrate(schemes, noisy, passive, calibrate=names, use_driver=use_driver)
        assert c["status"] == "ok" and c["records_used"] == len(exact), c["status"]
        est.append(c["parameters"][cols])
        res.append(np.asarray(c["residuals"])[:, 0])
    return np.array(est).std(axis=0, ddof=1), np.array(res).std(axis=0, ddof=1)


def _exact_csv(robot, pkg, rec, true, path):
    rec, exact = _exact_records(pkg, rec, true)
    write_measurements(path, robot, rec.schemes, rec.passive, exact)
    return rec, exact


SIG = {"locked": 1e-5, "driver": 1.5e-5, "passive": 2e-5}


def _reading_sd(pkg, rec, exact):
    """Per record and reading, the noise sd of SIG: locked and passive readings noisy, the
    driver's and the unread legs' exact."""
    s = np.zeros_like(exact)
    for r, j in enumerate(rec.schemes):
        sc = pkg.SCHEMES[j]
        s[r, list(sc.locked)] = SIG["locked"]
        s[r, sc.passive[rec.passive[r]]] = SIG["passive"]
    return s


@pytest.mark.parametrize("which", ["fourrpr", "fourrpr-driver", "fourrpr20"])
def test_propagated_sigma_matches_a_monte_carlo(which, rpr, f20, f20_records,  # noqa: F811
                                                tmp_path):
    """--use-driver (fourrpr-driver): two residual rows per record, correlated through the
    shared locked readings (the pair covariance)."""
    drv = which == "fourrpr-driver"
    if which.startswith("fourrpr") and which != "fourrpr20":
        robot, pkg = rpr
        rec = I.random_candidates(robot, pkg, per_scheme=6, seed=0)
        names, offset = None, 1e-3
    else:
        (robot, pkg), rec = f20, f20_records
        names, offset = list(pkg.PARAMETERS), 1e-3
    rng = np.random.default_rng(5)
    true = pkg.NOMINAL + offset * rng.uniform(-1, 1, pkg.NPARAMS)
    path = tmp_path / "exact.csv"
    rec, exact = _exact_csv(robot, pkg, rec, true, path)
    noise = ",".join(f"{k}={v}" for k, v in SIG.items())
    out = C.run(robot, pkg, str(path), names=names, engine="c", noise=noise, use_driver=drv)
    assert out["status"] == "converged" and out["records_used"] == len(exact)
    assert out["sigma_source"].startswith("noise model")
    base = list(out["sigma"])
    assert len(base) == (14 if which == "fourrpr20" else 5)
    sd_est, sd_res = _monte_carlo(pkg, rec.schemes, rec.passive, exact, base, SIG, TRIALS, 11,
                                  drv)
    ratio = np.array([out["sigma"][q] for q in base]) / sd_est
    assert np.all((ratio > 0.8) & (ratio < 1.25)), dict(zip(base, ratio.round(3)))
    # the predicted sd of every residual (1 - h_kk and the locked propagation)
    stats = C._propagate(robot, pkg, C._subset(_meas(rec, exact), range(len(exact))),
                         dict(out, _residuals=[{"line": ln} for ln in range(2, 2 + len(exact))]),
                         C.noise_model(SIG), drv)
    rr = stats["sd"][: len(exact)] / sd_res
    assert np.all((rr > 0.8) & (rr < 1.25)), rr.round(3)
    # the passive-only figure (the driver's old assumption) misses
    passive_only = C.run(robot, pkg, str(path), names=names, engine="c", use_driver=drv,
                         noise={"locked": 0.0, "driver": SIG["driver"],
                                "passive": SIG["passive"]})
    assert max(sd_est[j] / passive_only["sigma"][q] for j, q in enumerate(base)) > 1.3


def test_expected_validation_error_matches_a_monte_carlo(rpr, tmp_path):
    """--validate under a noise model: the expected sd of every held-out prediction error,
    sqrt(var(e) + J C J^T), against calibrations on noisy training records (C driver) that
    predict noisy held-out records (C mrp from their locked readings)."""
    robot, pkg = rpr
    rec = I.random_candidates(robot, pkg, per_scheme=6, seed=0)
    true = pkg.NOMINAL + 1e-3 * np.random.default_rng(5).uniform(-1, 1, pkg.NPARAMS)
    rec, exact = _exact_records(pkg, rec, true)
    tr, va = np.arange(0, len(exact), 2), np.arange(1, len(exact), 2)
    train, val = tmp_path / "train.csv", tmp_path / "val.csv"
    write_measurements(train, robot, rec.schemes[tr], rec.passive[tr], exact[tr])
    write_measurements(val, robot, rec.schemes[va], rec.passive[va], exact[va])
    out = C.run(robot, pkg, str(train), engine="c", noise=SIG, validate=str(val))
    v = out["validation"]
    assert len(v["records"]) == len(va) and v["rms"] < 1e-12  # exact data
    expected = np.array([r["expected_sd"] for r in v["records"]])
    lib = pkg.c_library()
    rng = np.random.default_rng(3)
    s = _reading_sd(pkg, rec, exact)
    err = []
    for _ in range(TRIALS):
        noisy = exact + s * rng.standard_normal(exact.shape)
        c = lib.calibrate(rec.schemes[tr], noisy[tr], rec.passive[tr])
        assert c["status"] == "ok"
        row = []
        for r in va:
            sc, k = pkg.SCHEMES[rec.schemes[r]], int(rec.passive[r])
            m = lib.mrp(int(rec.schemes[r]), noisy[r], rec.poses[r], c["parameters"], k)
            assert m.status == pkg.OK
            row.append(noisy[r, sc.passive[k]] - m.theta[sc.passive[k]])
        err.append(row)
    ratio = expected / np.array(err).std(axis=0, ddof=1)
    assert np.all((ratio > 0.8) & (ratio < 1.25)), ratio.round(3)
    assert v["expected_rms"] == pytest.approx(np.sqrt(np.mean(expected**2)))


def _meas(rec, readings):
    from types import SimpleNamespace

    n = len(rec.schemes)
    return SimpleNamespace(schemes=rec.schemes, passive=rec.passive, readings=readings,
                           weights=np.ones(n), rows=list(range(2, 2 + n)))


# ----------------------------------------------------------------------------- validate


def test_validate_on_the_training_file_gives_its_residuals(rpr, grid_csv):
    robot, pkg = rpr
    out = C.run(robot, pkg, str(grid_csv), engine="c", dx=DX, validate=str(grid_csv))
    v = out["validation"]
    res = {r["line"]: r["residual"] for r in out["record_residuals"]}
    assert [r["line"] for r in v["records"]] == list(res)
    assert max(abs(r["error"] - res[r["line"]]) for r in v["records"]) < 1e-8
    rms = np.sqrt(np.mean([r["error"] ** 2 for r in v["records"]]))
    assert v["rms"] == pytest.approx(rms) and 0.2 < v["rms"] < 1.0  # in dx


def test_validate_is_gauge_invariant(f20, f20_records, tmp_path):  # noqa: F811
    """fourrpr20, all 20 parameters (6 held): exact held-out records predicted to 1e-10 by
    an estimate that differs from the plant by a rigid motion."""
    robot, pkg = f20
    rng = np.random.default_rng(9)
    true = pkg.NOMINAL + 1e-3 * rng.uniform(-1, 1, pkg.NPARAMS)
    rec, exact = _exact_records(pkg, f20_records, true)
    train, val = tmp_path / "train.csv", tmp_path / "val.csv"
    write_measurements(train, robot, rec.schemes[::2], rec.passive[::2], exact[::2])
    write_measurements(val, robot, rec.schemes[1::2], rec.passive[1::2], exact[1::2])
    out = C.run(robot, pkg, str(train), names=list(pkg.PARAMETERS), engine="c",
                validate=str(val))
    assert out["held"] and len(out["held"]["parameters"]) == 6
    est = np.array([out["parameters"][q] for q in pkg.PARAMETERS])
    assert np.abs(est - true).max() > 1e-4  # not the plant's parameters ...
    v = out["validation"]
    assert len(v["records"]) == len(exact[1::2]) and v["rms"] < 1e-10  # ... its readings
    nominal = C.predict(robot, pkg, C._subset(_meas(I.subset(rec, range(1, len(exact), 2)),
                                                    exact[1::2]), range(len(exact[1::2]))),
                        pkg.NOMINAL)
    assert nominal["rms"] > 1e-4  # the check has teeth: the nominal model misses


# ----------------------------------------------------------------------------- CLI


def _cli(*args):
    return subprocess.run([sys.executable, "-m", "mrpgen.cli", *args], cwd=ROOT,
                          capture_output=True, text=True)


@pytest.mark.parametrize("args, needle", [
    (["--noise", "foo=1e-5"], "--noise: unknown reading kind 'foo'"),
    (["--noise", "locked=1e-5"], "--noise: no value for the passive readings"),
    (["--noise", "locked=-1,passive=1"], "expected a finite number >= 0"),
    (["--noise", "1e-5,2e-5"], "more than one plain value"),
    (["--noise", "passive=1,passive=2"], "passive given twice"),
    (["--validate", "/nonexistent.csv"], "/nonexistent.csv"),
])
def test_bad_input_is_one_line(grid_csv, args, needle):
    p = _cli("calibrate", "robots/4rpr.yaml", str(grid_csv), *args)
    assert p.returncode == 2 and needle in p.stderr and len(p.stderr.splitlines()) == 1, \
        p.stderr
    assert "Traceback" not in p.stderr


def test_cli_table_and_json(grid_csv, tmp_path):
    bad = tmp_path / "bad.csv"
    _corrupt(grid_csv, bad, [5], [50 * DX])
    p = _cli("calibrate", "robots/4rpr.yaml", str(bad), "--dx", str(DX), "--validate",
             str(grid_csv), "--json")
    assert p.returncode == 0, p.stderr
    d = json.loads(p.stdout)
    assert [f["line"] for f in d["outliers"]] == [5]
    assert d["outliers"][0]["residual"] == pytest.approx(50, abs=5)
    assert d["validation"]["rms"] < 2 * 8  # line 5 of the validation file is the clean one
    t = _cli("calibrate", "robots/4rpr.yaml", str(bad), "--noise", "3e-5")
    assert t.returncode == 0, t.stderr
    assert "outlier test (|normalised residual| > 4, re-fit): 1 record(s) excluded" in t.stdout
    assert "    line      5  residual +0.00497" in t.stdout


def test_held_out_figure_of_an_outlier_is_its_validation_error_over_its_expected_sd(
        rpr, grid_csv, tmp_path):
    """The held-out normalised error of an excluded record, e / sqrt(var(e) + J C J^T), is
    the record's --validate prediction error over its expected sd (the figure the Monte Carlo
    of test_expected_validation_error_matches_a_monte_carlo checks); the J C J^T term (the
    estimate's own uncertainty) is not negligible here."""
    robot, pkg = rpr
    bad = tmp_path / "bad.csv"
    _corrupt(grid_csv, bad, [5], [8 * DX])
    text = bad.read_text().splitlines()
    val = tmp_path / "val.csv"
    val.write_text(text[0] + "\n" + text[4] + "\n")  # line 5 alone
    out = C.run(robot, pkg, str(bad), engine="c", dx=DX, validate=str(val))
    assert [f["line"] for f in out["outliers"]] == [5]
    v = out["validation"]["records"][0]
    sd = v["expected_sd"] * DX
    held = out["outliers"][0]["held_out"]
    assert held == pytest.approx(v["error"] / v["expected_sd"], rel=1e-9)
    # the reading noise alone, var(e) = s^2 (1 + sum_l (d theta0_i / d theta_l)^2), from
    # central differences of the MRP at the estimate: the estimate's uncertainty adds to it
    est = np.array([out["parameters"][q] for q in pkg.PARAMETERS])
    rec = I.records_from_csv(robot, pkg, val, params=est)
    s, k, x, th = rec.schemes[0], rec.passive[0], rec.poses[0], rec.readings[0]
    sc = pkg.SCHEMES[s]
    var = 1.0
    for lk in sc.locked:
        up, dn = th.copy(), th.copy()
        up[lk] += 1e-6
        dn[lk] -= 1e-6
        var += ((pkg.mrp(s, up, x, est, k).theta[sc.passive[k]]
                 - pkg.mrp(s, dn, x, est, k).theta[sc.passive[k]]) / 2e-6) ** 2
    var *= DX**2 / 12
    assert sd**2 > 1.02 * var, (sd**2, var)
    assert held == pytest.approx(v["error"] * DX / sd, rel=1e-9)


def test_propagated_sigma_of_a_weighted_fit_matches_a_monte_carlo(rpr, tmp_path):
    """A weight column (1e-3 .. 1, log-uniform, unrelated to the noise): the propagated sigma is the
    weighted estimate's, (J^T W J)^-1 J^T W V W J (J^T W J)^-1, against calibrations of
    noisy copies with the same weights (C driver); the unweighted figure differs."""
    robot, pkg = rpr
    rec = I.random_candidates(robot, pkg, per_scheme=6, seed=0)
    true = pkg.NOMINAL + 1e-3 * np.random.default_rng(5).uniform(-1, 1, pkg.NPARAMS)
    rec, exact = _exact_records(pkg, rec, true)
    w = 10.0 ** np.random.default_rng(6).uniform(-3, 0, len(exact))
    path = tmp_path / "weighted.csv"
    write_measurements(path, robot, rec.schemes, rec.passive, exact, weights=w)
    out = C.run(robot, pkg, str(path), engine="c", noise=SIG)
    assert out["status"] == "converged" and out["records_used"] == len(exact)
    names = list(out["sigma"])
    lib = pkg.c_library()
    rng = np.random.default_rng(13)
    cols = [list(pkg.PARAMETERS).index(q) for q in names]
    s = _reading_sd(pkg, rec, exact)
    est = []
    for _ in range(200):
        c = lib.calibrate(rec.schemes, exact + s * rng.standard_normal(exact.shape),
                          rec.passive, weights=w)
        assert c["status"] == "ok"
        est.append(c["parameters"][cols])
    spread = np.array(est).std(axis=0, ddof=1)
    ratio = np.array([out["sigma"][q] for q in names]) / spread
    assert np.all((ratio > 0.8) & (ratio < 1.25)), dict(zip(names, ratio.round(3)))
    plain = tmp_path / "plain.csv"
    write_measurements(plain, robot, rec.schemes, rec.passive, exact)
    unweighted = C.run(robot, pkg, str(plain), engine="c", noise=SIG)["sigma"]
    assert max(abs(unweighted[q] / out["sigma"][q] - 1) for q in names) > 0.3


def test_at_most_a_quarter_of_the_records_are_excluded(rpr, grid_csv, tmp_path):
    """docs/calibration.md: at most 25 % of the records are excluded as outliers. Ten of the
    32 records off by +-50 dx: eight flagged (all of them corrupted ones), then it stops and
    says so."""
    robot, pkg = rpr
    lines = list(range(3, 23, 2))
    path = tmp_path / "bad.csv"
    _corrupt(grid_csv, path, lines, [(-1) ** j * 50 * DX for j in range(len(lines))])
    out = C.run(robot, pkg, str(path), engine="c", dx=DX)
    flagged = [f["line"] for f in out["outliers"]]
    assert len(flagged) == 8 == 32 // 4 and set(flagged) <= set(lines), flagged
    assert out["outlier_message"].startswith("stopped after 8 outliers (at most 25% of the "
                                             "records)"), out["outlier_message"]
