"""Fuzz suite: hostile URDF trees under the 4RPR's sidecar (robots/4rpr.urdf, 4rpr.loops.yml).

Chains of fixed joints spliced into the tree (up to the 1 MB file limit), degenerate joint axes
and ``<mimic>`` tags. Each file goes through ``mrpgen schemes`` (the sidecar names the URDF with
``urdf:``) in a subprocess, judged by tests/fuzz/runner.py: it loads or gives one line naming
the URDF or the sidecar (exit 2), never a traceback, a crash or a hang. Found: a chain of ~500
fixed joints overflowed Python's recursion (internal error), one of ~3500 Pinocchio's C stack
(a segfault); a zero, underflowing or overflowing ``<axis>`` was an internal error; a
``<mimic>`` joint was read as an independent joint, though refused by the docs.

Deterministic: MRPGEN_FUZZ_SEED (default 0), MRPGEN_FUZZ_URDF_CASES (default 6 random files).
"""

from __future__ import annotations

import os
import random
from pathlib import Path

import numpy as np
import pytest
from fuzz.runner import ROOT, mrpgen_argv, run

from mrpgen import expr as ex
from mrpgen.description import load

SEED = int(os.environ.get("MRPGEN_FUZZ_SEED", "0"))
CASES = int(os.environ.get("MRPGEN_FUZZ_URDF_CASES", "6"))
URDF = (ROOT / "robots" / "4rpr.urdf").read_text()
LOOPS = "urdf: robot.urdf\n" + (ROOT / "robots" / "4rpr.loops.yml").read_text()
#: (parent link, text of the joint whose parent it is) of the places a chain is spliced in:
#: above the platform point B, above leg 2's base revolute, inside leg 1 (arm -> slider)
SITES = {"platform": ('<joint name="B_fix" type="fixed">\n    <parent link="platform"/>',
                      "platform"),
         "base": ('<joint name="A2" type="revolute">\n    <parent link="base"/>', "base"),
         "leg1": ('<joint name="leg1_P" type="prismatic">\n    <parent link="leg1_arm"/>',
                  "leg1_arm")}
#: the text of each joint's <axis> (leg 2's base revolute and its prismatic joint)
AXES = {"A2": ('<origin xyz="0.5 0 0" rpy="0 0 0"/>\n    <axis xyz="0 0 1"/>',
               '<origin xyz="0.5 0 0" rpy="0 0 0"/>\n    <axis xyz="{}"/>'),
        "leg2_P": ('<child link="leg2_slider"/>\n    <origin xyz="0 0 0" rpy="0 0 0"/>\n'
                   '    <axis xyz="1 0 0"/>',
                   '<child link="leg2_slider"/>\n    <origin xyz="0 0 0" rpy="0 0 0"/>\n'
                   '    <axis xyz="{}"/>')}
TIMEOUT = 60


def chain(text: str, site: str, n: int, step: float = 0.0) -> str:
    """``text`` with n fixed joints (each ``step`` along x) between the site's parent link and
    its joint, and one that steps back (so the geometry is unchanged)."""
    old, parent = SITES[site]
    assert text.count(old) == 1, old
    links, prev = [], parent
    for i in range(n):
        links.append(f'<link name="f{site}{i}"/><joint name="j{site}{i}" type="fixed">'
                     f'<parent link="{prev}"/><child link="f{site}{i}"/>'
                     f'<origin xyz="{step} 0 0"/></joint>')
        prev = f"f{site}{i}"
    if n and step:
        links.append(f'<link name="f{site}back"/><joint name="j{site}back" type="fixed">'
                     f'<parent link="{prev}"/><child link="f{site}back"/>'
                     f'<origin xyz="{-n * step!r} 0 0"/></joint>')
        prev = f"f{site}back"
    return text.replace(old, "\n".join(links) + "\n" + old.replace(f'"{parent}"', f'"{prev}"'))


def axis(text: str, joint: str, value: str) -> str:
    old, new = AXES[joint]
    assert text.count(old) == 1, old
    return text.replace(old, new.format(value))


def mimic(text: str, joint: str, of: str = "A1") -> str:
    start = text.index(f'<joint name="{joint}"')
    end = text.index("</joint>", start)
    return text[:end] + f'<mimic joint="{of}" multiplier="1" offset="0"/>' + text[end:]


def check(folder: Path, text: str, needle: str | None, cache: Path):
    """``mrpgen schemes`` on the sidecar naming ``text`` as its URDF: a load, or (needle) the
    one-line refusal holding it."""
    folder.mkdir(parents=True, exist_ok=True)
    (folder / "robot.urdf").write_text(text)
    (folder / "robot.yaml").write_text(LOOPS)
    out = run(mrpgen_argv("schemes", "robot.yaml"), folder, cache, TIMEOUT)
    assert not out.problems, f"{out.problems} -- {out.describe()}"
    if needle is None:
        assert out.rc == 0 and "12 actuation schemes" in out.stdout, out.describe()
    else:
        assert out.rc == 2 and needle in out.stderr, out.describe()
        assert out.stderr.startswith(("mrpgen: error: robot.urdf", "mrpgen: error: robot.yaml")
                                     ), out.describe()
    return out


ELEMENTS = "<joint> elements: mrpgen reads at most 1000 (fixed joints included)"
NO_AXIS = "its <axis> has no direction"
MIMIC = "a <mimic> joint"
REGRESSION = [
    pytest.param(chain(URDF, "platform", 900), None, id="fixed-chain-900-loads"),  # recursion
    pytest.param(chain(URDF, "base", 980), None, id="fixed-chain-980-above-a-leg-loads"),
    pytest.param(chain(URDF, "platform", 989), ELEMENTS, id="fixed-chain-1001-refused"),
    pytest.param(chain(URDF, "leg1", 4500), ELEMENTS, id="fixed-chain-4500"),  # segfault
    pytest.param(chain(URDF, "platform", 5400), ELEMENTS, id="fixed-chain-5400"),  # segfault
    pytest.param(axis(URDF, "A2", "0 0 0"), NO_AXIS, id="revolute-axis-zero"),
    pytest.param(axis(URDF, "A2", "0 0 1e308"), NO_AXIS, id="revolute-axis-1e308"),
    pytest.param(axis(URDF, "A2", "0 0 1e-320"), NO_AXIS, id="revolute-axis-subnormal"),
    pytest.param(axis(URDF, "leg2_P", "0 0 0"), NO_AXIS, id="prismatic-axis-zero"),
    pytest.param(axis(URDF, "leg2_P", "2 0 0"), None, id="prismatic-axis-length-2-loads"),
    pytest.param(mimic(URDF, "leg4_P"), MIMIC, id="mimic-actuated-joint"),  # was read
    pytest.param(mimic(URDF, "leg1_C"), MIMIC, id="mimic-passive-joint"),
]


@pytest.mark.parametrize(("text", "needle"), REGRESSION)
def test_urdf_regression(text, needle, tmp_path):
    check(tmp_path / "case", text, needle, tmp_path / "cache")


def test_deep_fixed_chain_keeps_the_geometry():
    """900 fixed joints of 1 mm each above B and one stepping back: the same robot (the
    iterative placement composes them as the recursive one did for a short chain)."""
    import tempfile

    plain = load(ROOT / "robots" / "4rpr.urdf", ROOT / "robots" / "4rpr.loops.yml")
    with tempfile.TemporaryDirectory() as d:
        path = Path(d) / "deep.urdf"
        path.write_text(chain(URDF, "platform", 900, 0.001))
        deep = load(path, ROOT / "robots" / "4rpr.loops.yml")
    env = {p.name: p.nominal for p in plain.parameters}

    def points(robot):
        pts = {**robot.base_points, **robot.platform_points}
        return {n: [ex.evaluate(e, env) for e in v] for n, v in pts.items()}

    a, b = points(plain), points(deep)
    assert a.keys() == b.keys()
    for name in a:
        assert np.allclose(a[name], b[name], rtol=0, atol=1e-12), (name, a[name], b[name])
    assert [leg.kind for leg in deep.legs] == [leg.kind for leg in plain.legs]


def random_cases(n: int, seed: int) -> list:
    rng = random.Random(seed)
    out = []
    for i in range(n):
        text, edits = URDF, []
        for _ in range(rng.choice([1, 2])):
            what = rng.choice(["chain", "chain", "axis", "mimic"])
            if what == "chain":
                site = rng.choice(sorted(SITES))
                if f"j{site}0" in text:
                    continue
                k = rng.choice([1, 50, 400, 700, 1001, 2500, 4000])
                text = chain(text, site, k, rng.choice([0.0, 0.001]))
                edits.append(f"chain {k} at {site}")
            elif what == "axis":
                joint = rng.choice(sorted(AXES))
                if AXES[joint][0] not in text:
                    continue
                value = rng.choice(["0 0 0", "0 0 1e308", "0 0 1e-320", "0 0 -1", "1 1 1",
                                    "0 0 2", "nan 0 0", "0 0 1e-8", "1e-200 0 1e-200"])
                text = axis(text, joint, value)
                edits.append(f"axis {joint} {value}")
            else:
                joint = rng.choice(["leg1_C", "leg2_P", "leg3_P", "A4"])
                text = mimic(text, joint, rng.choice(["A1", "leg1_P", "A4"]))
                edits.append(f"mimic {joint}")
        out.append(pytest.param(text, id=f"random-{i:02d}-" + "-".join(
            e.replace(" ", "_") for e in edits)))
    return out


@pytest.mark.parametrize("text", random_cases(CASES, SEED))
def test_urdf_random(text, tmp_path):
    """Loads, or one line naming the URDF or the sidecar."""
    folder = tmp_path / "case"
    folder.mkdir()
    (folder / "robot.urdf").write_text(text)
    (folder / "robot.yaml").write_text(LOOPS)
    out = run(mrpgen_argv("schemes", "robot.yaml"), folder, tmp_path / "cache", TIMEOUT)
    assert not out.problems, f"{out.problems} -- {out.describe()}"
    assert out.rc in (0, 2), out.describe()
    if out.rc == 2:
        assert out.stderr.startswith(("mrpgen: error: robot.urdf", "mrpgen: error: robot.yaml")
                                     ), out.describe()


def test_chain_coordinate_clash_is_named(tmp_path):
    """``chains: true``: leg w's URDF joint leg1_P and leg w_leg1's joint P are both the
    coordinate w_leg1_P (it built one coordinate for two joints, then refused the robot as an
    "architectural singularity")."""
    from mrpgen.errors import RobotFileError

    (tmp_path / "u.urdf").write_text(URDF.replace('name="A2"', 'name="P"'))
    loops = (ROOT / "robots" / "4rpr.loops.yml").read_text()
    for old, new in (("  A2: {xyz", "  P: {xyz"), ("leg: leg1,", "leg: w,"),
                     ("leg: leg2,", "leg: w_leg1,")):
        assert loops.count(old) == 1, old
        loops = loops.replace(old, new)
    (tmp_path / "u.yml").write_text(loops + "chains: true\n")
    with pytest.raises(RobotFileError) as err:
        load(tmp_path / "u.urdf", tmp_path / "u.yml")
    assert ": actuators.leg2_P.leg: configuration coordinate 'w_leg1_P' (leg and URDF joint " \
        "name) is also that of joint 'leg1_P' of leg 'w'" in str(err.value), str(err.value)
