"""Bad chain legs get one clear line (file, place, problem), never a traceback; a seeded,
bounded fuzz of chain-leg mutations finds nothing but one-line errors or valid robots."""

from __future__ import annotations

import copy
import time
from pathlib import Path

import numpy as np
import pytest
import yaml
from chains.convert import as_chains
from conftest import ROOT

from mrpgen import description as D
from mrpgen.errors import RobotFileError


@pytest.fixture(scope="module")
def base_doc(tmp_path_factory) -> dict:
    tmp = tmp_path_factory.mktemp("chainbad")
    path = as_chains(ROOT / "robots" / "4rpr.yaml", tmp / "c.yaml", "fourrprchain")
    return yaml.safe_load(path.read_text())


def _load(doc: dict, tmp_path: Path):
    path = tmp_path / "robot.yaml"
    path.write_text(yaml.safe_dump(doc, sort_keys=False))
    return D.load(path)


def _leg(doc, i):
    return doc["legs"][i]


CASES = [
    # (mutation, place, fragment)
    (lambda d: _leg(d, 0)["chain"][1].pop("axis"), "legs[1].chain[2]",
     "missing required field 'axis'"),
    (lambda d: _leg(d, 0)["chain"][0].update(axis=[0, 1]), "legs[1].chain[1].axis",
     "a planar revolute turns about the z axis"),
    (lambda d: _leg(d, 1)["chain"][0].update(type="U"), "legs[2].chain[1].type",
     "expected R (revolute) or P (prismatic)"),
    (lambda d: _leg(d, 1)["chain"][0].update(actuated=True), "legs[2].chain[2].actuated",
     "already has an actuated joint"),
    (lambda d: _leg(d, 2)["chain"][1].update(actuated="yes"), "legs[3].chain[2].actuated",
     "expected true or false"),
    (lambda d: _leg(d, 0)["chain"][0].update(name="q2"), "legs[1].chain[2].name",
     "duplicate joint name 'q2'"),
    (lambda d: _leg(d, 0)["chain"][0].update(name="bad name"), "legs[1].chain[1].name",
     "is not an identifier"),
    (lambda d: _leg(d, 0)["chain"][0].update(colour="red"), "legs[1].chain[1].colour",
     "unknown key 'colour'"),
    (lambda d: _leg(d, 0)["chain"][1].update(origin=[0, 0, 0]), "legs[1].chain[2].origin",
     "expected a list of 2 values, got 3 values"),
    (lambda d: _leg(d, 0)["chain"][1].update(axis=[0, 0]), "legs[1].chain[2].axis",
     "is the zero vector"),
    (lambda d: _leg(d, 0)["chain"][1].update(origin=["__import__('os')", 0]),
     "legs[1].chain[2].origin[1]", ""),
    (lambda d: _leg(d, 0).update(chain=[]), "legs[1].chain", "expected a non-empty list"),
    (lambda d: _leg(d, 0).update(chain=[{"type": "R"}] * 13), "legs[1].chain",
     "at most 12 per chain"),
    (lambda d: _leg(d, 0).update(closure="line"), "legs[1].closure",
     "expected 'point' or 'frame'"),
    (lambda d: _leg(d, 0).update(tip_rotation=[0.1]), "legs[1].tip_rotation",
     "only a frame closure has an end frame"),
    (lambda d: _leg(d, 3)["chain"][1].pop("actuated"), "legs[4].actuator",
     "has no actuated joint"),
    (lambda d: _leg(d, 3).pop("offset"), "legs[4]", "missing required field 'offset'"),
    (lambda d: d["legs"].append({"name": "leg5", "base": "A1", "platform": "C",
                                 "joints": ["R", "P", "R"], "actuated": 2,
                                 "actuator": "theta5", "offset": 0}),
     "legs[5]", "every leg of a robot with chain legs is a chain leg"),
    (lambda d: _leg(d, 1)["chain"][1].update(origin=[0, 1]), "legs[2]",  # 1 m off: too far
     "does not close at the home pose"),
    (lambda d: _leg(d, 1).update(stroke=[0.5, 0.75]), "legs[2].stroke",
     "outside the stroke"),
    (lambda d: d.update(dof=2), "dof", "declared dof 2 but the mobility"),
    (lambda d: d["legs"].pop(), "legs", "not redundantly actuated"),
    (lambda d: d.update(passive_legs=[{"name": "p", "base": "A1", "platform": "C",
                                       "joints": ["S", "S"], "length": 1}]),
     "passive_legs", "lists its passive chains among its legs"),
    # leg a joint b_q1 and leg a_b joint q1: one coordinate a_b_q1 (was "architectural
    # singularity ... identically zero" at build)
    (lambda d: (_leg(d, 0).update(name="a"), _leg(d, 0)["chain"][0].update(name="b_q1"),
                _leg(d, 1).update(name="a_b")), "legs[2].chain[1].name",
     "configuration coordinate 'a_b_q1' (leg and joint name) is also that of joint 'b_q1' "
     "of leg 'a'"),
]


@pytest.mark.parametrize("case", range(len(CASES)))
def test_bad_chain_leg(case, base_doc, tmp_path):
    mutate, place, fragment = CASES[case]
    doc = copy.deepcopy(base_doc)
    mutate(doc)
    with pytest.raises(RobotFileError) as err:
        _load(doc, tmp_path)
    text = str(err.value)
    assert "\n" not in text and str(tmp_path / "robot.yaml") in text
    assert f": {place}: " in text, text
    assert fragment in text, text


def test_a_passive_chain_and_a_frame_closure_load(base_doc, tmp_path):
    """A fifth, passive chain (no actuator) and frame closures are valid descriptions."""
    doc = copy.deepcopy(base_doc)
    doc["dof"] = 2  # a passive rod (one revolute, |A3 B| long) constrains the 4RPR to 2 DOF
    doc["legs"].append({"name": "rod", "base": "A3", "platform": "B",
                        "chain": [{"type": "R", "home": -2}],
                        "tip": [float(np.hypot(0.15, 0.3)), 0]})
    robot = _load(doc, tmp_path)
    assert robot.m == 4 and len(robot.chains) == 5 and robot.npassive == 10
    assert robot.pose_names[-1] == "rod_q1"
    assert abs(robot.home_pose[-1] - np.arctan2(-0.3, -0.15)) < 1e-12
    doc = copy.deepcopy(base_doc)
    for leg in doc["legs"]:  # R-P-R with the distal revolute explicit: frame closure
        leg["chain"].append({"type": "R"})
        leg["closure"] = "frame"
    robot = _load(doc, tmp_path)
    assert robot.dof == 3 and robot.npassive == 12
    assert np.allclose(robot.home_theta, D.load(ROOT / "robots" / "4rpr.yaml").home_theta)


def _mutations(doc: dict, rng: np.random.Generator) -> dict:
    """One random structural or value change of a chain-leg document."""
    doc = copy.deepcopy(doc)
    leg = doc["legs"][int(rng.integers(len(doc["legs"])))]
    joint = leg["chain"][int(rng.integers(len(leg["chain"])))]
    junk = [None, True, -1, 0, 1e308, float("nan"), "x", "1/0", "sqrt(-1)", [], {}, [1],
            [1, 2, 3], "LH*1e308", "k" * 80, "a\nb", 10**30]
    choice = int(rng.integers(9))
    value = junk[int(rng.integers(len(junk)))]
    if choice == 0:
        joint["type"] = value
    elif choice == 1:
        joint["axis"] = value
    elif choice == 2:
        joint["origin"] = value
    elif choice == 3:
        joint["home"] = value
    elif choice == 4:
        leg["tip"] = value
    elif choice == 5:
        leg["closure"] = value
    elif choice == 6:
        joint["rotation"] = value
    elif choice == 7:
        leg["chain"] = value
    else:
        leg["chain"].insert(int(rng.integers(len(leg["chain"]) + 1)),
                            {"type": ["R", "P"][int(rng.integers(2))],
                             "axis": [float(v) for v in rng.normal(size=2)],
                             "origin": [float(v) for v in rng.normal(size=2) * 0.1]})
        if leg["chain"][0].get("type") == "R":
            leg["chain"][0].pop("axis", None)
    return doc


def test_fuzz_chain_legs(base_doc, tmp_path):
    """200 seeded mutations: each loads or fails with one line naming the file; bounded time."""
    rng = np.random.default_rng(20261215)
    t0 = time.perf_counter()
    for _ in range(200):
        doc = _mutations(base_doc, rng)
        try:
            text = yaml.safe_dump(doc, sort_keys=False)
        except yaml.YAMLError:
            continue
        path = tmp_path / "fuzz.yaml"
        path.write_text(text)
        start = time.perf_counter()
        try:
            D.load(path)
        except RobotFileError as err:
            assert "\n" not in str(err) and str(path) in str(err)
        assert time.perf_counter() - start < 5.0
    assert time.perf_counter() - t0 < 120.0


def test_fuzz_chain_names(base_doc, tmp_path):
    """40 seeded renames: leg s, joint t_u and leg s_t, joint u (one coordinate ``s_t_u``)
    or names built of each other's parts at random. Each loads with distinct configuration
    coordinates (``<leg>_<joint>``) or fails with one line naming the file, the clash as such
    (it built one coordinate for two joints, then failed as an "architectural singularity")."""
    rng = np.random.default_rng(20261225)
    parts = ["a", "b", "leg1", "q1", "q2", "r"]
    loaded = refused = clashes = 0
    for _ in range(40):
        doc = copy.deepcopy(base_doc)
        i, j = (int(v) for v in rng.choice(len(doc["legs"]), 2, replace=False))
        s_, t, u = (parts[int(v)] for v in rng.integers(len(parts), size=3))
        a, b = doc["legs"][i], doc["legs"][j]
        if rng.random() < 0.7:  # the recipe of a clash
            a["name"], b["name"] = s_, f"{s_}_{t}"
            a["chain"][int(rng.integers(len(a["chain"])))]["name"] = f"{t}_{u}"
            b["chain"][int(rng.integers(len(b["chain"])))]["name"] = u
        else:
            a["name"], b["chain"][0]["name"] = f"{s_}_{t}", f"{t}_{u}"
        names = [leg["name"] for leg in doc["legs"]]
        joint_names = [[j.get("name", f"q{i + 1}") for i, j in enumerate(leg["chain"])]
                       for leg in doc["legs"]]
        coords = [f"{n}_{j}" for n, js in zip(names, joint_names) for j in js]
        clash = (len(set(names)) == len(names) and len(set(coords)) < len(coords)
                 and all(len(set(js)) == len(js) for js in joint_names))
        clashes += clash
        try:
            robot = _load(doc, tmp_path)
        except RobotFileError as err:
            assert "\n" not in str(err) and str(tmp_path / "robot.yaml") in str(err)
            assert not clash or "configuration coordinate" in str(err), (coords, str(err))
            refused += 1
            continue
        loaded += 1
        assert not clash and len(set(robot.pose_names)) == len(robot.pose_names), coords
    assert loaded and refused and clashes >= 10
