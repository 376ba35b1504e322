"""Every bad robot file is rejected with one clear line: file, place, problem.

Each file in tests/bad_robots/ is (mostly) robots/4rpr.yaml with one defect, described in its
first comment line. The table below gives, per file, the place the message must name (None when
the problem concerns the whole file) and a fragment of the problem text.
"""

from __future__ import annotations

import os
from pathlib import Path

import pytest

from mrpgen.description import load
from mrpgen.errors import RobotFileError

HERE = Path(__file__).parent
BAD = HERE / "bad_robots"
ROBOTS = HERE.parent / "robots"
MARKER = Path("/tmp/mrpgen_pwned")

CASES = [
    # crank legs (robots/4rrr.yaml with one defect)
    ("crank_direction.yaml", "legs[1].direction", "not used by a planar R-R-R leg"),
    ("crank_missing_length.yaml", "legs[2]", "missing required field 'length'"),
    ("crank_no_home_theta.yaml", "home.theta", "missing the reading of theta2"),
    ("crank_not_closing.yaml", "home.theta.theta2", "does not close at the home pose"),
    ("crank_planar_axis.yaml", "legs[3].axis", "a planar crank turns about the z axis"),
    ("crank_wrong_actuated.yaml", "legs[2]", "unsupported planar chain R-R-R with joint 2"),
    ("crank_zero_vector.yaml", "legs[4].crank", "is the zero vector"),
    ("crank_stroke_turns.yaml", "legs[2].stroke", "more than one turn"),
    # unknown keys
    ("unknown_key_top.yaml", "titel", "unknown key 'titel'"),
    ("huge_coordinate.yaml", None, "outside the admissible range"),
    ("unknown_key_leg.yaml", "legs[2].lenght", "unknown key 'lenght'"),
    ("unknown_key_parameter.yaml", "parameters.k.nomnal", "unknown key 'nomnal'"),
    # missing fields
    ("missing_field_leg.yaml", "legs[3]", "missing required field 'actuator'"),
    ("missing_field_top.yaml", "top level", "missing required field 'home'"),
    # wrong types and shapes
    ("wrong_type_dof.yaml", "dof", "expected an integer, got text 'three'"),
    ("wrong_type_joints.yaml", "legs[1].joints", "expected a list of joint types"),
    ("wrong_type_point.yaml", "base.A2", "expected a list of 2 coordinates, got a number"),
    ("wrong_type_space.yaml", "space", "expected 'planar' or 'spatial'"),
    ("wrong_type_joint_entry.yaml", "legs[2].joints[1]", "unknown planar joint type ['R']"),
    ("wrong_point_length.yaml", "platform.D", "expected a list of 2 coordinates, got 3 values"),
    ("spatial_point_length.yaml", "base.A1", "expected a list of 3 coordinates, got 2 values"),
    ("home_pose_length.yaml", "home.pose", "expected a list of 3 numbers (x, y, phi), got 2"),
    ("top_level_list.yaml", "top level", "expected a mapping, got a list"),
    # duplicates
    ("duplicate_parameter.yaml", "parameters.LH", "duplicate key 'LH' (first given on line 9)"),
    ("duplicate_yaml_key.yaml", "legs[1].offset", "duplicate key 'offset'"),
    ("duplicate_parameter_point.yaml", "base.k",
     "duplicate name 'k' (already used as a parameter)"),
    ("duplicate_base_platform_point.yaml", "platform.A1",
     "duplicate name 'A1' (already used as a base point)"),
    ("duplicate_actuator.yaml", "legs[4].actuator",
     "duplicate name 'theta3' (already used as an actuator)"),
    ("duplicate_leg.yaml", "legs[3].name", "duplicate name 'leg2' (already used as a leg)"),
    # names
    ("not_identifier.yaml", "parameters.k-side", "parameter name 'k-side' is not an identifier"),
    ("not_identifier_underscore.yaml", "parameters.__k", "'__k' is not an identifier"),
    ("reserved_word.yaml", "parameters.lambda", "parameter name 'lambda' is a reserved word"),
    ("reserved_word_c.yaml", "legs[4].actuator", "actuator name 'double' is a reserved word"),
    ("reserved_word_function.yaml", "parameters.sqrt", "'sqrt' is a reserved word"),
    # the runtime's namespace: mrp_csv replaced mrp_csv.c, mrp and Mrp_runtime did not compile
    ("robot_name_mrp_csv.yaml", "name", "robot name 'mrp_csv': mrp and mrp_... (any case) "
     "are the generated runtime's names"),
    ("robot_name_mrp.yaml", "name", "robot name 'mrp': mrp and mrp_..."),
    ("robot_name_mrp_runtime.yaml", "name", "robot name 'Mrp_runtime'"),
    # expressions
    ("undefined_parameter.yaml", "platform.D[2]", "undefined parameter 'kk'"),
    ("nominal_uses_parameter.yaml", "parameters.k.nominal",
     "parameter names are not"),
    ("code_injection.yaml", "parameters.k.nominal", "not allowed in an expression"),
    ("python_tag.yaml", "parameters.k.nominal",
     "tag 'tag:yaml.org,2002:python/object/apply:os.system' is not allowed"),
    ("attribute_access.yaml", "legs[1].offset", "not allowed in an expression: 'L1.real'"),
    ("lambda.yaml", "base.A2[1]", "not allowed in an expression: '(lambda: LH)()'"),
    ("comprehension.yaml", "platform.B[1]", "not allowed in an expression: '[k for i in"),
    ("call_not_allowed.yaml", "platform.B[1]", "not allowed in an expression: 'abs(k)'"),
    ("math_error.yaml", "platform.D[2]", "cannot evaluate 'sqrt(-3)/2*k'"),
    ("division_by_zero.yaml", "parameters.k.nominal", "cannot evaluate '0.15/0'"),
    ("complex_power.yaml", "platform.D[2]", "cannot evaluate '(-k)**0.5'"),
    ("not_finite.yaml", "parameters.k.nominal", "is not finite"),
    # mechanism checks
    ("not_redundant.yaml", "legs", "not redundantly actuated: m = 3 actuators for dof = 3"),
    # size: more delta-subsets than this version builds in bounded time (MAX_SUBSETS)
    ("too_many_subsets.yaml", "legs", "12 legs with dof 6 give 924 6-subsets of legs"),
    ("home_theta_mismatch.yaml", "home.theta.theta2",
     "leg leg2 does not close at the home pose: |B - A| = 0.25 but offset + theta2 = 0.3"),
    ("home_theta_unknown.yaml", "home.theta.theta9", "no actuator named 'theta9'"),
    ("stroke_no_close.yaml", "legs[2].stroke",
     "leg leg2 does not close at the home pose: it needs theta2 = 0.25, outside the stroke"),
    ("stroke_reversed.yaml", "legs[4].stroke", "min 0.75 is not below max 0.02"),
    ("zero_length_leg.yaml", "legs[1]", "leg leg1 has zero length at the home pose"),
    ("dof_mismatch.yaml", "dof", "declared dof 2 but the closure Jacobian has rank 3"),
    ("uncontrolled_rotation.yaml", "dof", "the legs control only 2 of the 3 platform coordinates"),
    ("no_platform_point.yaml", "legs[3].platform", "no platform point named 'E'"),
    ("no_base_point.yaml", "legs[4].base", "no base point named 'A5'"),
    # format version and chains
    ("wrong_version.yaml", "mrpgen", "unsupported format version 2"),
    ("unsupported_chain.yaml", "legs[1]", "unsupported planar chain R-R-R"),
    ("unsupported_actuated_joint.yaml", "legs[1]", "R-P-R with joint 1 actuated"),
    ("unsupported_chain_spatial.yaml", "legs[1]", "unsupported spatial chain S-P-R"),
    ("spatial_joint_in_planar.yaml", "legs[1].joints[1]", "unknown planar joint type 'U'"),
    # lower mobility (robots/3rps4.yaml with one defect; docs/robot-format.md §5.1)
    ("lowmob_missing_axis.yaml", "legs[1]", "missing required field 'axis'"),
    ("lowmob_not_in_plane.yaml", "legs[1].axis", "its passive constraint (B - A) . n"),
    ("lowmob_dof_mismatch.yaml", "dof", "declared dof 4 but the mobility at the home pose is 3"),
    ("lowmob_uncontrolled.yaml", "dof", "the actuated legs control only 2 of the 3 degrees"),
    ("lowmob_passive_chain.yaml", "passive_legs[1].joints", "unsupported passive leg S-P"),
    ("lowmob_rod_length.yaml", "passive_legs[1].length", "rod has a fixed length"),
    ("lowmob_rod_axis.yaml", "passive_legs[1].axis", "not used by a passive S-S leg"),
    ("lowmob_dependent.yaml", "passive_legs", "the 4 passive constraint rows have rank 3"),
    ("lowmob_prs_axis.yaml", "legs[1].axis", "must be perpendicular to the slider direction"),
    ("lowmob_planar_passive.yaml", "passive_legs", "passive legs need a spatial robot"),
    # not a robot file at all
    ("empty.yaml", None, "empty file"),
    ("comments_only.yaml", None, "empty document"),
    ("yaml_syntax.yaml", None, "YAML syntax error"),
    ("two_documents.yaml", None, "expected a single document in the stream"),
    ("binary.yaml", None, "not a text file"),
    ("prose.yaml", "top level", "expected a mapping, got text 'This is not a robot"),
    ("recursive_alias.yaml", "home.pose[3]", "recursive alias"),
]


def _error(path: Path) -> RobotFileError:
    with pytest.raises(RobotFileError) as info:
        load(path)
    return info.value


@pytest.mark.parametrize(("filename", "place", "fragment"), CASES, ids=[c[0] for c in CASES])
def test_bad_robot(filename: str, place: str | None, fragment: str) -> None:
    path = BAD / filename
    message = str(_error(path))
    assert "\n" not in message and "\r" not in message, message
    assert message.startswith(str(path)), message
    if place is not None:
        assert f": {place}: " in message, message
    assert fragment in message, message


def test_every_bad_file_is_in_the_table() -> None:
    listed = {c[0] for c in CASES}
    assert listed == {p.name for p in BAD.iterdir()}
    assert len(listed) >= 18


def test_syntax_error_names_the_line() -> None:
    err = _error(BAD / "yaml_syntax.yaml")
    assert err.line == 10
    assert str(err).startswith(f"{BAD / 'yaml_syntax.yaml'}:10: ")


def test_missing_file() -> None:
    path = BAD / "does_not_exist.yaml"
    message = str(_error(path))
    assert message.startswith(str(path)) and "cannot read file" in message


@pytest.mark.parametrize("filename", ["code_injection.yaml", "python_tag.yaml"])
def test_payload_in_file_is_never_run(filename: str) -> None:
    assert "touch /tmp/mrpgen_pwned" in (BAD / filename).read_text()
    MARKER.unlink(missing_ok=True)
    _error(BAD / filename)
    assert not MARKER.exists()


PAYLOADS = [
    "__import__('os').system('touch {m}')",
    "eval(\"__import__('os').system('touch {m}')\")",
    "exec(\"open('{m}', 'w').close()\")",
    "open('{m}', 'w').close()",
    "[c for c in ().__class__.__base__.__subclasses__()]",
    "(lambda: __import__('os').system('touch {m}'))()",
    "sqrt(__import__('os').system('touch {m}'))",
]
PLACES = [
    ("k:  {nominal: 0.15,", 'k:  {{nominal: "{p}",', "parameters.k.nominal"),
    ("B: [k, 0]", 'B: ["{p}", 0]', "platform.B[1]"),
    ("offset: L1,", 'offset: "{p}",', "legs[1].offset"),
    ("pose: [0.2, 0.2, 0.0]", 'pose: [0.2, "{p}", 0.0]', "home.pose[2]"),
]


@pytest.mark.parametrize("payload", PAYLOADS)
@pytest.mark.parametrize(("old", "new", "place"), PLACES, ids=[p[2] for p in PLACES])
def test_code_is_never_run(tmp_path: Path, payload: str, old: str, new: str, place: str) -> None:
    marker = tmp_path / "pwned"
    text = (ROBOTS / "4rpr.yaml").read_text()
    assert text.count(old) == 1
    code = payload.format(m=marker).replace('"', '\\"')
    path = tmp_path / "robot.yaml"
    path.write_text(text.replace(old, new.format(p=code)))
    message = str(_error(path))
    assert f": {place}: not allowed in an expression" in message, message
    assert sorted(os.listdir(tmp_path)) == ["robot.yaml"]
    if "{m}" in payload:  # positive control: run by Python, the payload does create the marker
        eval(payload.format(m=marker), {"sqrt": abs})
        assert marker.exists()


def test_alias_bomb_is_rejected_quickly(tmp_path: Path) -> None:
    lines = ["a0: &a0 [x, x, x, x, x, x, x, x, x]"]
    lines += [f"a{i}: &a{i} [{', '.join([f'*a{i - 1}'] * 9)}]" for i in range(1, 10)]
    path = tmp_path / "bomb.yaml"
    path.write_text("\n".join(lines) + "\n" + (ROBOTS / "4rpr.yaml").read_text())
    assert "values after expanding aliases" in str(_error(path))


def test_deep_nesting_is_rejected(tmp_path: Path) -> None:
    path = tmp_path / "deep.yaml"
    path.write_text("a: " + "[" * 5000 + "]" * 5000 + "\n")
    message = str(_error(path))
    assert "nested too deeply" in message and "\n" not in message


@pytest.mark.parametrize("robot", sorted(ROBOTS.glob("*.yaml")), ids=lambda p: p.name)
def test_example_robots_load(robot: Path) -> None:
    desc = load(robot)
    assert desc.path == str(robot)
    assert desc.m > desc.dof
    assert len(desc.home_pose) == len(desc.pose_names)


def test_example_robots_exist() -> None:
    assert {"4rpr.yaml", "hexapod7.yaml"} <= {p.name for p in ROBOTS.glob("*.yaml")}


def test_4rpr_contents() -> None:
    robot = load(ROBOTS / "4rpr.yaml")
    assert (robot.name, robot.space, robot.dof, robot.m, robot.rho) == ("fourrpr", "planar", 3,
                                                                         4, 1)
    assert robot.parameter_names == ("L1", "L4", "LH", "LV", "k")
    assert robot.actuator_names == ("theta1", "theta2", "theta3", "theta4")
    assert [leg.platform for leg in robot.legs] == ["C", "B", "D", "C"]
    assert robot.platform_point("D") == pytest.approx([0.075, 0.15 * 3**0.5 / 2])
    assert robot.home_pose == (0.2, 0.2, 0.0)
