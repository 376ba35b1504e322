"""The serialised casadi Functions of a generated package against the generated code."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import ROOT

ca = pytest.importorskip("casadi")

from mrpgen.codegen import casadi_export as cx  # noqa: E402
from mrpgen.codegen.build import build, generate  # noqa: E402
from mrpgen.package import load_package  # noqa: E402


@pytest.fixture(scope="module")
def fourrpr(tmp_path_factory):
    out = tmp_path_factory.mktemp("cx") / "fourrpr"
    build(ROOT / "robots" / "4rpr.yaml", out)
    return load_package(out), cx.load(out)


def _poses(pkg, n=20, seed=3):
    rng = np.random.default_rng(seed)
    return [pkg.HOME + rng.uniform(-0.05, 0.05, pkg.NPOSE) for _ in range(n)]


def test_closure_ik_indicators_match_generated_c_and_python(fourrpr):
    pkg, f = fourrpr
    c = pkg.c_library()
    rng = np.random.default_rng(1)
    worst = 0.0
    for x in _poses(pkg):
        p = pkg.NOMINAL + rng.uniform(-1e-3, 1e-3, pkg.NPARAMS)
        th = pkg.ik(x, p) + rng.uniform(-1e-3, 1e-3, pkg.M)
        g, jx, jt, jp = (np.array(v) for v in f["closure"](x, th, p))
        for lib in (pkg, c):
            worst = max(worst,
                        np.abs(g.ravel() - lib.closure(x, th, p)).max(),
                        np.abs(jx - np.reshape(lib.jacobian_pose(x, th, p), jx.shape)).max(),
                        np.abs(jt - np.reshape(lib.jacobian_theta(x, th, p), jt.shape)).max(),
                        np.abs(jp - np.reshape(lib.jacobian_params(x, th, p), jp.shape)).max(),
                        np.abs(np.array(f["ik"](x, p)).ravel() - lib.ik(x, p)).max())
            F, Fx, Fp = (np.array(v) for v in f["indicators"](x, p))
            worst = max(worst, np.abs(F.ravel() - lib.indicators(x, p)).max())
            for s in range(len(pkg.SUBSETS)):
                _, gx, gp = lib.indicators_gradient(s, x, p)
                worst = max(worst, np.abs(Fx[s] - gx).max(), np.abs(Fp[s] - gp).max())
    assert worst < 1e-12, worst


def test_mrp_sensitivities_match_generated(fourrpr):
    pkg, f = fourrpr
    branches = [tuple(b) for b in f["manifest"]["MRP_BRANCHES"]]
    assert len(branches) == sum(len(s.passive) for s in pkg.SCHEMES)
    import generated.fourrpr  # noqa: F401  (the design points use the shipped package)
    from mrpgen import description
    from mrpgen.experiments import design

    robot = description.load(ROOT / "robots" / "4rpr.yaml")
    worst, n = 0.0, 0
    for c, (s, k) in enumerate(branches):
        for P in ((0.3, 0.2), (0.35, 0.3), (0.2, 0.35)):
            dp = design.design_point(pkg, robot, s, P, k=k, dx=1e-4)
            if not dp.ok:
                continue
            res = pkg.mrp(s, dp.theta, dp.pose, pkg.NOMINAL, k)
            r, A, dtdp, dtdt = (np.array(v) for v in f["mrp"](c, res.x, res.theta,
                                                              pkg.NOMINAL))
            assert np.abs(r).max() < 1e-12
            scale = np.abs(res.dtheta_dparams).max()
            worst = max(worst, np.abs(dtdp - res.dtheta_dparams).max() / scale)
            n += 1
    assert n >= 12 and worst < 1e-12, (n, worst)


def test_casadi_files_are_deterministic():
    a = {k: v for k, v in generate(ROOT / "robots" / "4rpr.yaml").files.items()
         if k.startswith("casadi_")}
    b = {k: v for k, v in generate(ROOT / "robots" / "4rpr.yaml").files.items()
         if k.startswith("casadi_")}
    assert set(a) == set(cx.FILES) and a == b
