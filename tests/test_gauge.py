"""Gauge freedoms of self-calibration (docs/method.md section 6) against their closed form.

tests/data/fourrpr20.yaml is the 4RPR with every base and platform attachment coordinate and
every actuator offset a parameter (20). Internal readings cannot locate the base frame or the
platform frame, so the identification Jacobian d theta0_passive / d pi of any design has the
rigid motions of the base points (translate x, translate y, rotate all base points about the
origin) and of the platform points (the same in the platform frame) in its null space. Over a
rich design (all 12 schemes, 6 MRPs each) nothing else is lost: the null space is exactly
those 6 directions, computed here from the nominal coordinates alone, and the drivers report
rank 14 and null vectors inside that span.
"""

from __future__ import annotations

import re

import numpy as np
import pytest
from conftest import ROOT

from mrpgen.codegen.build import build
from mrpgen.description import load
from mrpgen.package import load_package
from mrpgen.reference import calibration_ref
from mrpgen.verify import is_regular

ROBOT_FILE = ROOT / "tests" / "data" / "fourrpr20.yaml"
PER_SCHEME = 6


@pytest.fixture(scope="module")
def pkg(tmp_path_factory):
    out = tmp_path_factory.mktemp("fourrpr20") / "fourrpr20"
    build(ROBOT_FILE, out)
    return load_package(out)


def gauge_directions(names, nominal):
    """The 6 rigid-motion directions in parameter space, columns (20 x 6): translations x, y
    and rotation of the base points a_k, then of the platform points p_k."""
    value = dict(zip(names, nominal))
    G = np.zeros((len(names), 6))
    for frame, col in (("a", 0), ("p", 3)):
        for k in range(1, 5):
            ix, iy = names.index(f"{frame}{k}x"), names.index(f"{frame}{k}y")
            G[ix, col] = 1.0
            G[iy, col + 1] = 1.0
            G[ix, col + 2] = -value[f"{frame}{k}y"]
            G[iy, col + 2] = value[f"{frame}{k}x"]
    return G


def sines_of_principal_angles(A, B):
    """sin of the min(dim A, dim B) principal angles between span(A) and span(B): singular
    values of the smaller basis minus its projection onto the larger (accurate when small)."""
    qa, qb = np.linalg.qr(A)[0], np.linalg.qr(B)[0]
    small, large = (qa, qb) if qa.shape[1] <= qb.shape[1] else (qb, qa)
    return np.linalg.svd(small - large @ (large.T @ small), compute_uv=False)


@pytest.fixture(scope="module")
def design(pkg):
    """PER_SCHEME exact MRP records of every scheme at the nominal parameters: poses sampled
    with the platform inside the base, moved onto the passive indicator's zero (Newton along
    its gradient), kept when the MRP is simple and the driver regular there.
    Returns (schemes, readings, poses, sensitivity rows python, rows c)."""
    lib = pkg.c_library()
    rng = np.random.default_rng(0)
    plat = pkg.NOMINAL[[pkg.PARAMETERS.index(f"p{k}{c}") for k in range(1, 5) for c in "xy"]]
    plat = plat.reshape(4, 2)

    def inside(x, margin=0.01):
        c, s = np.cos(x[2]), np.sin(x[2])
        pts = x[:2] + plat @ np.array([[c, s], [-s, c]])
        return bool(np.all(pts > margin) and np.all(pts < 0.5 - margin))

    schemes, readings, poses, rows_py, rows_c = [], [], [], [], []
    for s, sc in enumerate(pkg.SCHEMES):
        got = 0
        for _ in range(300):
            x = np.r_[rng.uniform(0.08, 0.35, 2), rng.uniform(-np.pi, np.pi)]
            for _ in range(30):
                F, gx, _ = lib.indicators_gradient(sc.indicators[0], x)
                x = x - F[sc.indicators[0]] * gx / (gx @ gx)
            theta = lib.ik(x)
            if not inside(x) or np.any(theta < 0.02) or np.any(theta > 0.75):
                continue
            jac = lib.jacobian_pose(x, theta).reshape(4, 3) / [1.0, 1.0, 0.15]
            if not is_regular(jac[list(sc.locked) + [sc.driver]], 0.1):
                continue
            res = pkg.mrp(s, theta, x)
            if not res.ok or np.abs(res.x - x).max() > 1e-9:
                continue
            cres = lib.mrp(s, theta, x)
            assert cres.status == pkg.OK
            i = sc.passive[0]
            schemes.append(s)
            readings.append(res.theta)
            poses.append(res.x)
            rows_py.append(res.dtheta_dparams[i])
            rows_c.append(cres.dtheta_dparams[i])
            got += 1
            if got == PER_SCHEME:
                break
        assert got == PER_SCHEME, f"only {got} MRPs for {sc.label}"
    return schemes, np.array(readings), np.array(poses), np.array(rows_py), np.array(rows_c)


def test_sensitivities_of_the_20_parameter_robot_match_pinocchio(pkg, design):
    """Two records (all 20 columns): generated rows vs central differences of MRPs located on
    rebuilt Pinocchio models of the same robot file."""
    robot = load(ROBOT_FILE)
    schemes, readings, poses, rows_py, rows_c = design
    for r in (0, len(schemes) // 2 + 1):
        sc = pkg.SCHEMES[schemes[r]]
        fd = calibration_ref.sensitivities(robot, pkg.NOMINAL, sc.locked, sc.passive[0],
                                           readings[r], poses[r])[sc.passive[0]]
        assert np.abs(fd - rows_py[r]).max() < 1e-7 * max(1.0, np.abs(fd).max())
        assert np.abs(fd - rows_c[r]).max() < 1e-7 * max(1.0, np.abs(fd).max())


@pytest.mark.parametrize("engine", ["python", "c"])
def test_null_space_is_exactly_the_rigid_motions(pkg, design, engine):
    J = design[3] if engine == "python" else design[4]
    G = gauge_directions(list(pkg.PARAMETERS), pkg.NOMINAL)
    assert np.linalg.matrix_rank(G) == 6
    # every gauge direction leaves every MRP reading unchanged (to first order)
    assert np.abs(J @ G).max() < 1e-13 * np.abs(J).max()
    u, sv, vt = np.linalg.svd(J)
    assert J.shape == (12 * PER_SCHEME, 20)
    assert sv[13] > 1e-3 * sv[0]  # 14 identifiable combinations, clearly
    assert sv[14] < 1e-14 * sv[0]  # and 6 lost ones
    sines = sines_of_principal_angles(vt[14:].T, G)
    assert sines.max() < 1e-6, sines


def _parse_combination(text, names):
    """'+1.000*a1x -0.500*p2y ...' -> (coefficients, indices of the printed terms)."""
    v = np.zeros(len(names))
    terms = re.findall(r"([+-]\d+\.\d{3})\*(\w+)", text)
    assert terms and " ".join(f"{c}*{n}" for c, n in terms) == text.strip(), text
    for coef, name in terms:
        v[names.index(name)] = float(coef)
    return v, [names.index(n) for _, n in terms]


def test_python_driver_reports_rank_14_and_names_the_gauge(pkg, design):
    """The driver names each null direction as text: the null vector scaled to max 1, terms
    of at least 0.05 printed to 3 decimals. A vector of the gauge span must match every printed
    coefficient to the rounding (least squares over the span: 2-norm misfit <= 5e-4 sqrt(terms))
    and keep the dropped ones below 0.05 (+ the same slack)."""
    cal = __import__(pkg.__name__ + ".calibration", fromlist=["calibrate"])
    schemes, readings = design[0], design[1]
    res = cal.calibrate(schemes, readings)
    assert res.status == "rank_deficient" and res.rank == 14
    assert res.parameters == dict(zip(pkg.PARAMETERS, pkg.NOMINAL.tolist()))  # no estimate
    G = gauge_directions(list(pkg.PARAMETERS), pkg.NOMINAL)
    combos = res.unidentifiable.split("; ")
    assert len(combos) == 6
    vectors = []
    for text in combos:
        v, printed = _parse_combination(text, list(pkg.PARAMETERS))
        dropped = np.setdiff1d(np.arange(len(v)), printed)
        # the printed rows of G may not fix the gauge vector (rank < 6): among those that fit
        # them, the one with the smallest dropped terms (their rows weighted down)
        a = np.linalg.lstsq(np.vstack([G[printed], 1e-2 * G[dropped]]),
                            np.r_[v[printed], np.zeros(len(dropped))], rcond=None)[0]
        misfit = np.linalg.norm(G[printed] @ a - v[printed])
        slack = 5e-4 * np.sqrt(len(printed))
        assert misfit <= slack, (text, misfit)
        assert np.abs(G[dropped] @ a).max(initial=0.0) < 0.05 + slack, text
        vectors.append(v)
    assert np.linalg.matrix_rank(np.array(vectors), tol=0.05) == 6  # six distinct directions


def test_c_driver_reports_rank_14_and_a_null_vector_in_the_gauge(pkg, design):
    schemes, readings = design[0], design[1]
    c = pkg.c_library().calibrate(schemes, readings)
    assert c["status"] == "rank_deficient" and c["rank"] == 14
    assert np.allclose(c["parameters"], pkg.NOMINAL)  # no made-up estimate
    v = c["null_vector"]
    assert np.linalg.norm(v) > 0
    G = gauge_directions(list(pkg.PARAMETERS), pkg.NOMINAL)
    sine = sines_of_principal_angles(v[:, None], G)[0]
    assert sine < 1e-6, sine
