"""A public URDF read as is: Gepetto's five-bar linkage (robots/gepetto_5bar.*). Its geometry, read
through the sidecar, against Pinocchio's forward kinematics of the same file; the build refused
in one line (two arms for two DOF: not redundantly actuated). And the oriented base frame and the
in-plane link lengths it needs, on the 4RRR turned into the URDF's yz plane with its links
stacked along the revolute axes: the same description and code as robots/4rrr.yaml."""

from __future__ import annotations

import hashlib
import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from conftest import ROOT

from mrpgen import urdf
from mrpgen.codegen.build import generate
from mrpgen.description import distance_residuals, load
from mrpgen.errors import RobotFileError

ROBOTS = ROOT / "robots"
URDF, LOOPS = ROBOTS / "gepetto_5bar.urdf", ROBOTS / "gepetto_5bar.loops.yml"
#: base frame = root link turned by pitch pi/2: its columns are the base axes in the URDF frame
TURN = np.array([[0.0, 0.0, 1.0], [0.0, 1.0, 0.0], [-1.0, 0.0, 0.0]])


def test_public_urdf_is_the_source_file():
    digest = hashlib.sha256(URDF.read_bytes()).hexdigest()
    assert f"SHA-256 {digest}" in (ROBOTS / "gepetto_5bar.SOURCE").read_text()
    assert "BSD 3-Clause License" in (ROBOTS / "gepetto_5bar.SOURCE").read_text()


def test_public_five_bar_refused_in_one_line(tmp_path):
    res = subprocess.run([sys.executable, "-m", "mrpgen.cli", "build", str(URDF), "--closures",
                          str(LOOPS), "-o", str(tmp_path / "out"), "--no-compile"], cwd=ROOT,
                         capture_output=True, text=True, timeout=300)
    assert res.returncode == 2, res.stderr
    assert res.stderr.count("\n") == 1 and "Traceback" not in res.stderr, res.stderr
    assert f"{LOOPS}:" in res.stderr and ": name_mot: not redundantly actuated: m = 2 " \
        "actuators for dof = 2" in res.stderr, res.stderr


def _unchecked(monkeypatch):
    """The description as read, without the redundancy check that refuses it."""
    monkeypatch.setattr(urdf._Sidecar, "check_mobility", lambda self, robot: robot)
    return load(URDF, LOOPS)


def _pinocchio(params: dict):
    """Pinocchio's model of the file, the bound joint origins moved to the parameters."""
    import pinocchio as pin

    model = pin.buildModelFromUrdf(str(URDF))
    origins = {"free1": (0, -params["a1"], 0.05), "closedloop1_A": (0, -params["d1"], 0),
               "free2": (0, params["a2"], 0), "closedloop1_B": (0, -params["d2"], 0.05)}
    for joint, xyz in origins.items():
        j = model.getJointId(joint)
        model.jointPlacements[j].translation = np.array(xyz, dtype=float)
    return pin, model


def test_public_five_bar_legs_match_pinocchio(monkeypatch):
    """Each arm's distance equation vanishes at the point where Pinocchio puts the arm's end for
    any crank and elbow angles, at nominal and at perturbed parameters (the encoder offset o2
    shifts the reading: URDF coordinate = o2 + reading)."""
    robot = _unchecked(monkeypatch)
    assert [leg.kind for leg in robot.legs] == ["crank", "crank"]
    rng = np.random.default_rng(3)
    names = robot.parameter_names
    for trial in range(12):
        values = robot.nominal_vector() + (0 if trial == 0 else rng.normal(0, 0.02, len(names)))
        params = dict(zip(names, values))
        pin, model = _pinocchio(params)
        data = model.createData()
        q = rng.uniform(-1.2, 1.2, model.nq)
        pin.forwardKinematics(model, data, q)
        theta = np.array([q[model.idx_qs[model.getJointId("mot1")]],
                          q[model.idx_qs[model.getJointId("mot2")]] - params["o2"]])
        for k, end in enumerate(("closedloop1_A", "closedloop1_B")):
            point = TURN.T @ data.oMi[model.getJointId(end)].translation
            assert abs(point[2] - 0.15) < 1e-12  # the plane: both arms end at URDF x = 0.15
            g = distance_residuals(robot, point[:2], theta, values)
            assert abs(g[k]) < 1e-12, (trial, k, g)
        wrong = distance_residuals(robot, point[:2] + [0.01, 0], theta, values)
        assert abs(wrong[1]) > 1e-4


def test_public_five_bar_needs_the_turned_base(tmp_path):
    """Without the turn the revolutes lie along the base x axis: refused, naming the joint."""
    s = tmp_path / "five.loops.yml"
    s.write_text(LOOPS.read_text().replace("base_frame: {frame: built, rpy: [0, pi/2, 0]}\n", ""))
    with pytest.raises(RobotFileError, match=r"five.loops.yml:\d+: closed_loop\[1\]: ") as info:
        load(URDF, s)
    assert "the revolute 'mot1' does not turn about the z axis" in str(info.value)


BAD_BASE = [
    ("rpy_length", "rpy: [0, pi/2, 0]", "rpy: [0, pi/2]", "base_frame.rpy",
     "expected a list of 3 numbers"),
    ("rpy_parameter", "rpy: [0, pi/2, 0]", "rpy: [0, a1, 0]", "base_frame.rpy[2]", "a1"),
    ("unknown_key", "rpy: [0, pi/2, 0]}", "rpy: [0, pi/2, 0], xyz: [0, 0, 0]}", "base_frame",
     "unknown key 'xyz'"),
    ("missing_frame_key", "{frame: built, rpy", "{rpy", "base_frame", "frame"),
    ("unknown_frame", "frame: built", "frame: bulit", "base_frame.frame",
     "no link, joint or frame named 'bulit'"),
    ("frame_not_on_root", "frame: built", "frame: rod", "base_frame.frame",
     "is not fixed to the URDF's root link"),
]


@pytest.mark.parametrize("case", BAD_BASE, ids=[c[0] for c in BAD_BASE])
def test_bad_base_frame(tmp_path, case):
    _, old, new, key, words = case
    text = LOOPS.read_text()
    assert old in text
    s = tmp_path / "five.loops.yml"
    s.write_text(text.replace(old, new, 1))
    with pytest.raises(RobotFileError) as info:
        load(URDF, s)
    message = str(info.value)
    assert "\n" not in message and message.startswith(str(s)), message
    assert f": {key}" in message and words in message, message


# ----------------------------------------------------------- the 4RRR in the URDF's yz plane

def _turned_4rrr(tmp_path: Path) -> tuple[Path, Path]:
    """robots/4rrr.urdf + loops with the plane turned onto the URDF's yz plane (every base joint
    turned by pitch pi/2) and every distal link 0.05 m up its elbow's axis (the elbow origin
    raised, the distal end lowered back)."""
    u = (ROBOTS / "4rrr.urdf").read_text()
    s = (ROBOTS / "4rrr.loops.yml").read_text()
    for name, (x, y) in {"A1": (0, 0), "A2": (0.6, 0), "A3": (0.6, 0.6), "A4": (0, 0.6)}.items():
        old = f'<joint name="{name}" type="revolute">\n    <parent link="base"/>\n'
        at = u.index(old)
        o_old = u[at:].index("<origin") + at
        o_end = u[o_old:].index("/>") + o_old + 2
        u = u[:o_old] + f'<origin xyz="0 {y} {-x}" rpy="0 1.5707963267948966 0"/>' + u[o_end:]
    for k in range(1, 5):
        u = u.replace(f'<joint name="elbow{k}" type="revolute">\n    <parent link="crank{k}"/>\n'
                      f'    <child link="distal{k}"/>\n    <origin xyz="0.3 0 0"',
                      f'<joint name="elbow{k}" type="revolute">\n    <parent link="crank{k}"/>\n'
                      f'    <child link="distal{k}"/>\n    <origin xyz="0.3 0 0.05"')
        s = s.replace(f"elbow{k}: {{xyz: [a{k}, 0, 0]}}", f"elbow{k}: {{xyz: [a{k}, 0, 0.05]}}")
    for fix, d in (("tip2_fix", "d2"), ("tip3_fix", "d3"), ("tip4_fix", "d4"), ("B1", "d1")):
        at = u.index(f'<joint name="{fix}"')
        o_old = u[at:].index('<origin xyz="0.3 0 0"') + at
        u = u[:o_old] + '<origin xyz="0.3 0 -0.05"' + u[o_old + len('<origin xyz="0.3 0 0"'):]
        s = s.replace(f"{fix}: {{xyz: [{d}, 0, 0]}}", f"{fix}: {{xyz: [{d}, 0, -0.05]}}")
    s = s.replace("  A2: {xyz: [LH, 0, 0]}", "  A2: {xyz: [0, 0, -LH]}")
    s = s.replace("  A3: {xyz: [LH, LV, 0]}", "  A3: {xyz: [0, LV, -LH]}")
    s = s.replace("platform_frame: centre", "base_frame: {frame: base, rpy: [0, pi/2, 0]}\n"
                  "platform_frame: centre")
    (tmp_path / "t.urdf").write_text(u)
    (tmp_path / "t.loops.yml").write_text(s)
    return tmp_path / "t.urdf", tmp_path / "t.loops.yml"


def test_turned_4rrr_is_the_4rrr(tmp_path):
    """Same legs as robots/4rrr.yaml, and every generated file its checked-in golden
    (generated/fourrrr) but for the model hash."""
    from test_urdf import _same_legs

    u, s = _turned_4rrr(tmp_path)
    _same_legs(load(ROBOTS / "4rrr.yaml"), load(u, s))
    files = {n: t for n, t in generate(u, s).files.items() if not n.endswith(".casadi")}
    golden = ROOT / "generated" / "fourrrr"

    def model_hash(init: str) -> str:
        return next(ln for ln in init.splitlines() if ln.startswith("MODEL_HASH")).split('"')[1]

    ka, kb = model_hash((golden / "__init__.py").read_text()), model_hash(files["__init__.py"])
    assert ka != kb and set(files) <= {p.name for p in golden.iterdir()}
    for name, text in files.items():
        assert (golden / name).read_text().replace(ka, "H") == text.replace(kb, "H"), name


def test_turned_4rrr_geometry_is_pinocchios(tmp_path):
    """The turned file's own kinematics (Pinocchio) satisfy the 4RRR's distance equations: the
    base turn and the in-plane lengths are read from the file, not assumed."""
    import pinocchio as pin

    u, s = _turned_4rrr(tmp_path)
    robot = load(u, s)
    model = pin.buildModelFromUrdf(str(u))
    data = model.createData()
    rng = np.random.default_rng(5)
    for _ in range(10):
        q = rng.uniform(-1.0, 1.0, model.nq)
        pin.forwardKinematics(model, data, q)
        pin.updateFramePlacements(model, data)
        theta = [q[model.idx_qs[model.getJointId(f"A{k}")]] for k in range(1, 5)]
        for k, tip in enumerate(("B1", "tip2", "tip3", "tip4")):
            f = model.getFrameId(tip)
            point = TURN.T @ data.oMf[f].translation
            assert abs(point[2]) < 1e-12
            # leg k's end at that point; the other legs' residuals are not looked at
            pose = np.array([*point[:2], 0.0])
            pose[:2] -= _platform_offset(robot, k)
            g = distance_residuals(robot, pose, theta, robot.nominal_vector())
            assert abs(g[k]) < 1e-12, (k, g)


def _platform_offset(robot, k: int) -> np.ndarray:
    """Leg k's platform point at pose (0, 0, 0): the pose putting it at a point is that point
    less this (the platform not turned)."""
    from mrpgen.description import leg_ends

    return leg_ends(robot, np.zeros(3), robot.nominal_vector())[k]


def test_layered_prismatic_legs_are_the_4rpr(tmp_path):
    """Every slider 0.05 m up its base revolute's axis (the platform with it): the planar legs
    are measured in the plane, so the description is still robots/4rpr.yaml's."""
    from test_urdf import _same_legs

    u = (ROBOTS / "4rpr.urdf").read_text()
    for k in range(1, 5):
        old = (f'<joint name="leg{k}_P" type="prismatic">\n    <parent link="leg{k}_arm"/>\n'
               f'    <child link="leg{k}_slider"/>\n    <origin xyz="0 0 0"')
        assert old in u
        u = u.replace(old, old[:-6] + '0 0 0.05"')
    (tmp_path / "4rpr.urdf").write_text(u)
    _same_legs(load(ROBOTS / "4rpr.yaml"), load(tmp_path / "4rpr.urdf", ROBOTS / "4rpr.loops.yml"))


# ------------------------------------------- a robot given only as URDF + sidecar, end to end

def _turned_4rpr(tmp_path: Path) -> Path:
    """robots/4rpr.urdf hung from a new root link turned by pitch -pi/2 (the machine in the
    URDF's yz plane), in robot-file form (robot.yaml naming its URDF); the base frame is the
    new root turned back."""
    u = (ROBOTS / "4rpr.urdf").read_text()
    at = u.index('<link name="base"/>')
    u = u[:at] + ('<link name="world"/>\n  <joint name="turn" type="fixed">\n    <parent '
                  'link="world"/>\n    <child link="base"/>\n    <origin xyz="0 0 0" '
                  'rpy="0 1.5707963267948966 0"/>\n  </joint>\n  ') + u[at:]
    s = (ROBOTS / "4rpr.loops.yml").read_text().replace(
        "platform_frame: platform", "base_frame: {frame: world, rpy: [0, pi/2, 0]}\n"
        "platform_frame: platform")
    (tmp_path / "4rpr.urdf").write_text(u)
    (tmp_path / "robot.yaml").write_text(f"urdf: 4rpr.urdf\n{s}")
    return tmp_path / "robot.yaml"


def _cli(*args) -> subprocess.CompletedProcess:
    res = subprocess.run([sys.executable, "-m", "mrpgen.cli", *map(str, args)], cwd=ROOT,
                         capture_output=True, text=True, timeout=300)
    assert res.returncode == 0, res.stdout + res.stderr
    return res


def test_urdf_robot_builds_verifies_and_self_calibrates(tmp_path):
    """build -> verify (generated code against Pinocchio) -> simulate (the Pinocchio plant at
    the paper's pi0 + (1, -1, -1, -1, 1) mm, exact encoders) -> calibrate (C engine): the plant's
    parameters back to 1e-10, from nothing but the turned URDF and its sidecar."""
    from test_urdf import _same_legs

    robot = _turned_4rpr(tmp_path)
    _same_legs(load(ROBOTS / "4rpr.yaml"), load(robot))
    gen, data = tmp_path / "gen", tmp_path / "mrp.csv"
    _cli("build", robot, "-o", gen)
    assert "all within tolerance" in _cli("verify", robot, "-g", gen).stdout
    sim = _cli("simulate", robot, "--points", "circle", "--dx", 0, "--method", "events",
               "-g", gen, "-o", data)
    assert "40 MRP records" in sim.stdout
    out = json.loads(_cli("calibrate", robot, data, "--engine", "c", "--json", "-g", gen).stdout)
    plant = json.loads(Path(f"{data}.plant.json").read_text())["parameters"]
    assert out["status"] == "converged" and out["rank"] == 5
    assert plant == pytest.approx({"L1": 1e-3, "L4": -1e-3, "LH": 0.499, "LV": 0.499,
                                   "k": 0.151}, abs=1e-15)
    for name, value in plant.items():
        assert abs(out["parameters"][name] - value) < 1e-10, (name, out["parameters"][name])


def test_turned_sidecar_fuzz(tmp_path):
    """Seeded hostile values in the turned 4RPR's sidecar (base frame, closures, bindings): each
    either loads or gives one RobotFileError line naming the sidecar, never another exception."""
    import random

    from test_fuzz_legs import _mutations

    robot = _turned_4rpr(tmp_path)
    text = robot.read_text()
    sites = ["rpy: [0, pi/2, 0]", "frame: world", "platform_frame: platform",
             "type: [3d, 3d, 3d]", "name_mot: [leg1_P, leg2_P, leg3_P, leg4_P]",
             "A2: {xyz: [LH, 0, 0]}", "closed_loop: [[leg2_slider, B], [leg3_slider, D]"]
    for site in sites:
        assert site in text, site
    refused = 0
    for mutated in _mutations(text, sites, random.Random(20261215), 60):
        robot.write_text(mutated)
        try:
            load(robot)
        except RobotFileError as exc:
            assert "\n" not in str(exc) and str(exc).startswith(str(robot)), str(exc)
            refused += 1
    assert refused > 40
