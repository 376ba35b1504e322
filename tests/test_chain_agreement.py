"""The general chain path against the distance-leg path on the same machines (issue 8: "the two
indicator paths agree"): the 4RPR and hexapod7 rewritten with chain legs
(tests/chains/convert.py) must give the distance path's kinematics, indicator zero sets, MRPs,
parameter sensitivities and calibration to 1e-12, in C and in Python. The two paths share only
the runtime's Newton loops: the chain path keeps every joint coordinate, its indicator is the
numeric det[E_S; Phi_z] with the adjugate-weighted second derivatives of Phi as gradient, the
distance path eliminates the joints and expands det[r_k] symbolically."""

from __future__ import annotations

from importlib import import_module

import numpy as np
import pytest
from chains.convert import as_chains, urdf_as_chains
from conftest import ROOT

from mrpgen import description as D
from mrpgen import expr as ex
from mrpgen.codegen.build import build
from mrpgen.experiments import design
from mrpgen.package import load_package

#: (distance description, chain description maker, design points). The lower-mobility 3-RPS
#: + UPS: the chain path's R-P-S legs keep their revolute angle, the distance path has a passive
#: plane row per leg instead. The URDF robots with `chains: true`: every URDF joint kept (the
#: leg carrying the platform welded to it: a frame closure); 4rrr's are crank legs.
ROBOTS = {
    "fourrpr": ("4rpr.yaml", lambda tmp: (as_chains(ROOT / "robots" / "4rpr.yaml",
                                                    tmp / "c.yaml", "fourrprchain"), None), 24),
    "hexapod7": ("hexapod7.yaml", lambda tmp: (as_chains(ROOT / "robots" / "hexapod7.yaml",
                                                         tmp / "c.yaml", "hexachain"), None), 8),
    "threerps4": ("3rps4.yaml", lambda tmp: (as_chains(ROOT / "robots" / "3rps4.yaml",
                                                       tmp / "c.yaml", "rpschain"), None), 8),
    "fourrpr_urdf": ("4rpr.yaml", lambda tmp: (ROOT / "robots" / "4rpr.urdf", urdf_as_chains(
        ROOT / "robots" / "4rpr.loops.yml", tmp / "c.yml", "fourrprurdfchain")), 12),
    "fourrrr_urdf": ("4rrr.yaml", lambda tmp: (ROOT / "robots" / "4rrr.urdf", urdf_as_chains(
        ROOT / "robots" / "4rrr.loops.yml", tmp / "c.yml", "fourrrrurdfchain")), 10),
}
TOL = 1e-12


@pytest.fixture(scope="module", params=list(ROBOTS))
def pair(request, tmp_path_factory):
    """(robot, distance package, chain package, design points, perturbed parameters, chain
    robot)."""
    name = request.param
    src, make, n = ROBOTS[name]
    tmp = tmp_path_factory.mktemp(f"chain_{name}")
    path, closures = make(tmp)
    chain = load_package(build(path, tmp / "pkg", closures=closures).out_dir)
    robot = D.load(ROOT / "robots" / src)
    dist = load_package(ROOT / "generated" / robot.name)
    pairs = [(s, k) for s in range(len(dist.SCHEMES))
             for k in range(len(dist.SCHEMES[s].passive))]
    dps, _ = design.designs_near_home(dist, robot, pairs, n, seed=0)
    assert len(dps) == n
    p = dist.NOMINAL + np.random.default_rng(1).uniform(-1e-3, 1e-3, len(dist.NOMINAL))
    return robot, dist, chain, dps, p, D.load(path, closures)


def _complete(chain, theta, p, guess=None):
    """The chain robot's configuration z that fits all readings (the C pose fit)."""
    z, status = chain.c_library().fit_pose(theta, params=p, guess=guess)
    assert status == 0
    return z


def test_dimensions(pair):
    robot, dist, chain, _, _, crobot = pair
    n_joints = sum(len(c.joints) for c in crobot.chains)
    assert chain.NPOSE == dist.NPOSE + n_joints == len(crobot.pose_names)
    assert chain.NPASSIVE == sum(c.rows(robot.space) for c in crobot.chains)
    assert chain.DOF == dist.DOF
    assert chain.SCHEMES == dist.SCHEMES and chain.SUBSETS == dist.SUBSETS
    assert np.array_equal(chain.NOMINAL, dist.NOMINAL)


@pytest.mark.parametrize("engine", ["python", "c"])
def test_mrps_and_sensitivities_agree(pair, engine):
    robot, dist, chain, dps, p, _ = pair
    a = dist if engine == "python" else dist.c_library()
    b = chain if engine == "python" else chain.c_library()
    npl = dist.NPOSE
    for dp in dps:
        k = dist.SCHEMES[dp.scheme].passive.index(dp.passive)
        ra = a.mrp(dp.scheme, dp.theta, guess=dp.pose, k=k, params=p)
        rb = b.mrp(dp.scheme, dp.theta, guess=_complete(chain, dp.theta, p), k=k, params=p)
        assert ra.ok and rb.ok, (dp.scheme, k, ra.status, rb.status)
        assert np.abs(ra.theta - rb.theta).max() < TOL
        assert np.abs(ra.x - rb.x[:npl]).max() < TOL
        assert np.abs(ra.dtheta_dparams - rb.dtheta_dparams).max() < TOL
        # the joint coordinates close every chain: the readings are the actuated joints
        assert np.abs(chain.closure(rb.x, rb.theta, p)).max() < 1e-13


def test_indicator_zero_sets_agree(pair):
    """F_chain(z(x)) = c_S(x) F_dist(x) with c_S nowhere zero near home (the legs' joint
    blocks): the same sign pattern on random poses, and both vanish at every MRP."""
    robot, dist, chain, dps, p, _ = pair
    rng = np.random.default_rng(4)
    home = np.asarray(dist.HOME)
    ratios = []
    for x in _poses(dist, robot, p, rng, 20):
        z = _complete(chain, dist.ik(x, p), p)
        assert np.abs(z[:len(home)] - x).max() < 1e-10
        ratios.append(chain.c_library().indicators(z, p) / dist.indicators(x, p))
    ratios = np.array(ratios)
    assert np.all(np.sign(ratios) == np.sign(ratios[0]))  # no zero crossing of c_S
    assert np.all(np.abs(ratios) > 1e-6 * np.abs(ratios).max(axis=0))
    for dp in dps:
        si = dist.SCHEMES[dp.scheme].indicators[
            dist.SCHEMES[dp.scheme].passive.index(dp.passive)]
        r = dist.mrp(dp.scheme, dp.theta, guess=dp.pose,
                     k=dist.SCHEMES[dp.scheme].passive.index(dp.passive), params=p)
        z = _complete(chain, r.theta, p, guess=None)
        fz = chain.c_library().indicators(z, p)
        scale = np.abs(ratios[:, si]).mean() * np.abs(dist.indicators(home, p)[si])
        assert abs(fz[si]) < 1e-9 * scale


def test_indicator_gradient_matches_differences(pair):
    """The chain path's dF/dz and dF/dparams (adjugate-weighted second derivatives) against
    central differences of its own numeric determinant, at home and at an MRP."""
    robot, dist, chain, dps, p, _ = pair
    dp = dps[0]
    k = dist.SCHEMES[dp.scheme].passive.index(dp.passive)
    zm = chain.mrp(dp.scheme, dp.theta, guess=_complete(chain, dp.theta, p), k=k, params=p).x
    for z in (np.asarray(chain.HOME), zm):
        for s in range(len(chain.SUBSETS)):
            F, dz, dp_ = chain.indicator_gradient(s, z, p)
            ind = chain.c_library().indicators
            fd_z = np.array([(ind(z + h, p)[s] - ind(z - h, p)[s]) / 2e-6
                             for h in np.eye(len(z)) * 1e-6])
            fd_p = np.array([(ind(z, p + h)[s] - ind(z, p - h)[s]) / 2e-6
                             for h in np.eye(len(p)) * 1e-6])
            scale = max(np.abs(fd_z).max(), 1e-300)
            assert np.abs(dz - fd_z).max() < 1e-6 * scale
            assert np.abs(dp_ - fd_p).max() < 1e-6 * scale
            c = chain.c_library().indicator_gradient(s, z, p)
            assert c[0] == F and np.array_equal(c[1], dz) and np.array_equal(c[2], dp_)
            assert chain.c_library().indicators(z, p)[s] == chain.indicators(z, p)[s]


def _poses(dist, robot, p, rng, n):
    """Poses near home the robot can take: FK of readings 1 cm around home (on the motion
    manifold of a lower-mobility robot too)."""
    th0 = dist.ik(dist.HOME, p)
    out = []
    while len(out) < n:
        r = dist.fk(th0 + rng.uniform(-0.01, 0.01, robot.m), dist.SUBSETS[0], params=p)
        if r.ok:
            out.append(r.x)
    return out


def test_forward_kinematics_agrees(pair):
    robot, dist, chain, _, p, _ = pair
    rng = np.random.default_rng(7)
    poses = _poses(dist, robot, p, rng, len(dist.SUBSETS))
    for s, x in enumerate(poses):
        th = dist.ik(x, p)
        fa = dist.fk(th, dist.SUBSETS[s], params=p)
        fb = chain.fk(th, chain.SUBSETS[s], params=p)
        assert fa.ok and fb.ok
        assert np.abs(fa.x - fb.x[:len(x)]).max() < TOL
        assert np.abs(fa.x - x).max() < 1e-12


def test_fit_pose_batch_is_the_single_fit(pair):
    """The vectorised pose fit (fit_pose_batch, chain robots too) is the scalar fit bit for
    bit, and the C's to rounding; its platform pose is the distance path's fit of the same
    readings."""
    robot, dist, chain, dps, p, _ = pair
    cal = import_module(chain.__name__ + ".calibration")
    rt = import_module(chain.__name__ + ".mrp_runtime")
    assert rt._use_batch(cal.MODEL, None, ("closure_and_jacobian_batch",))
    found = [dist.mrp(dp.scheme, dp.theta, guess=dp.pose, params=p,
                      k=dist.SCHEMES[dp.scheme].passive.index(dp.passive)) for dp in dps]
    assert all(r.ok for r in found)
    T = np.array([r.theta for r in found])  # consistent readings at p: one pose fits them
    X = cal.fit_pose_batch(T, params=p)
    # the vectorised path itself, whatever the row count (batch=None loops below BATCH_MIN_ROWS)
    assert np.array_equal(rt.fit_pose_many(cal.MODEL, T, p, batch=True)[0], X)
    lib = chain.c_library()
    for th, x in zip(T, X, strict=True):
        one, status = cal.fit_pose(th, params=p)
        c, c_status = lib.fit_pose(th, params=p)
        d, d_status = dist.c_library().fit_pose(th, params=p)
        assert status == c_status == d_status == 0
        assert np.array_equal(x, one)
        assert np.abs(c - x).max() < TOL
        assert np.abs(d - x[:len(d)]).max() < 1e-10
    poses = np.array([r.x for r in found])
    assert np.abs(X[:, :poses.shape[1]] - poses).max() < 1e-10


def test_batch_indicator_gradient_and_mrp_are_the_scalar(pair):
    """Chain robots have a batch indicator gradient (the runtime's batch adjugate): every
    subset's F, dF/dz and dF/dparams at the design points' configurations, and the Python MRP
    solve of the records in lockstep, are the scalar path's to the bit."""
    robot, dist, chain, dps, p, _ = pair
    cal = import_module(chain.__name__ + ".calibration")
    rt = import_module(chain.__name__ + ".mrp_runtime")
    assert rt.has_batch(cal.MODEL)
    X = np.array([_complete(chain, dp.theta, p) for dp in dps])
    X = np.vstack([X, X + np.random.default_rng(2).normal(scale=1e-3, size=X.shape)])
    P = np.asarray(p, dtype=float)[None, :]
    for s in range(len(chain.SUBSETS)):
        F, fx, fp = cal.MODEL.indicator_gradient_batch(s, X, P)
        for r, x in enumerate(X):
            f, gx, gp = cal.MODEL.indicator_gradient(s, x.tolist(), P[0].tolist())
            assert F[r, 0] == f[0] and np.array_equal(fx[r], gx) and np.array_equal(fp[r], gp)
    s = [dp.scheme for dp in dps]
    k = [dist.SCHEMES[dp.scheme].passive.index(dp.passive) for dp in dps]
    T = np.array([dp.theta for dp in dps])
    a = rt.mrp_many(cal.MODEL, s, k, T, p, X[:len(dps)], batch=True)
    b = rt.mrp_many(cal.MODEL, s, k, T, p, X[:len(dps)], batch=False)
    assert np.all(a.status == 0) and np.array_equal(a.status, b.status)
    for f in ("x", "theta", "dtheta_dparams", "iterations"):
        assert np.array_equal(getattr(a, f), getattr(b, f)), f


def test_calibration_agrees(pair):
    """Both calibration drivers on the same exact MRP records recover the same estimate."""
    robot, dist, chain, dps, p, _ = pair
    records = []
    for dp in dps:
        k = dist.SCHEMES[dp.scheme].passive.index(dp.passive)
        r = dist.mrp(dp.scheme, dp.theta, guess=dp.pose, k=k, params=p)
        assert r.ok
        records.append((dp.scheme, k, r.theta))
    s = [r[0] for r in records]
    k = [r[1] for r in records]
    T = np.array([r[2] for r in records])
    # the actuators' offsets (few records), the others at the plant's values
    names = sorted({n for leg in robot.legs for n in ex.names_in(leg.offset)})
    cal = np.array([n in names for n in dist.PARAMETERS])
    p0 = np.where(cal, dist.NOMINAL, p)
    ca = import_module(dist.__name__ + ".calibration").calibrate(s, T, passive=k, params0=p0,
                                                                 calibrate=names)
    cb = import_module(chain.__name__ + ".calibration").calibrate(s, T, passive=k, params0=p0,
                                                                  calibrate=names)
    assert ca.status == cb.status == "converged" and ca.rank == cb.rank == len(names)
    est_a = np.array([ca.parameters[n] for n in dist.PARAMETERS])
    est_b = np.array([cb.parameters[n] for n in dist.PARAMETERS])
    assert np.abs(est_a - est_b).max() < 1e-11
    assert np.abs(est_b - p).max() < 1e-9  # exact records: the plant itself


def test_chain_design_points_are_distance_mrps(pair):
    """Design points of the chain robot (traced along its locked curves, mrpgen simulate's
    default) are MRPs of the distance model too, with the same driver indicator (full
    mobility)."""
    robot, dist, chain, _, _, crobot = pair
    pairs = [(s, k) for s in range(len(chain.SCHEMES))
             for k in range(len(chain.SCHEMES[s].passive))][:6]
    dps, _ = design.designs_near_home(chain, crobot, pairs, 4, seed=3)
    assert len(dps) == 4
    geo = design._Geometry(robot, dist.NOMINAL)
    for dp in dps:
        k = chain.SCHEMES[dp.scheme].passive.index(dp.passive)
        x, status = dist.c_library().fit_pose(dp.theta)
        r = dist.mrp(dp.scheme, dp.theta, guess=x, k=k)
        assert status == 0 and r.ok
        assert np.abs(r.theta - dp.theta).max() < 1e-12
        assert np.abs(r.x - dp.pose[:len(r.x)]).max() < 1e-12
        if robot.npassive == 0:  # (lower mobility: the distance path's ratio takes the
            # passive rows in, the chain's only the readings on the motion manifold)
            eta = geo.driver_indicator(dist, dist.SCHEMES[dp.scheme], r.x)
            assert abs(eta - dp.driver_indicator) < 1e-9


def test_plan_on_chain_legs(pair):
    """`mrpgen plan` on chain legs: a discrete plan (the casadi export has no chain indicator
    to refine with; it raised a KeyError), whose points are MRPs of the distance model of
    the same machine, with finite predicted sigma."""
    from mrpgen.experiments import plan as PL

    robot, dist, chain, _, _, crobot = pair
    if robot.name != "fourrpr":
        pytest.skip("one chain robot is enough here")
    doc = PL.plan(crobot, chain, 8, dx=1e-4, per_pair=1)
    assert doc["refinement"]["used"] is False and "chain legs" in doc["refinement"]["reason"]
    assert doc["mrps"] == 8 and all(np.isfinite(list(doc["predicted_sigma"].values())))
    for pt in doc["points"]:
        theta = np.array([pt["expected"][n] for n in dist.ACTUATORS])
        sc = dist.SCHEMES[pt["scheme_index"]]
        k = sc.passive.index(list(dist.ACTUATORS).index(pt["passive"]))
        x, status = dist.c_library().fit_pose(theta)
        r = dist.mrp(pt["scheme_index"], theta, guess=x, k=k)
        assert status == 0 and r.ok
        assert np.abs(r.theta - theta).max() < 1e-9
