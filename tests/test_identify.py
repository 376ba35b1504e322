"""mrpgen identify (docs/identify.md) and the gauge fixing of mrpgen calibrate, checked by value.

* rank and gauge freedoms of fourrpr20 (20 parameters: rank 14, 3 + 3 rigid motions) and of
  hexapod7 (49: rank 37, 6 + 6), the 4RPR full rank with no gauge;
* every named gauge direction against its closed form (a base rotation w moves base point A by
  w x A, a translation t by t; nothing else moves), written here from the nominal coordinates;
* a wrong direction is NOT reported as a gauge (the null-space check);
* the base set: full rank, holding its complement fixes the gauge (the gauge directions
  restricted to the held parameters are invertible), the same names with the parameters of the
  robot file shuffled (a rebuilt package), and with the columns permuted;
* d theta0_i / d theta_l (the locked-reading propagation) against central differences of
  re-located MRPs;
* predicted sigma against a seeded Monte Carlo of calibrations (C driver) on records with noise
  on every reading, 5-parameter 4RPR and the 14 base parameters of fourrpr20: ratio 0.8..1.25;
  the passive-only figure misses (the locked readings matter);
* calibrate on a rank-deficient set: the base set estimated, the others held and said so; the
  per-record residuals (CSV line, scheme, in dx) against the driver's own.
"""

from __future__ import annotations

import json
import subprocess
import sys
from types import SimpleNamespace

import numpy as np
import pytest
from conftest import ROOT

from mrpgen import calibrate as calibrate_cmd
from mrpgen import identify as I
from mrpgen.codegen.build import build
from mrpgen.data import write_measurements
from mrpgen.description import load
from mrpgen.package import load_package

F20 = ROOT / "tests" / "data" / "fourrpr20.yaml"
NOISE = 1e-5
TRIALS = 300


@pytest.fixture(scope="module")
def f20(tmp_path_factory):
    out = tmp_path_factory.mktemp("id20") / "fourrpr20"
    build(F20, out)
    return load(F20), load_package(out)


@pytest.fixture(scope="module")
def f20_records(f20):
    robot, pkg = f20
    return I.random_candidates(robot, pkg, per_scheme=6, seed=0)


@pytest.fixture(scope="module")
def f20_analysis(f20, f20_records):
    robot, pkg = f20
    return I.analyse(robot, pkg, f20_records, list(pkg.PARAMETERS), noise=NOISE)


@pytest.fixture(scope="module")
def hexa():
    robot = load(ROOT / "robots" / "hexapod7.yaml")
    pkg = load_package(ROOT / "generated" / "hexapod7")
    rec = I.random_candidates(robot, pkg, per_scheme=2, seed=0)
    return robot, pkg, I.analyse(robot, pkg, rec, list(pkg.PARAMETERS))


@pytest.fixture(scope="module")
def rpr():
    robot = load(ROOT / "robots" / "4rpr.yaml")
    pkg = load_package(ROOT / "generated" / "fourrpr")
    return robot, pkg, I.random_candidates(robot, pkg, per_scheme=6, seed=0)


def closed_form_gauges(names, nominal, dim):
    """name -> direction (closed form): base points a<k><c>, platform points p<k><c> (fourrpr20)
    or b<k><c> (hexapod7); translation t moves every point of the frame by t, rotation w by
    w x A (about the frame's origin)."""
    value = dict(zip(names, nominal))
    axes = "xyz"[:dim]
    out = {}
    for frame, letter in (("base", "a"), ("platform", "p" if "p1x" in value else "b")):
        pts = sorted({n[:-1] for n in names if n[0] == letter and n[-1] in axes})
        for c in axes:
            d = np.zeros(len(names))
            for pt in pts:
                d[names.index(pt + c)] = 1.0
            out[f"{frame} frame translation {c}"] = d
        rotations = {"z": np.array([0.0, 0.0, 1.0])} if dim == 2 else dict(zip("xyz", np.eye(3)))
        for c, w in rotations.items():
            d = np.zeros(len(names))
            for pt in pts:
                a = np.array([value[pt + q] for q in axes] + [0.0] * (3 - dim))
                move = np.cross(w, a)
                for q, mv in zip(axes, move):
                    d[names.index(pt + q)] = mv
            out[f"{frame} frame rotation about {c}"] = d
    return out


def _check_gauges(out, names, nominal, dim):
    expect = closed_form_gauges(names, nominal, dim)
    got = {g["name"]: g for g in out["gauges"] if g["status"] == "gauge"}
    assert set(got) == set(expect), sorted(got)
    for name, d in expect.items():
        v = np.array([got[name]["direction"][q] for q in names])
        # the same direction (closed forms here are exact; the reported one is a least-squares
        # fit of central differences): parallel to 1e-9, same scale
        assert np.abs(v - d).max() < 1e-9 * np.abs(d).max(), name
        assert got[name]["gain"] < 1e-11 and got[name]["sine"] < 1e-9, got[name]


def test_fourrpr20_rank_14_and_six_rigid_motions(f20, f20_analysis):
    robot, pkg = f20
    out = f20_analysis
    assert out["rank"] == 14 and out["null_dim"] == 6 and out["gauge_count"] == 6
    assert out["unexplained"] == []
    sv = np.array(out["singular_values"])
    assert sv[13] > 1e-3 * sv[0] and sv[14] < 1e-13 * sv[0]
    _check_gauges(out, list(pkg.PARAMETERS), pkg.NOMINAL, 2)
    assert len(out["base"]) == 14 and len(out["held"]) == 6


def test_hexapod7_rank_37_and_twelve_rigid_motions(hexa):
    robot, pkg, out = hexa
    assert out["rank"] == 37 and out["null_dim"] == 12 and out["gauge_count"] == 12
    assert out["unexplained"] == []
    _check_gauges(out, list(pkg.PARAMETERS), pkg.NOMINAL, 3)


def test_fourrpr_is_full_rank_and_names_no_gauge(rpr):
    robot, pkg, rec = rpr
    out = I.analyse(robot, pkg, rec)
    assert out["rank"] == 5 and sorted(out["base"]) == sorted(pkg.PARAMETERS)
    assert out["held"] == [] and out["gauge_count"] == 0
    # the 4RPR's description fixes the frames: A1 = (0, 0), A2 = (LH, 0), C = (0, 0)
    assert {g["status"] for g in out["gauges"]} == {"not a parameter direction"}


def test_a_wrong_direction_is_not_reported_as_a_gauge(f20, f20_records, monkeypatch):
    """A base rotation with a wrong sign on one coordinate: not in the null space."""
    robot, pkg = f20
    real = I.gauge_candidates

    def tampered(robot, names, params=None):
        out = real(robot, names, params)
        rot = next(g for g in out if g["name"] == "base frame rotation about z")
        rot["direction"] = rot["direction"].copy()
        rot["direction"][names.index("a2y")] *= -1
        return out

    monkeypatch.setattr(I, "gauge_candidates", tampered)
    out = I.analyse(robot, pkg, f20_records, list(pkg.PARAMETERS))
    g = next(g for g in out["gauges"] if g["name"] == "base frame rotation about z")
    assert g["status"] == "not in the null space" and g["gain"] > 1e-3
    assert out["gauge_count"] == 5 and len(out["unexplained"]) == 1


def test_base_set_fixes_the_gauge(f20, f20_analysis, f20_records):
    robot, pkg = f20
    out = f20_analysis
    names = list(pkg.PARAMETERS)
    G = np.array([[g["direction"][q] for q in names] for g in out["gauges"]
                  if g["status"] == "gauge"]).T
    held = [names.index(q) for q in out["held"]]
    # holding the complement of the base set removes every gauge: G[held] is invertible
    assert np.linalg.svd(G[held], compute_uv=False)[-1] > 1e-2
    pas = [pkg.SCHEMES[s].passive[k] for s, k in zip(f20_records.schemes, f20_records.passive)]
    J = f20_records.sens[np.arange(len(pas)), pas]
    Jb = J[:, [names.index(q) for q in out["base"]]]
    assert np.linalg.matrix_rank(Jb / np.linalg.norm(Jb, axis=0), tol=1e-9) == 14


def test_pivoting_ties_go_by_name_not_by_column_order():
    """Identical columns tie: the first name in natural order wins, whatever the order."""
    rng = np.random.default_rng(1)
    a, b = rng.standard_normal(30), rng.standard_normal(30)
    cols = {"a10x": a, "a2x": a, "k": b, "b1": b}
    names = list(cols)
    for perm in ([0, 1, 2, 3], [3, 2, 1, 0], [2, 0, 3, 1]):
        ns = [names[j] for j in perm]
        Js = np.array([cols[n] for n in ns]).T
        Js = Js / np.linalg.norm(Js, axis=0)
        chosen = sorted(ns[j] for j in I.pivoted_qr_base(Js, ns, 2))
        assert chosen == ["a2x", "b1"], (ns, chosen)


def test_base_set_is_the_same_with_the_parameters_shuffled(f20, f20_records, f20_analysis,
                                                          tmp_path):
    robot, pkg = f20
    text = F20.read_text().splitlines()
    start = text.index("parameters:") + 1
    end = text.index("", start)
    lines = text[start:end]
    rng = np.random.default_rng(3)
    shuffled = [lines[j] for j in rng.permutation(len(lines))]
    assert shuffled != lines
    path = tmp_path / "shuffled.yaml"
    path.write_text("\n".join(text[:start] + shuffled + text[end:]) + "\n")
    build(path, tmp_path / "fourrpr20s")
    robot2, pkg2 = load(path), load_package(tmp_path / "fourrpr20s")
    assert list(pkg2.PARAMETERS) != list(pkg.PARAMETERS)
    design = tmp_path / "design.json"
    I.write_design(pkg, f20_records, design)
    rec2 = I.records_from_design(robot2, pkg2, design)
    out2 = I.analyse(robot2, pkg2, rec2, list(pkg2.PARAMETERS))
    assert out2["base"] == f20_analysis["base"] and out2["held"] == f20_analysis["held"]
    assert out2["rank"] == 14 and out2["gauge_count"] == 6


def test_locked_sensitivity_matches_central_differences(f20, f20_records):
    robot, pkg = f20
    rec = f20_records
    dl = I.locked_sensitivity(pkg, rec)
    for r in range(0, len(rec.schemes), 7):
        s, k, x = rec.schemes[r], rec.passive[r], rec.poses[r]
        sc = pkg.SCHEMES[s]
        i, th = sc.passive[k], pkg.ik(x)
        for lk in sc.locked:
            h = 1e-6
            up, dn = th.copy(), th.copy()
            up[lk] += h
            dn[lk] -= h
            fd = (pkg.mrp(s, up, x, None, k).theta[i]
                  - pkg.mrp(s, dn, x, None, k).theta[i]) / (2 * h)
            assert abs(fd - dl[r, lk]) < 1e-6 * max(1.0, abs(fd)), (r, lk, fd, dl[r, lk])
        assert np.all(dl[r, [q for q in range(pkg.M) if q not in sc.locked]] == 0)


def _exact_records(pkg, rec, true):
    """The records' locked readings, the MRPs of the model at ``true`` (C library), those
    that exist there and stay inside the strokes: (records, readings)."""
    lib = pkg.c_library()
    keep, readings = [], []
    for j, (s, k, t, x) in enumerate(zip(rec.schemes, rec.passive, rec.readings, rec.poses)):
        res = lib.mrp(int(s), t, x, true, int(k))
        inside = np.all((res.theta >= pkg.STROKES[:, 0]) & (res.theta <= pkg.STROKES[:, 1]))
        if res.status == pkg.OK and np.abs(res.x - x).max() < 0.05 and inside:
            keep.append(j)
            readings.append(res.theta)
    assert len(keep) >= 0.8 * len(rec.schemes)
    return I.subset(rec, keep), np.array(readings)


def _measurements(rec, readings):
    n = len(rec.schemes)
    return SimpleNamespace(schemes=rec.schemes, passive=rec.passive, readings=readings,
                           weights=np.ones(n), rows=list(range(2, 2 + n)))


def _monte_carlo(pkg, rec, exact, names, trials, seed):
    lib = pkg.c_library()
    rng = np.random.default_rng(seed)
    cols = [list(pkg.PARAMETERS).index(q) for q in names]
    est = []
    for _ in range(trials):
        noisy = exact + NOISE * rng.standard_normal(exact.shape)  # every reading
        c = lib.calibrate(rec.schemes, noisy, rec.passive, calibrate=names)
        assert c["status"] == "ok" and c["records_used"] == len(exact), c["status"]
        est.append(c["parameters"][cols])
    return np.array(est).std(axis=0, ddof=1)


@pytest.mark.parametrize("robot_name, offset, at", [
    ("fourrpr", 1e-3, "nominal"),
    ("fourrpr20", 1e-4, "nominal"),
    ("fourrpr20", 1e-3, "true"),
])
def test_predicted_sigma_matches_a_monte_carlo(robot_name, offset, at, rpr, f20, f20_records):
    """Plant off by ``offset`` in every parameter; sigma predicted from the records located
    at ``at``. The 14 base parameters of fourrpr20 (condition ~380) are sensitive to where J is
    taken: from nominal at 1 mm off the ratio reaches 1.42 (docs/identify.md), hence 0.1 mm
    there, and 1 mm with J at the plant's parameters."""
    if robot_name == "fourrpr":
        robot, pkg, rec = rpr
    else:
        (robot, pkg), rec = f20, f20_records
    rng = np.random.default_rng(5)
    true = pkg.NOMINAL + offset * rng.uniform(-1, 1, pkg.NPARAMS)
    rec, exact = _exact_records(pkg, rec, true)
    # the records as the driver screens them (from their readings alone, as in a CSV)
    rec = I.records_from_measurements(robot, pkg, _measurements(rec, exact))
    exact = rec.readings
    where = I.records_from_measurements(robot, pkg, _measurements(rec, exact),
                                        params=true if at == "true" else None)
    assert len(where.schemes) == len(rec.schemes)
    out = I.analyse(robot, pkg, where, list(pkg.PARAMETERS), noise=NOISE)
    names = out["base"]
    empirical = _monte_carlo(pkg, rec, exact, names, TRIALS, seed=11)
    predicted = np.array([out["sigma"][q] for q in names])
    ratio = predicted / empirical
    assert np.all((ratio > 0.8) & (ratio < 1.25)), dict(zip(names, ratio.round(3)))
    passive_only = np.array([out["sigma_passive_only"][q] for q in names])
    assert (empirical / passive_only).max() > 1.5  # the locked readings' noise matters


@pytest.fixture(scope="module")
def f20_csv(f20, f20_records, tmp_path_factory):
    """Exact MRP records of fourrpr20 at a plant perturbed in all 20 parameters."""
    robot, pkg = f20
    rng = np.random.default_rng(9)
    true = pkg.NOMINAL + 1e-3 * rng.uniform(-1, 1, pkg.NPARAMS)
    rec, readings = _exact_records(pkg, f20_records, true)
    path = tmp_path_factory.mktemp("f20csv") / "mrp.csv"
    write_measurements(path, robot, rec.schemes, rec.passive, readings)
    return path, true


@pytest.mark.parametrize("engine", ["python", "c"])
def test_calibrate_holds_the_parameters_outside_the_base_set(f20, f20_csv, f20_analysis,
                                                             engine):
    """Exact records of a plant off in all 20 parameters; --calibrate all 20."""
    robot, pkg = f20
    path, true = f20_csv
    names = list(pkg.PARAMETERS)
    ana = I.analyse(robot, pkg, I.records_from_csv(robot, pkg, path), names)
    out = calibrate_cmd.run(robot, pkg, str(path), names=names, engine=engine, dx=1e-5)
    assert out["status"] == "converged", out["message"]
    held = out["held"]
    assert held and held["parameters"] == ana["held"] and len(ana["held"]) == 6
    assert len(held["gauges"]) == 6 and "rank 14 < 20" in held["reason"]
    assert sorted(out["sigma"]) == sorted(ana["base"])
    est = np.array([out["parameters"][q] for q in names])
    for q in held["parameters"]:  # held at the start values
        assert out["parameters"][q] == pkg.NOMINAL[names.index(q)]
    # exact data: every reading reproduced; the estimate differs from the plant by a rigid
    # motion of the frames only (to second order in the 1 mm perturbation)
    assert out["iterations"][-1]["rms"] < 1e-12
    G = np.array([[g["direction"][q] for q in names] for g in f20_analysis["gauges"]
                  if g["status"] == "gauge"]).T
    d = est - true
    fit = G @ np.linalg.lstsq(G, d, rcond=None)[0]
    assert np.linalg.norm(d - fit) < 1e-2 * np.linalg.norm(d)
    # per-record residuals: every record, its CSV line, in dx
    rows = out["record_residuals"]
    lines = [r["line"] for r in rows]
    gone = [e["line"] for e in out["records_excluded"]]
    assert sorted(lines + gone) == list(range(2, 2 + out["records"])) and lines == sorted(lines)
    assert out["residual_unit"] == "dx" and max(abs(r["residual"]) for r in rows) < 1e-6
    assert len(rows) == out["records_used"]


def test_per_record_residuals_are_the_drivers(rpr, tmp_path):
    """The residual column of --json against an independent calibration call (same records),
    and in dx units."""
    robot, pkg, rec = rpr
    rng = np.random.default_rng(2)
    rec, readings = _exact_records(pkg, rec, pkg.NOMINAL + 1e-3 * rng.uniform(-1, 1, 5))
    readings += 1e-5 * rng.standard_normal(readings.shape)
    path = tmp_path / "mrp.csv"
    write_measurements(path, robot, rec.schemes, rec.passive, readings)
    cal = __import__(pkg.__name__ + ".calibration", fromlist=["calibrate"])
    ref = cal.calibrate(rec.schemes, readings, rec.passive)
    for engine in ("python", "c"):
        out = calibrate_cmd.run(robot, pkg, str(path), engine=engine, dx=1e-4)
        got = np.array([r["residual"] for r in out["record_residuals"]])
        assert np.abs(got * 1e-4 - ref.residuals[:, 0]).max() < 1e-12
        assert out["record_residuals"][0]["scheme"] == pkg.SCHEMES[rec.schemes[0]].label
        assert out["held"] is None


def _cli(*args):
    return subprocess.run([sys.executable, "-m", "mrpgen.cli", *args], cwd=ROOT,
                          capture_output=True, text=True, timeout=300)


def test_cli_identify_json_and_table_on_a_csv(f20_csv, f20, tmp_path):
    path, _ = f20_csv
    gen = str(f20[1].__file__).rsplit("/", 1)[0]
    res = _cli("identify", str(F20), str(path), "-g", gen, "--dx", "1e-4", "--json",
               "--plot", str(tmp_path / "sv.png"))
    assert res.returncode == 0, res.stderr
    out = json.loads(res.stdout)
    assert out["rank"] == 14 and out["gauge_count"] == 6
    assert (tmp_path / "sv.png").stat().st_size > 1000
    table = _cli("identify", str(F20), str(path), "-g", gen)
    assert "rank 14 of 20" in table.stdout and "base frame rotation about z" in table.stdout
    cal = _cli("calibrate", str(F20), str(path), "-g", gen, "--calibrate",
               ",".join(f20[1].PARAMETERS))
    assert cal.returncode == 0, cal.stderr
    assert sum(line.strip().startswith("held:") for line in cal.stdout.splitlines()) == 1


@pytest.mark.parametrize("content, needle", [
    ("{", "not a JSON design file"),
    ('{"points": []}', "non-empty list"),
    ('{"points": [{"scheme": 99, "locked": {}}]}', "points[0].scheme: 99 outside"),
    ('{"points": [{"scheme": 5, "locked": {"theta1": 0.3}}]}', "points[0].locked"),
    ('{"points": [{"scheme": 5, "locked": {"theta1": 0.3, "theta4": "x"}}]}',
     "points[0].locked.theta4: not a finite number"),
])
def test_bad_design_file_is_one_line(tmp_path, content, needle):
    path = tmp_path / "plan.json"
    path.write_text(content)
    res = _cli("identify", "robots/4rpr.yaml", "--design", str(path))
    assert res.returncode == 2 and res.stdout == ""
    assert len(res.stderr.strip().splitlines()) == 1 and needle in res.stderr, res.stderr
    assert str(path) in res.stderr


def test_design_file_round_trip(rpr, tmp_path):
    robot, pkg, rec = rpr
    path = tmp_path / "plan.json"
    I.write_design(pkg, rec, path)
    back = I.records_from_design(robot, pkg, path)
    assert np.abs(back.readings - rec.readings).max() < 1e-12
    assert np.abs(back.sens - rec.sens).max() < 1e-9


def test_noise_models():
    """dx -> dx / sqrt(12): the sigma scales linearly with the reading noise."""
    robot = load(ROOT / "robots" / "4rpr.yaml")
    pkg = load_package(ROOT / "generated" / "fourrpr")
    rec = I.random_candidates(robot, pkg, per_scheme=2, seed=4)
    a = I.analyse(robot, pkg, rec, noise=1e-4 / np.sqrt(12))
    b = I.analyse(robot, pkg, rec, dx=1e-4)
    c = I.analyse(robot, pkg, rec)
    for q in pkg.PARAMETERS:
        assert b["sigma"][q] == pytest.approx(a["sigma"][q], rel=1e-12)
        assert c["sigma"][q] * 1e-4 / np.sqrt(12) == pytest.approx(a["sigma"][q], rel=1e-12)


def test_no_records_is_a_numerical_failure():
    robot = load(ROOT / "robots" / "4rpr.yaml")
    pkg = load_package(ROOT / "generated" / "fourrpr")
    meas = SimpleNamespace(schemes=[5], passive=[0], readings=[[0.3, np.nan, 0.3, 0.3]],
                           weights=[1.0], rows=[2])
    rec = I.records_from_measurements(robot, pkg, meas, source="x.csv")
    assert rec.excluded and rec.excluded[0][0] == 2
    with pytest.raises(I.NumericalFailure, match="no_records"):
        I.analyse(robot, pkg, rec)


# ----------------------------------------------------------------- closed forms (mutation audit)


def _passive_rows(pkg, rec, names):
    pas = [pkg.SCHEMES[s].passive[k] for s, k in zip(rec.schemes, rec.passive)]
    cols = [list(pkg.PARAMETERS).index(q) for q in names]
    return rec.sens[np.arange(len(pas)), pas][:, cols]


def test_observability_indices_are_the_closed_forms(rpr):
    """O1..O4 and the condition number against an SVD of the column-normalised J written
    here: O1 = (s_1 ... s_r)^(1/r) / sqrt(n), O2 = s_r / s_1, O3 = s_r, O4 = s_r^2 / s_1."""
    robot, pkg, rec = rpr
    out = I.analyse(robot, pkg, rec)
    J = _passive_rows(pkg, rec, out["parameters"])
    s = np.linalg.svd(J / np.linalg.norm(J, axis=0), compute_uv=False)
    assert len(J) > 20 and out["rank"] == len(s) == 5
    o = out["observability"]
    assert o["O1"] == pytest.approx(np.prod(s) ** (1 / len(s)) / np.sqrt(len(J)), rel=1e-10)
    assert o["O2"] == pytest.approx(s[-1] / s[0], rel=1e-10)
    assert o["O3"] == pytest.approx(s[-1], rel=1e-10)
    assert o["O4"] == pytest.approx(s[-1] ** 2 / s[0], rel=1e-10)
    assert out["condition"] == pytest.approx(s[0] / s[-1], rel=1e-10)


@pytest.mark.parametrize("factor", [1e-10, 1e10])
def test_rank_and_sigma_do_not_depend_on_the_unit_of_a_parameter(rpr, factor):
    """One parameter in another unit (its column of J times ``factor``): the column-scaled
    rank, base set and singular values are the same and its sigma is divided by the factor
    (a change of unit), the others unchanged. Without the column scaling in the rank
    tolerance the 1e10 spread would read as rank 4."""
    robot, pkg, rec = rpr
    ref = I.analyse(robot, pkg, rec, noise=NOISE)
    first = ref["parameters"][0]
    j = list(pkg.PARAMETERS).index(first)
    other = I.subset(rec, range(len(rec.schemes)))
    other.sens = rec.sens.copy()
    other.sens[:, :, j] *= factor
    out = I.analyse(robot, pkg, other, noise=NOISE)
    assert out["rank"] == ref["rank"] == 5 and out["base"] == ref["base"]
    assert out["singular_values"] == pytest.approx(ref["singular_values"], rel=1e-9)
    for q, s in ref["sigma"].items():
        assert out["sigma"][q] == pytest.approx(s / (factor if q == first else 1.0), rel=1e-9)


def test_locked_sensitivity_is_taken_where_the_records_are_located(rpr):
    """Records located at parameters 5 mm off nominal: d theta0_i / d theta_l (default:
    at the records' parameters) against central differences of MRPs re-located there."""
    robot, pkg, rec = rpr
    p = pkg.NOMINAL + 5e-3 * np.random.default_rng(8).uniform(-1, 1, pkg.NPARAMS)
    there = I.records_from_measurements(robot, pkg, _measurements(rec, rec.readings), params=p)
    assert len(there.schemes) >= 0.8 * len(rec.schemes)
    dl = I.locked_sensitivity(pkg, there)
    nominal = I.locked_sensitivity(pkg, there, params=pkg.NOMINAL)
    worst = 0.0
    for r in range(0, len(there.schemes), 3):
        s, k, x, th = there.schemes[r], there.passive[r], there.poses[r], there.readings[r]
        sc = pkg.SCHEMES[s]
        i = sc.passive[k]
        for lk in sc.locked:
            h = 1e-6
            up, dn = th.copy(), th.copy()
            up[lk] += h
            dn[lk] -= h
            fd = (pkg.mrp(s, up, x, p, k).theta[i] - pkg.mrp(s, dn, x, p, k).theta[i]) / (2 * h)
            assert abs(fd - dl[r, lk]) < 1e-6 * max(1.0, abs(fd)), (r, lk, fd, dl[r, lk])
            worst = max(worst, abs(fd - nominal[r, lk]))
    assert worst > 1e-4  # the check has teeth: the nominal model's figures differ
