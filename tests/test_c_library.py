"""The generated C: strict C99 build, agreement with the generated Python, finite values at
singular configurations, and a second run under AddressSanitizer + UndefinedBehaviorSanitizer."""

from __future__ import annotations

import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest
from conftest import ROOT

from mrpgen import description as D

HARNESS = ROOT / "tests" / "c" / "check_generated.c"
STRICT = ["-std=c99", "-Wall", "-Wextra", "-Werror", "-pedantic", "-O1"]
SANITIZE = ["-fsanitize=address,undefined", "-fno-sanitize-recover=all", "-g"]
CC = shutil.which("gcc") or shutil.which("cc")
pytestmark = pytest.mark.skipif(CC is None, reason="no C compiler")


def build(robot, tmp: Path, flags: list[str]) -> Path:
    folder = ROOT / "generated" / robot.name
    exe = tmp / f"check_{robot.name}_{len(flags)}"
    cmd = [CC, *flags, f'-DROBOT_HEADER="{robot.name}.h"', f"-DPREFIX={robot.name}",
           f"-DPREFIX_UPPER={robot.name.upper()}", f"-I{folder}", str(HARNESS),
           str(folder / f"{robot.name}.c"), "-lm", "-o", str(exe)]
    res = subprocess.run(cmd, capture_output=True, text=True)
    assert res.returncode == 0, res.stderr
    return exe


def singular_cases(robot, pkg) -> list[np.ndarray]:
    """Configurations where the first leg is singular: a prismatic leg of zero length (B = A:
    its row of the Jacobian is zero, every indicator holding it vanishes); a crank or slider
    leg stretched to the edge of its reach (the square root of its inverse kinematics is 0)."""
    p = pkg.NOMINAL
    cases = []
    x = np.array(pkg.HOME, dtype=float)
    leg = robot.legs[0]
    b = robot.platform_point(leg.platform)
    a = robot.base_point(leg.base)
    if leg.kind == "crank":
        e0 = D.anchor(robot, leg, -D.ex.evaluate(leg.offset, robot.nominal()))[0]
        a = e0 + D.ex.evaluate(leg.length, robot.nominal()) * (e0 - a) / np.linalg.norm(e0 - a)
    elif leg.kind == "slider":
        u = np.array([D.ex.evaluate(c, robot.nominal()) for c in leg.direction])
        n = (np.array([-u[1], u[0]]) if robot.dim == 2 else np.cross(u, [1.0, 0, 0])
             if abs(u[0]) < 0.9 else np.cross(u, [0, 1.0, 0]))
        a = a + D.ex.evaluate(leg.length, robot.nominal()) * n / np.linalg.norm(n)
    if robot.platform_type == "point":
        x[:] = a - b
    elif robot.space == "planar":
        c, s = np.cos(x[2]), np.sin(x[2])
        x[:2] = a - np.array([[c, -s], [s, c]]) @ b
    else:
        x[:3] = a - b  # level platform: R = I
        x[3:] = 0.0
    theta = pkg.ik(x)  # other crank / slider legs may not reach there: home readings
    theta = np.where(np.isfinite(theta), theta, robot.home_theta)
    cases.append(np.concatenate([x, theta, p]))
    cases.append(np.concatenate([np.zeros(len(x)), np.zeros(robot.m), np.zeros(len(p))]))
    return cases


def run(exe: Path, cases: list[np.ndarray]) -> list[dict[str, tuple[int, np.ndarray]]]:
    text = "\n".join(" ".join(repr(float(v)) for v in c) for c in cases) + "\n"
    res = subprocess.run([str(exe)], input=text, capture_output=True, text=True)
    assert res.returncode == 0, res.stderr[-3000:]
    out, cur, subset = [], None, None
    for line in res.stdout.splitlines():
        name, *rest = line.split()
        if name == "closure":
            cur = {}
            out.append(cur)
            subset = None
        if name == "subset":
            subset = int(rest[0])
            continue
        if name.startswith(("bad_", "fk_bad")):
            subset = None
        key = f"{name}#{subset}" if subset is not None else name
        cur[key] = (int(rest[0]), np.array([float(v) for v in rest[1:]]))
    return out


def random_cases(robot, pkg, n: int, rng) -> list[np.ndarray]:
    span = np.where(np.arange(len(pkg.HOME)) < robot.dim, 0.03, 0.1)
    cases = []
    for _ in range(n):
        x = pkg.HOME + span * rng.uniform(-1, 1, len(pkg.HOME))
        p = pkg.NOMINAL + 1e-3 * rng.uniform(-1, 1, len(pkg.NOMINAL))
        cases.append(np.concatenate([x, pkg.ik(x, p) + 1e-3 * rng.uniform(-1, 1, robot.m), p]))
    return cases


def check_against_python(robot, pkg, cases, results):
    n, m = len(pkg.HOME), robot.m
    for case, res in zip(cases, results, strict=True):
        x, th, p = case[:n], case[n:n + m], case[n + m:]
        expect = {
            "closure": pkg.closure(x, th, p), "jacobian_pose": pkg.jacobian_pose(x, th, p),
            "jacobian_theta": pkg.jacobian_theta(x, th, p),
            "jacobian_params": pkg.jacobian_params(x, th, p), "ik": pkg.ik(x, p),
            "indicators": pkg.indicators(x, p),
        }
        for s in range(len(pkg.SUBSETS)):
            F, gx, gp = pkg.indicators_gradient(s, x, p)
            expect.update({f"indicators_gradient.F#{s}": F, f"indicators_gradient.dFdx#{s}": gx,
                           f"indicators_gradient.dFdp#{s}": gp,
                           f"indicator_gradient.F#{s}": np.array([F[s]])})
        for key, value in expect.items():
            status, got = res[key]
            assert status == 0, key
            assert np.all(np.isfinite(got)), key
            scale = max(1.0, float(np.abs(value).max()))
            assert np.abs(got - value).max() <= 1e-12 * scale, key
        ik2, f2 = res["ik_many"][1], res["indicators_many"][1]
        assert np.array_equal(ik2, np.concatenate([res["ik"][1]] * 2)), "ik_many"
        assert np.array_equal(f2, np.concatenate([res["indicators"][1]] * 2)), "indicators_many"
        first, second = res["mrp_many_status"][0], int(res["mrp_many_status"][1][0])
        assert second == pkg.BAD_ARGUMENT  # the second record's scheme
        assert res["mrp_many"][0] == (first if first != pkg.OK else second)
        assert res["bad_many"][0] == pkg.BAD_ARGUMENT
        assert res["bad_subset"][0] == pkg.BAD_ARGUMENT
        assert res["fk_bad_select"][0] == pkg.BAD_ARGUMENT
        for s in range(len(pkg.SUBSETS)):
            status, xf = res[f"fk#{s}"]
            py = pkg.fk(pkg.ik(x, p), pkg.SUBSETS[s], pkg.HOME, p)
            assert status == py.status
            if status == pkg.OK:
                assert np.abs(xf - py.x).max() <= 1e-12


def test_strict_build_agrees_with_python(shipped, tmp_path):
    robot, pkg = shipped
    exe = build(robot, tmp_path, STRICT)
    cases = random_cases(robot, pkg, 20, np.random.default_rng(3))
    check_against_python(robot, pkg, cases, run(exe, cases))


def test_singular_configurations_give_finite_values(shipped, tmp_path):
    robot, pkg = shipped
    exe = build(robot, tmp_path, STRICT)
    cases = singular_cases(robot, pkg)
    results = run(exe, cases)
    prismatic = all(leg.kind == "prismatic" for leg in robot.legs)
    for res in results:
        for key, (status, values) in res.items():
            # crank / slider legs may not reach a pose: then the kernel says so (a status)
            call = key.replace(".dFdx", ".F").replace(".dFdp", ".F")  # whose status counts
            assert np.all(np.isfinite(values)) or (not prismatic and res[call][0] != pkg.OK), key
            if key.startswith("fk#"):
                # FK reads ik's readings: a leg that cannot reach the pose has none
                unread = res["ik"][0] != pkg.OK and status == pkg.BAD_ARGUMENT
                assert status in (pkg.OK, pkg.SINGULAR, pkg.NO_CONVERGENCE) or unread, key
    # a zero-length prismatic leg: every indicator containing it vanishes
    F = results[0]["indicators"][1]
    for s, legs in enumerate(pkg.SUBSETS):
        if 0 in legs and robot.legs[0].kind == "prismatic":
            assert F[s] == 0.0
    n, m = len(pkg.HOME), robot.m
    for case in cases:
        x, p = case[:n], case[n + m:]
        reach = prismatic or np.all(np.isfinite(pkg.ik(x, p)))
        for impl in (pkg, pkg.c_library()):
            if not reach:  # the pose implies no reading for some leg: nan (Python), or raise
                try:
                    assert not np.all(np.isfinite(impl.indicators(x, p)))
                except RuntimeError as exc:  # the C binding: the kernel's status
                    assert "bad_argument" in str(exc)
                continue
            assert np.all(np.isfinite(impl.indicators(x, p)))
            for s in range(len(pkg.SUBSETS)):
                assert all(np.all(np.isfinite(v)) for v in impl.indicators_gradient(s, x, p))


def test_sanitizers(shipped, tmp_path):
    robot, pkg = shipped
    exe = build(robot, tmp_path, STRICT + SANITIZE)
    cases = random_cases(robot, pkg, 5, np.random.default_rng(4)) + singular_cases(robot, pkg)
    run(exe, cases)


NULL_HARNESS = ROOT / "tests" / "c" / "check_null.c"
#: every public function taking arrays, and how many it takes
ARRAYS = {"closure": 4, "jacobian_pose": 4, "jacobian_theta": 4, "jacobian_params": 4,
          "closure_and_jacobian": 5, "ik": 3, "indicators": 3, "indicator_gradient": 5,
          "indicators_gradient": 5, "fk": 6, "mrp": 7, "trace": 5, "fit_pose": 4, "scheme": 5,
          "subset": 1}


def test_null_arrays_are_bad_arguments(shipped, tmp_path):
    """Every single-item function with one array null returns BAD_ARGUMENT and writes nothing
    through it (the run is under AddressSanitizer + UBSan); with all arrays it does not; the
    void nominal/home/strokes ignore a null array."""
    robot, pkg = shipped
    folder = ROOT / "generated" / robot.name
    exe = tmp_path / f"null_{robot.name}"
    res = subprocess.run([CC, *STRICT, *SANITIZE, f'-DROBOT_HEADER="{robot.name}.h"',
                          f"-DPREFIX={robot.name}", f"-DPREFIX_UPPER={robot.name.upper()}",
                          f"-I{folder}", str(NULL_HARNESS), str(folder / f"{robot.name}.c"),
                          "-lm", "-o", str(exe)], capture_output=True, text=True)
    assert res.returncode == 0, res.stderr
    res = subprocess.run([str(exe)], capture_output=True, text=True)
    assert res.returncode == 0, res.stderr[-3000:]
    got: dict[tuple[str, int], str] = {}
    for line in res.stdout.splitlines():
        name, nul, status = line.split()
        got[name, int(nul)] = status
    bad = str(pkg.BAD_ARGUMENT)
    for name, count in ARRAYS.items():
        assert got.pop((name, -1)) != bad, name
        for i in range(count):
            assert got.pop((name, i)) == bad, (name, i)
    for name, count in (("nominal", 1), ("home", 1), ("strokes", 2)):
        for i in range(-1, count):
            assert got.pop((name, i)) == "done"
    assert not got
