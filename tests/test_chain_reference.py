"""Chain-leg robots: the generated code (Python module and C library) against the independent
Pinocchio reference (mrpgen/reference/chain_ref.py), against finite differences of it and
against closed forms: closure, Jacobians, completion, FK, indicators and their gradients, MRPs
and dtheta/dparams, on the 4RPR and hexapod7 written as chains and on hexapod7u (U joints with
an offset between their axes: no distance equation exists)."""

from __future__ import annotations

import contextlib
import io
import json
import math
from pathlib import Path

import numpy as np
import pytest
import yaml
from chains.convert import as_chains

from mrpgen import description as D
from mrpgen.cli import main
from mrpgen.codegen.build import build
from mrpgen.experiments.plant import Encoder, Plant, write_csv
from mrpgen.package import c_library, load_package
from mrpgen.reference.chain_ref import ChainReference
from mrpgen.reference.pinocchio_ref import PinocchioReference

ROOT = Path(__file__).resolve().parents[1]

H = 1e-6


def planar_chain_4rpr(out: Path, name: str = "fourrprc", frame_leg: bool = False) -> Path:
    """robots/4rpr.yaml as chains, each R joint starting at the leg's home direction (from 0
    the loader assembles leg 2 with a negative length); ``frame_leg``: leg 1 as R-P-R (the
    last R with an origin rotation) closed in a frame with a tip rotation (3 rows)."""
    src = D.load(ROOT / "robots" / "4rpr.yaml")
    path = as_chains(ROOT / "robots" / "4rpr.yaml", out / f"{name}.yaml", name)
    doc = yaml.safe_load(path.read_text())
    x, y, phi = src.home_pose
    rot = np.array([[math.cos(phi), -math.sin(phi)], [math.sin(phi), math.cos(phi)]])
    for leg, spec in zip(src.legs, doc["legs"], strict=True):
        v = np.array([x, y]) + rot @ src.platform_point(leg.platform) - src.base_point(leg.base)
        spec["chain"][0]["home"] = math.atan2(v[1], v[0])
    if frame_leg:
        doc["legs"][0]["chain"].append({"type": "R", "rotation": [0.3]})
        doc["legs"][0]["closure"] = "frame"
        doc["legs"][0]["tip_rotation"] = [-0.2]
    path.write_text(yaml.safe_dump(doc, sort_keys=False))
    return path


def spatial_chain(src: Path, out: Path, name: str, frame_leg: bool = False) -> Path:
    """A spatial robot as chains; ``frame_leg``: leg 1's S as three revolutes (z, y, x, the
    first with an origin rotation) and a frame closure with a tip rotation (6 rows)."""
    path = as_chains(src, out / f"{name}.yaml", name) if "chain" not in src.read_text() else src
    if frame_leg:
        doc = yaml.safe_load(path.read_text())
        doc["name"] = name
        doc["legs"][0]["chain"] += [{"type": "R", "axis": a, "rotation": r} for a, r in
                                    (([0, 0, 1], [0.1, -0.2, 0.3]), ([0, 1, 0], [0, 0, 0]),
                                     ([1, 0, 0], [0, 0, 0]))]
        doc["legs"][0]["closure"] = "frame"
        doc["legs"][0]["tip_rotation"] = [0.2, 0.1, -0.3]
        path = out / f"{name}.yaml"
        path.write_text(yaml.safe_dump(doc, sort_keys=False))
    return path


CASES = {
    "fourrprc": lambda out: planar_chain_4rpr(out),
    "hexapod7c": lambda out: spatial_chain(ROOT / "robots" / "hexapod7.yaml", out, "hexapod7c"),
    "hexapod7u": lambda out: ROOT / "tests" / "data" / "hexapod7u.yaml",
}
FRAME_CASES = {
    "fourrprf": lambda out: planar_chain_4rpr(out, "fourrprf", frame_leg=True),
    "hexapod7uf": lambda out: spatial_chain(ROOT / "tests" / "data" / "hexapod7u.yaml", out,
                                            "hexapod7uf", frame_leg=True),
}


def _built(name, make, tmp_path_factory):
    out = tmp_path_factory.mktemp(name)
    path = make(out)
    build(path, out / "pkg")
    pkg = load_package(out / "pkg")
    return D.load(path), {"python": pkg, "c": c_library(pkg)}, pkg


@pytest.fixture(scope="module", params=sorted(CASES))
def built(request, tmp_path_factory):
    return _built(request.param, CASES[request.param], tmp_path_factory)


@pytest.fixture(scope="module", params=sorted(FRAME_CASES))
def built_frame(request, tmp_path_factory):
    return _built(request.param, FRAME_CASES[request.param], tmp_path_factory)


def fd(f, v, h=H):
    v = np.asarray(v, dtype=float)
    return np.array([(f(v + h * e) - f(v - h * e)) / (2 * h) for e in np.eye(len(v))]).T


def state(robot, seed=0):
    """A reference at parameters 1e-3 off nominal, closed configurations near home."""
    rng = np.random.default_rng(seed)
    ref = ChainReference(robot, ChainReference(robot).random_parameters(rng))
    return ref, ref.random_configurations(3, rng), rng


def test_dispatch_and_home(built):
    robot, _, _ = built
    ref = PinocchioReference(robot)
    assert isinstance(ref, ChainReference)
    assert np.abs(ref.phi(robot.home_pose)).max() < 1e-12
    assert np.allclose(ref.readings(robot.home_pose), robot.home_theta, atol=1e-12)
    z = np.array(robot.home_pose) + np.random.default_rng(9).uniform(-0.01, 0.01, ref.n_pose)
    closed = ref.project_passive(z)  # completion: the platform kept, every chain closed
    assert np.array_equal(closed[:ref.nplatform], z[:ref.nplatform])
    assert np.abs(ref.phi(closed)).max() < 1e-13


def _closure_checks(robot, engines):
    ref, zs, rng = state(robot)
    p = ref.params
    n = ref.n_pose
    for z in zs:
        y = z + rng.uniform(-0.02, 0.02, n)  # off the closure: Phi itself, not only zero
        th = ref.readings(z) + rng.uniform(-0.01, 0.01, robot.m)
        g = ref.closure_residual(y, th)
        jz = ref.closure_jacobian_pose(y)
        # the reference's own Jacobian (frame Jacobians) is the derivative of its closure
        assert np.abs(jz - fd(lambda v, th=th: ref.closure_residual(v, th), y)).max() < 1e-8
        jp = ref.param_fd(lambda r, y=y, th=th: r.closure_residual(y, th))
        for name, eng in engines.items():
            assert np.abs(np.asarray(eng.closure(y, th, p)) - g).max() < 1e-13, name
            got = np.asarray(eng.jacobian_pose(y, th, p)).reshape(jz.shape)
            assert np.abs(got - jz).max() < 1e-12, name
            jt = np.asarray(eng.jacobian_theta(y, th, p)).reshape(robot.m, robot.m)
            assert np.array_equal(jt, -np.eye(robot.m)), name  # dg_k/dtheta_k = -1
            got = np.asarray(eng.jacobian_params(y, th, p)).reshape(jp.shape)
            assert np.abs(got - jp).max() < 1e-8, name


def test_closure_and_jacobians_match_the_reference(built):
    robot, engines, _ = built
    _closure_checks(robot, engines)


def test_frame_closures_match_the_reference(built_frame):
    """A leg closed in the platform frame (planar angle, spatial vee(E - E^T) / 2 rows)."""
    robot, engines, _ = built_frame
    assert any(c.closure == "frame" for c in robot.chains)
    _closure_checks(robot, engines)


def test_indicators_and_gradients_match_the_reference(built):
    robot, engines, pkg = built
    ref, zs, _ = state(robot, 1)
    p = ref.params
    subsets = [tuple(s) for s in pkg.SUBSETS]
    assert sorted(subsets) == ref.subsets()
    for z in zs[:2]:
        want = np.array([ref.indicator(z, s) for s in subsets])
        scale = np.abs(want).max()
        assert scale > 0
        assert np.abs(np.asarray(pkg.indicators(z, p)) - want).max() < 1e-12 * scale
        for name, eng in engines.items():
            assert np.abs(np.asarray(eng.ik(z, p)) - ref.readings(z)).max() < 1e-14, name
        for s in (0, len(subsets) - 1):
            dz = ref.indicator_gradient_z(z, subsets[s])
            dp = ref.param_fd(lambda r, z=z, s=s: r.indicator(z, subsets[s]))
            for name, eng in engines.items():
                every = eng.indicators_gradient(s, z, p)[0]
                assert np.abs(np.asarray(every) - want).max() < 1e-12 * scale, name
                F, gz, gp = eng.indicator_gradient(s, z, p)
                assert abs(F - want[s]) < 1e-12 * scale, name
                assert np.abs(np.asarray(gz) - dz).max() < 1e-6 * scale, name
                assert np.abs(np.asarray(gp) - dp).max() < 1e-6 * scale, name


def test_fk_matches_the_reference(built):
    robot, engines, pkg = built
    ref, zs, rng = state(robot, 2)
    p = ref.params
    for z, sub in zip(zs, ([0] + [len(pkg.SUBSETS) - 1] * 2), strict=True):
        sel = list(pkg.SUBSETS[sub])
        th = ref.readings(z)
        others = [k for k in range(robot.m) if k not in sel]
        th[others] += 0.05  # readings fk must not read
        guess = z + rng.uniform(-0.01, 0.01, len(z))
        want, status = ref.fk(th, sel, guess)
        assert status == "ok" and np.abs(want - z).max() < 1e-10
        for name, eng in engines.items():
            res = eng.fk(th, sel, guess, p)
            assert res.status == pkg.OK, name
            assert np.abs(np.asarray(res.x) - want).max() < 1e-11, name


def test_mrps_and_sensitivities_match_the_reference(built):
    """Every MRP the generated code finds from a random closed configuration (radius 0.5) is
    the reference's Newton solution from the same start; dtheta/dparams (first two) equal
    central differences of the reference's solve on rebuilt models."""
    robot, engines, pkg = built
    ref, zs, _ = state(robot, 3)
    p = ref.params
    found = 0
    for s, sc in enumerate(pkg.SCHEMES[:4]):
        for z in zs[:2]:
            th = ref.readings(z)
            res = engines["python"].mrp(s, th, z, p, 0, radius=0.5)
            if not res.ok:
                continue
            zr, tr = ref.mrp(sc.locked, sc.passive[0], th, z)
            assert abs(ref.indicator(zr, sorted([*sc.locked, sc.passive[0]]))) < 1e-14
            sens = ref.mrp_sensitivity(sc.locked, sc.passive[0], th, zr) if found < 2 else None
            found += 1
            for name, eng in engines.items():
                got = eng.mrp(s, th, z, p, 0, radius=0.5)
                assert got.ok, name
                assert np.abs(np.asarray(got.x) - zr).max() < 1e-11, name
                assert np.abs(np.asarray(got.theta) - tr).max() < 1e-12, name
                if sens is not None:
                    dtp = np.asarray(got.dtheta_dparams).reshape(sens.shape)
                    assert np.abs(dtp - sens).max() < 1e-7 * max(1.0, np.abs(sens).max()), name
    assert found >= 2


@pytest.fixture(scope="module")
def fourrprc(tmp_path_factory):
    return _built("fourrprc", CASES["fourrprc"], tmp_path_factory)


def test_closed_forms_on_the_4rpr_chain(fourrprc):
    """R-P legs: prismatic coordinate |B - A|, revolute atan2(B - A), reading |B - A| - offset
    (the reference's completion and readings, and the generated ik and closure)."""
    robot, engines, _ = fourrprc
    ref, zs, _ = state(robot, 4)
    values = robot.values(ref.params)
    for z in zs:
        x, y, phi = z[:3]
        rot = np.array([[math.cos(phi), -math.sin(phi)], [math.sin(phi), math.cos(phi)]])
        for k, leg in enumerate(robot.legs):
            v = (np.array([x, y]) + rot @ robot.platform_point(leg.platform, ref.params)
                 - robot.base_point(leg.base, ref.params))
            q = z[3 + 2 * k: 5 + 2 * k]
            assert abs(q[1] - np.linalg.norm(v)) < 1e-13
            assert abs(math.remainder(q[0] - math.atan2(v[1], v[0]), 2 * math.pi)) < 1e-13
            want = np.linalg.norm(v) - robot.offset(leg, values)
            assert abs(ref.readings(z)[k] - want) < 1e-13
            for name, eng in engines.items():
                assert abs(np.asarray(eng.ik(z, ref.params))[k] - want) < 1e-13, name
        for name, eng in engines.items():  # closed at the closed-form readings
            got = np.asarray(eng.closure(z, ref.readings(z), ref.params))
            assert np.abs(got).max() < 1e-13, name


@pytest.fixture(scope="module")
def hexapod7u(tmp_path_factory):
    return _built("hexapod7u", CASES["hexapod7u"], tmp_path_factory)


def plant_records(robot, pkg, plant, configs=2):
    """MRPs measured on the plant (exact encoders, event method): locked at the readings of
    the generated nominal MRPs found from random closed configurations (radius 1)."""
    nom = ChainReference(robot)
    out = []
    for z in nom.random_configurations(configs, np.random.default_rng(5)):
        th = nom.readings(z)
        for s, sc in enumerate(pkg.SCHEMES):
            res = pkg.mrp(s, th, z, None, 0, radius=1.0)
            if not res.ok or res.theta.min() < 0.01:
                continue
            rec = plant.mrp_events({k: float(res.theta[k]) for k in sc.locked}, sc.driver,
                                   sc.passive[0], res.x, 0.02)
            if rec.ok:
                out.append((s, rec))
    return out


def test_plant_on_a_chain_robot_and_calibration_of_the_offsets(hexapod7u, tmp_path):
    """The plant simulates hexapod7u through the chain reference: its records are the
    reference's Newton MRPs and the generated MRPs at the true parameters; `mrpgen calibrate`
    recovers the U offsets e_k (+-1 mm on the plant) from them."""
    robot, engines, pkg = hexapod7u
    names = list(robot.parameter_names)
    true = robot.nominal_vector()
    offsets = [names.index(f"e{k + 1}") for k in range(7)]
    true[offsets] += 1e-3 * np.array([1, -1, 1, -1, 1, -1, 1])
    plant = Plant(robot, true, Encoder())
    assert isinstance(plant.ref, ChainReference)
    recs = plant_records(robot, pkg, plant)
    assert len(recs) >= 10
    for s, rec in recs[:4]:
        sc = pkg.SCHEMES[s]
        read = np.array([rec.readings[n] for n in robot.actuator_names])
        _, want = plant.ref.mrp(sc.locked, sc.passive[0], read, rec.pose)
        assert np.abs(read - want).max() < 1e-12
        got = engines["c"].mrp(s, read, rec.pose, true, 0)
        assert got.ok and np.abs(np.asarray(got.theta) - read).max() < 1e-12
    data = tmp_path / "h7u.csv"
    write_csv([r for _, r in recs], data, robot)
    buf = io.StringIO()
    with contextlib.redirect_stdout(buf):
        assert main(["calibrate", str(robot.path), str(data), "--calibrate",
                     ",".join(names[i] for i in offsets), "-g", str(Path(pkg.__file__).parent),
                     "--json"]) == 0
    est = json.loads(buf.getvalue())["parameters"]
    assert max(abs(est[names[i]] - true[i]) for i in offsets) < 1e-9
