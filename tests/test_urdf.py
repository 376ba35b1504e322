"""URDF + loop-closure sidecar: the same description and generated code as the robot YAML, and
one-line errors naming the file and the key for bad input."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import sympy as sp
from conftest import ROOT

from mrpgen import expr as ex
from mrpgen.codegen.build import generate
from mrpgen.description import distance_residuals, load
from mrpgen.errors import RobotFileError

ROBOTS = ROOT / "robots"
PAIRS = {"4rpr": ("4rpr.yaml", "4rpr.urdf", "4rpr.loops.yml"),
         "4rrr": ("4rrr.yaml", "4rrr.urdf", "4rrr.loops.yml")}


def _both(robot: str):
    yaml_file, urdf, loops = PAIRS[robot]
    return load(ROBOTS / yaml_file), load(ROBOTS / urdf, ROBOTS / loops)


def _sym(robot, e):
    return ex.to_sympy(e, {n: sp.Symbol(n) for n in robot.parameter_names})


def _same_legs(a, b) -> None:
    assert a.parameters == b.parameters
    assert (a.space, a.dof, a.platform_type, a.home_pose) == (b.space, b.dof, b.platform_type,
                                                              b.home_pose)
    assert a.home_theta == pytest.approx(b.home_theta, abs=1e-15)
    for la, lb in zip(a.legs, b.legs, strict=True):
        assert (la.name, la.joints, la.actuated, la.actuator, la.kind, la.stroke, la.branch) == \
            (lb.name, lb.joints, lb.actuated, lb.actuator, lb.kind, lb.stroke, lb.branch)
        assert la.centre == pytest.approx(lb.centre, abs=1e-15)
        pairs = [(a.base_points[la.base], b.base_points[lb.base]),
                 (a.platform_points[la.platform], b.platform_points[lb.platform]),
                 ((la.offset,), (lb.offset,))]
        for key in ("crank", "axis", "direction"):
            pairs.append((getattr(la, key) or (), getattr(lb, key) or ()))
        if la.length is not None:
            pairs.append(((la.length,), (lb.length,)))
        for xa, xb in pairs:
            assert [_sym(a, e) for e in xa] == [_sym(b, e) for e in xb], la.name


@pytest.mark.parametrize("robot", sorted(PAIRS))
def test_same_description(robot):
    a, b = _both(robot)
    assert (a.name, a.title, a.parameter_names, a.nominal(), a.actuator_names) == \
        (b.name, b.title, b.parameter_names, b.nominal(), b.actuator_names)
    _same_legs(a, b)
    assert a.source_hash != b.source_hash  # the URDF's own bytes make its identity


@pytest.mark.parametrize("robot", sorted(PAIRS))
def test_same_closure_residuals(robot):
    a, b = _both(robot)
    rng = np.random.default_rng(7)
    nominal = a.nominal_vector()
    for _ in range(20):
        pose = np.array(a.home_pose) + rng.normal(0, 0.02, len(a.home_pose))
        theta = np.array(a.home_theta) + rng.normal(0, 0.05, a.m)
        params = nominal + rng.normal(0, 0.01, len(nominal))
        ga = distance_residuals(a, pose, theta, params)
        gb = distance_residuals(b, pose, theta, params)
        assert np.max(np.abs(ga - gb)) <= 1e-14


@pytest.mark.parametrize("robot", sorted(PAIRS))
def test_same_generated_code(robot):
    """Every generated file is the same but for the model hash (the description's identity)."""
    yaml_file, urdf, loops = PAIRS[robot]
    a = generate(ROBOTS / yaml_file)
    b = generate(ROBOTS / urdf, ROBOTS / loops)
    ha, hb = a.files["__init__.py"], b.files["__init__.py"]
    key_a = next(ln for ln in ha.splitlines() if ln.startswith("MODEL_HASH")).split('"')[1]
    key_b = next(ln for ln in hb.splitlines() if ln.startswith("MODEL_HASH")).split('"')[1]
    assert key_a != key_b
    assert sorted(a.files) == sorted(b.files)
    for name in a.files:
        assert a.files[name].replace(key_a, "HASH") == b.files[name].replace(key_b, "HASH"), name


def _copy(tmp_path: Path, robot: str = "4rpr", urdf_edit=None, loops_edit=None,
          yaml_form: bool = False) -> tuple[Path, Path]:
    _, urdf, loops = PAIRS[robot]
    text_u = (ROBOTS / urdf).read_text()
    text_l = (ROBOTS / loops).read_text()
    if urdf_edit:
        text_u = urdf_edit(text_u)
    if loops_edit:
        text_l = loops_edit(text_l)
    u, s = tmp_path / urdf, tmp_path / ("robot.yaml" if yaml_form else loops)
    u.write_text(text_u)
    s.write_text(f"urdf: {urdf}\n{text_l}" if yaml_form else text_l)
    return u, s


def test_robot_yaml_naming_its_urdf(tmp_path):
    _, s = _copy(tmp_path, yaml_form=True)
    a, b = load(ROBOTS / "4rpr.yaml"), load(s)
    _same_legs(a, b)
    assert b.path == str(s)


def test_cli_build_with_closures(tmp_path):
    res = subprocess.run([sys.executable, "-m", "mrpgen.cli", "build", "robots/4rpr.urdf",
                          "--closures", "robots/4rpr.loops.yml", "-o", str(tmp_path / "out"),
                          "--no-compile"], cwd=ROOT, capture_output=True, text=True, timeout=300)
    assert res.returncode == 0, res.stderr
    assert "fourrpr: m = 4 actuators, dof = 3, rho = 1, 12 schemes" in res.stdout
    assert (tmp_path / "out" / "fourrpr.c").exists()


def _sub(old: str, new: str, count: int = 1):
    def edit(text: str) -> str:
        assert old in text, old
        return text.replace(old, new, count)
    return edit


# (name, robot, urdf edit, sidecar edit, file that must be named ("urdf"/"loops"), key, words)
BAD = [
    ("missing_frame", "4rpr", None, _sub("[leg2_slider, B]", "[leg2_slider, Bx]"), "loops",
     "closed_loop[1][2]", "no link, joint or frame named 'Bx'"),
    ("unknown_name_mot", "4rpr", None, _sub("leg2_P, leg3_P", "leg2_Q, leg3_P"), "loops",
     "name_mot[2]", "no movable joint named 'leg2_Q'"),
    ("two_actuated_in_a_leg", "4rpr", None, _sub("[leg1_P, leg2_P", "[leg1_P, A1"), "loops",
     "name_mot[2]", "same leg"),
    ("unsupported_chain_revolute_actuated", "4rpr", None,
     lambda t: t.replace("[leg1_P, leg2_P", "[leg1_P, A2").replace("  leg2_P: {", "  A2: {"),
     "loops", "closed_loop[1]", "chain R-P-R with joint 1 actuated"),
    ("unsupported_chain_extra_joint", "4rpr",
     _sub('<joint name="leg1_C" type="revolute">\n    <parent link="leg1_slider"/>',
          '<link name="extra"/>\n  <joint name="extra_R" type="revolute">\n'
          '    <parent link="leg1_slider"/>\n    <child link="extra"/>\n'
          '    <origin xyz="0 0 0"/>\n    <axis xyz="0 0 1"/>\n'
          '    <limit lower="-1" upper="1" effort="1" velocity="1"/>\n  </joint>\n'
          '  <joint name="leg1_C" type="revolute">\n    <parent link="extra"/>'),
     None, "loops", "platform_frame", "chain R-P-R-R"),
    ("closure_6d_for_3d", "4rpr", None, _sub("type: [3d, 3d, 3d]", "type: [6d, 3d, 3d]"),
     "loops", "type[1]", "needs a 3d closure"),
    ("closure_type_unknown", "4rpr", None, _sub("type: [3d, 3d, 3d]", "type: [3d, 2d, 3d]"),
     "loops", "type[2]", "expected '3d' or '6d'"),
    ("closure_types_wrong_length", "4rpr", None, _sub("type: [3d, 3d, 3d]", "type: [3d, 3d]"),
     "loops", "type", "expected a list of 3 closure types"),
    ("closure_pair_wrong_length", "4rpr", None, _sub("[leg2_slider, B]", "[leg2_slider]"),
     "loops", "closed_loop[1]", "expected a pair"),
    ("closure_both_on_platform", "4rpr", None, _sub("[leg2_slider, B]", "[C, B]"), "loops",
     "closed_loop[1]", "both on the platform"),
    ("unknown_key_top", "4rpr", None, _sub("dof: 3", "dof: 3\nloops: 2"), "loops", "loops",
     "unknown key 'loops'"),
    ("unknown_key_actuator", "4rpr", None, _sub("leg2_P: {name: theta2,",
                                                "leg2_P: {nmae: x, name: theta2,"),
     "loops", "actuators.leg2_P.nmae", "unknown key 'nmae'"),
    ("actuator_not_in_name_mot", "4rpr", None, _sub("  leg3_P: {", "  leg9_P: {"), "loops",
     "actuators.leg9_P", "not in name_mot"),
    ("geometry_unknown_joint", "4rpr", None, _sub("  A4: {xyz", "  A9: {xyz"), "loops",
     "geometry.A9", "no joint named 'A9'"),
    ("geometry_does_not_match_urdf", "4rpr", None, _sub("A2: {xyz: [LH, 0, 0]}",
                                                        "A2: {xyz: [2*LH, 0, 0]}"),
     "loops", "geometry.A2.xyz[1]", "the URDF origin has 0.5"),
    ("geometry_bad_expression", "4rpr", None, _sub("A2: {xyz: [LH, 0, 0]}",
                                                   "A2: {xyz: ['__import__(1)', 0, 0]}"),
     "loops", "geometry.A2.xyz[1]", "not allowed in an expression"),
    ("stroke_no_close", "4rpr", None, _sub("leg2_P: {name: theta2, leg: leg2, stroke: [0.02,",
                                           "leg2_P: {name: theta2, leg: leg2, stroke: [0.3,"),
     "loops", "actuators.leg2_P.stroke", "does not close at the home pose"),
    ("home_theta_mismatch", "4rrr", None, _sub("theta2: 1.3563582699320231",
                                               "theta2: 1.4"),
     "loops", "home.theta.theta2", "does not close"),
    ("prismatic_off_line", "4rpr", _sub('name="leg2_P" type="prismatic">\n    <parent '
                                        'link="leg2_arm"/>\n    <child link="leg2_slider"/>\n'
                                        '    <origin xyz="0 0 0"',
                                        'name="leg2_P" type="prismatic">\n    <parent '
                                        'link="leg2_arm"/>\n    <child link="leg2_slider"/>\n'
                                        '    <origin xyz="0 0.01 0"'),
     None, "loops", "closed_loop[1]", "does not move along the line"),
    ("revolute_not_planar", "4rpr", _sub('<axis xyz="0 0 1"/>', '<axis xyz="1 0 0"/>'), None,
     "loops", "platform_frame", "does not turn about the z axis"),
    ("joint_in_no_leg", "4rpr", _sub("</robot>", '  <link name="tool"/>\n  <joint name="spare" '
                                     'type="revolute">\n    <parent link="base"/>\n    <child '
                                     'link="tool"/>\n    <axis xyz="0 0 1"/>\n    <limit '
                                     'lower="-1" upper="1" effort="1" velocity="1"/>\n  </joint>'
                                     "\n</robot>"),
     None, "urdf", "joint spare", "is in no leg"),
    ("floating_joint", "4rpr", _sub('name="leg1_C" type="revolute"', 'name="leg1_C" '
                                    'type="floating"'),
     None, "urdf", "joint", "mrpgen reads revolute, continuous, prismatic and fixed"),
    ("malformed_xml", "4rpr", lambda t: t[: len(t) // 2], None, "urdf", None,
     "not a valid URDF"),
    ("not_urdf_xml", "4rpr", lambda t: "<html><body/></html>\n", None, "urdf", None,
     "not a valid URDF"),
    ("entity", "4rpr", lambda t: '<?xml version="1.0"?>\n<!DOCTYPE r [<!ENTITY a "b">]>\n'
     + t.split("?>", 1)[1], None, "urdf", None, "entities are not allowed"),
    ("urdf_too_large", "4rpr", lambda t: t.replace("</robot>", "<!--" + "x" * 1_000_000
                                                   + "-->\n</robot>"),
     None, "urdf", None, "file larger than 1000000 bytes: not a URDF"),
    ("urdf_not_text", "4rpr", lambda t: "<robot \udcff", None, "urdf", None, "not UTF-8"),
    # chain legs (chains: true)
    ("chains_not_bool", "4rpr", None, _sub("dof: 3", "dof: 3\nchains: 1"), "loops", "chains",
     "expected true or false"),
    ("chains_rotation_bound", "4rpr", None,
     lambda t: _sub("dof: 3", "dof: 3\nchains: true")(
         _sub("A2: {xyz: [LH, 0, 0]}", "A2: {xyz: [LH, 0, 0], rpy: [0, 0, LH - 0.5]}")(t)),
     "loops", "closed_loop[1]", "a rotation bound to parameters is not supported"),
    ("chains_revolute_not_planar", "4rpr", _sub('<axis xyz="0 0 1"/>', '<axis xyz="1 0 0"/>'),
     _sub("dof: 3", "dof: 3\nchains: true"), "loops", "platform_frame",
     "does not turn about the z axis"),
    ("chains_dof_wrong", "4rpr", None, _sub("dof: 3", "dof: 2\nchains: true"), "loops", "dof",
     "declared dof 2 but the mobility"),
]


@pytest.mark.parametrize("case", BAD, ids=[c[0] for c in BAD])
def test_bad_input(tmp_path, capfd, case):
    name, robot, urdf_edit, loops_edit, where, key, words = case
    if name == "urdf_not_text":
        u, s = _copy(tmp_path, robot)
        u.write_bytes(b"<robot \xff\xfe>")
    else:
        u, s = _copy(tmp_path, robot, urdf_edit, loops_edit)
    with pytest.raises(RobotFileError) as info:
        load(u, s)
    message = str(info.value)
    assert "\n" not in message and len(message) < 600, message
    assert message.startswith(str(u if where == "urdf" else s)), message
    if key:
        assert f": {key}" in message, message
    assert words in message, message
    assert capfd.readouterr().err == ""  # the URDF parser's own report is kept off stderr


def test_urdf_without_sidecar_says_so(tmp_path):
    u, _ = _copy(tmp_path)
    with pytest.raises(RobotFileError, match=r"--closures") as info:
        load(u)
    assert "\n" not in str(info.value)


def test_sidecar_with_urdf_key_and_closures(tmp_path):
    u, s = _copy(tmp_path, yaml_form=True)
    with pytest.raises(RobotFileError, match=r"robot.yaml:1: urdf: the URDF is given on the "):
        load(u, s)


@pytest.mark.parametrize("value", ["/etc/passwd", "../4rpr.urdf", "a\\b.urdf"])
def test_urdf_key_stays_below_the_folder(tmp_path, value):
    _, s = _copy(tmp_path, yaml_form=True)
    s.write_text(s.read_text().replace("urdf: 4rpr.urdf", f"urdf: '{value}'"))
    with pytest.raises(RobotFileError, match=r"robot.yaml:1: urdf: expected a relative path"):
        load(s)


def test_cli_bad_urdf_one_line(tmp_path):
    u, s = _copy(tmp_path, urdf_edit=lambda t: t[:100])
    res = subprocess.run([sys.executable, "-m", "mrpgen.cli", "build", str(u), "--closures",
                          str(s), "--no-compile", "-o", str(tmp_path / "out")], cwd=ROOT,
                         capture_output=True, text=True, timeout=300)
    assert res.returncode == 2
    assert res.stderr.count("\n") == 1 and "not a valid URDF" in res.stderr, res.stderr
    assert "Traceback" not in res.stderr


# ----------------------------------------------------------------------------- spatial
def _joint(name, kind, parent, child, xyz="0 0 0", axis=None) -> str:
    lines = [f'  <link name="{child}"/>', f'  <joint name="{name}" type="{kind}">',
             f'    <parent link="{parent}"/>', f'    <child link="{child}"/>',
             f'    <origin xyz="{xyz}" rpy="0 0 0"/>']
    if axis:
        lines += [f'    <axis xyz="{axis}"/>',
                  '    <limit lower="-3" upper="3" effort="1" velocity="1"/>']
    return "\n".join([*lines, "  </joint>"])


def _params_yaml(robot) -> str:
    return "\n".join(f"  {p.name}: {{nominal: {p.nominal!r}, unit: {json.dumps(p.unit)}, "
                     f"{'' if p.calibrate else 'calibrate: false, '}doc: {json.dumps(p.doc)}}}"
                     for p in robot.parameters)


def _hexapod_urdf(robot) -> tuple[str, str]:
    """hexapod7.yaml as a URDF (leg 1 carries the platform through an S of three revolutes;
    even legs cut at the S (3d closure), odd legs keep their S and are welded (6d)) and its
    sidecar, every attachment coordinate bound to its parameter."""
    def fmt(vec) -> str:
        return " ".join(repr(float(v)) for v in vec)

    out = ['<?xml version="1.0"?>', '<robot name="hexapod7">', '  <link name="base"/>']
    geometry, pairs, types = [], [], []
    b1 = robot.platform_point("B1")
    for k, leg in enumerate(robot.legs, start=1):
        a = robot.base_point(leg.base)
        out.append(_joint(f"U{k}x", "revolute", "base", f"u{k}", fmt(a), "1 0 0"))
        out.append(_joint(f"U{k}y", "revolute", f"u{k}", f"v{k}", axis="0 1 0"))
        out.append(_joint(f"P{k}", "prismatic", f"v{k}", f"slider{k}", axis="0 0 1"))
        geometry.append(f"  U{k}x: {{xyz: [a{k}x, a{k}y, a{k}z]}}")
        if k == 1 or k % 2:
            parent = "slider1" if k == 1 else f"slider{k}"
            last = "platform" if k == 1 else f"end{k}"
            out.append(_joint(f"S{k}x", "revolute", parent, f"s{k}", axis="1 0 0"))
            out.append(_joint(f"S{k}y", "revolute", f"s{k}", f"t{k}", axis="0 1 0"))
            out.append(_joint(f"S{k}z", "revolute", f"t{k}", last, axis="0 0 1"))
        if k > 1:
            b = robot.platform_point(leg.platform) - b1
            out.append(_joint(f"B{k}_fix", "fixed", "platform", f"B{k}", fmt(b)))
            geometry.append(f"  B{k}_fix: {{xyz: [b{k}x - b1x, b{k}y - b1y, b{k}z - b1z]}}")
            pairs.append(f"[end{k}, B{k}]" if k % 2 else f"[slider{k}, B{k}]")
            types.append("6d" if k % 2 else "3d")
    out.append(_joint("origin_fix", "fixed", "platform", "origin", fmt(-b1)))
    geometry.append("  origin_fix: {xyz: [-b1x, -b1y, -b1z]}")
    out.append("</robot>\n")
    params = _params_yaml(robot)
    actuators = "\n".join(f"  P{k}: {{name: theta{k}, offset: L{k}, stroke: [{leg.stroke[0]!r}, "
                          f"{leg.stroke[1]!r}]}}" for k, leg in enumerate(robot.legs, start=1))
    sidecar = (f"mrpgen: 1\nname: hexapod7\ntitle: {robot.title}\nspace: spatial\ndof: 6\n"
               f"platform_frame: origin\nclosed_loop: [{', '.join(pairs)}]\n"
               f"type: [{', '.join(types)}]\nname_mot: [{', '.join(f'P{k}' for k in range(1, 8))}]"
               f"\nparameters:\n{params}\ngeometry:\n" + "\n".join(geometry) +
               f"\nactuators:\n{actuators}\nhome:\n  pose: {list(robot.home_pose)!r}\n")
    return "\n".join(out), sidecar


def test_spatial_ups_legs_u_and_s_from_revolutes(tmp_path):
    """U = two revolutes at one point, S = three (or a 3d cut); 3d and 6d closures."""
    a = load(ROBOTS / "hexapod7.yaml")
    urdf, sidecar = _hexapod_urdf(a)
    (tmp_path / "h.urdf").write_text(urdf)
    (tmp_path / "h.yml").write_text(sidecar)
    b = load(tmp_path / "h.urdf", tmp_path / "h.yml")
    assert [leg.joints for leg in b.legs] == [("U", "P", "S")] * 7
    _same_legs(a, b)
    rng = np.random.default_rng(3)
    for _ in range(10):
        pose = np.array(a.home_pose) + rng.normal(0, 0.02, 6)
        theta = np.array(a.home_theta) + rng.normal(0, 0.02, 7)
        params = a.nominal_vector() + rng.normal(0, 0.01, len(a.parameters))
        assert np.max(np.abs(distance_residuals(a, pose, theta, params)
                             - distance_residuals(b, pose, theta, params))) <= 1e-14


def test_spatial_revolutes_not_concurrent(tmp_path):
    a = load(ROBOTS / "hexapod7.yaml")
    urdf, sidecar = _hexapod_urdf(a)
    urdf = urdf.replace('<joint name="U3y" type="revolute">\n    <parent link="u3"/>\n'
                        '    <child link="v3"/>\n    <origin xyz="0 0 0"',
                        '<joint name="U3y" type="revolute">\n    <parent link="u3"/>\n'
                        '    <child link="v3"/>\n    <origin xyz="0 0 0.01"')
    (tmp_path / "h.urdf").write_text(urdf)
    (tmp_path / "h.yml").write_text(sidecar)
    with pytest.raises(RobotFileError, match=r"h.yml:\d+: closed_loop\[2\]: the leg of 'P3' is "
                       r"the spatial chain R-R-P-S with joint 3 actuated") as info:
        load(tmp_path / "h.urdf", tmp_path / "h.yml")
    assert "\n" not in str(info.value)


def test_point_platform_fivebar3(tmp_path):
    """robots/fivebar3.yaml (three R-R-R arms on a point) as URDF: arm 1 carries the point,
    arms 2 and 3 are cut there."""
    a = load(ROBOTS / "fivebar3.yaml")
    base = {1: ("0 0 0", None), 2: ("0.4 0 0", "[LB, 0, 0]"), 3: ("0.2 0.5 0", "[cx, cy, 0]")}
    out = ['<?xml version="1.0"?>', '<robot name="fivebar3">', '  <link name="base"/>']
    geometry = []
    for k, (xyz, bound) in base.items():
        out.append(_joint(f"A{k}", "revolute", "base", f"crank{k}", xyz, "0 0 1"))
        out.append(_joint(f"elbow{k}", "revolute", f"crank{k}", f"distal{k}", "0.2 0 0",
                          "0 0 1"))
        tip = ("revolute", "platform", "0 0 1") if k == 1 else ("fixed", f"tip{k}", None)
        out.append(_joint(f"tip{k}", tip[0], f"distal{k}", tip[1],
                          f"{a.nominal()[f'd{k}']!r} 0 0", tip[2]))
        geometry += [f"  elbow{k}: {{xyz: [a{k}, 0, 0]}}", f"  tip{k}: {{xyz: [d{k}, 0, 0]}}"]
        if bound:
            geometry.append(f"  A{k}: {{xyz: {bound}}}")
    out.append("</robot>\n")
    params = _params_yaml(a)
    offsets = {1: "0", 2: "o2", 3: "o3"}
    acts = "\n".join(f"  A{k}: {{name: theta{k}, leg: arm{k}, offset: {offsets[k]}, "
                     f"stroke: {list(a.legs[k - 1].stroke)!r}}}" for k in (1, 2, 3))
    theta = ", ".join(f"theta{k}: {v!r}" for k, v in enumerate(a.home_theta, start=1))
    (tmp_path / "f.urdf").write_text("\n".join(out))
    (tmp_path / "f.yml").write_text(
        f"mrpgen: 1\nname: fivebar3\ntitle: {a.title}\nspace: planar\ndof: 2\n"
        "platform_type: point\nplatform_frame: platform\n"
        "closed_loop: [[tip2, platform], [platform, tip3]]\ntype: [3d, 3d]\n"
        f"name_mot: [A1, A2, A3]\nparameters:\n{params}\ngeometry:\n" + "\n".join(geometry)
        + f"\nactuators:\n{acts}\nhome:\n  pose: {list(a.home_pose)!r}\n  theta: {{{theta}}}\n")
    b = load(tmp_path / "f.urdf", tmp_path / "f.yml")
    assert [leg.name for leg in b.legs] == ["arm1", "arm2", "arm3"]
    _same_legs(a, b)
