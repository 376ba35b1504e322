"""Fuzz suite: how hostile text in the input files is named back to the user (seeded, bounded).

In-process, no subprocess: each case reads one mutated input with the reader the CLI uses and
checks the one-line error (file, line, place, the text as the user wrote it):

- YAML mapping keys that YAML reads as another type (``NULL:``, ``true:``, ``~:``, ``1:``,
  ``on:``): the errors named them 'None', 'True', '1' (and ``true:`` / ``True:`` were one key);
- a seeded sample of such keys at every mapping of robots/4rpr.yaml and of the URDF loop file
  robots/4rpr.loops.yml (MRPGEN_FUZZ_SEED, MRPGEN_FUZZ_KEY_CASES, default 40).
"""

from __future__ import annotations

import os
import random
import re

import pytest
from conftest import ROOT

from mrpgen.description import load
from mrpgen.errors import MrpgenError

SEED = int(os.environ.get("MRPGEN_FUZZ_SEED", "0"))
KEY_CASES = int(os.environ.get("MRPGEN_FUZZ_KEY_CASES", "40"))
ROBOT = (ROOT / "robots" / "4rpr.yaml").read_text()
#: keys YAML 1.1 resolves to null, bool, int, float: each must come back as written
TYPED_KEYS = ["NULL", "null", "Null", "~", "true", "True", "TRUE", "false", "on", "Off", "yes",
              "No", "1", "-0", "0x1F", "0o17", "1_000", "1.5", ".inf", "-.INF", ".nan",
              "2001-12-14", "1e3", "+1", "!!int 7", "!!bool yes"]


def _error(path) -> str:
    with pytest.raises(MrpgenError) as exc:
        load(path)
    text = str(exc.value)
    assert "\n" not in text
    return text


@pytest.mark.parametrize("key, shown", [
    ("NULL", "NULL"), ("true", "true"), ("~", "~"), ("1", "1"), ("on", "on"), ("1.0", "1.0"),
    ("!!int 7", "7"),
])
def test_typed_top_level_key_is_named_as_written(tmp_path, key, shown):
    """``NULL: x`` at the top: 'unknown key 'NULL'' on its line (was 'None')."""
    path = tmp_path / "r.yaml"
    path.write_text(ROBOT.replace("title:", f"{key}:", 1))
    line = 1 + ROBOT[:ROBOT.index("title:")].count("\n")
    assert _error(path).startswith(f"{path}:{line}: {shown}: unknown key '{shown}' (allowed:")


def test_true_and_True_are_two_keys(tmp_path):
    """``true:`` and ``True:`` were one key, 'duplicate key 'True''; as written they are two
    (unknown) keys, the first named."""
    path = tmp_path / "r.yaml"
    path.write_text(ROBOT.replace("title:", "true: a\nTrue: b\ntitle:", 1))
    assert ": true: unknown key 'true'" in _error(path)


def test_a_key_with_a_foreign_tag_is_refused_on_its_line(tmp_path):
    path = tmp_path / "r.yaml"
    path.write_text(ROBOT.replace("title:", "!foo title:", 1))
    line = 1 + ROBOT[:ROBOT.index("title:")].count("\n")
    assert _error(path) == (f"{path}:{line}: top level: mapping key 'title': tag '!foo' is "
                            "not allowed (keys are plain names)")


def _mapping_lines(text: str) -> list[tuple[int, str]]:
    """(line index, indentation) of every block-mapping key line of ``text`` (not a list
    item's first line)."""
    out = []
    for i, ln in enumerate(text.splitlines()):
        m = re.match(r"^( *)([A-Za-z_][A-Za-z0-9_]*):(\s|$)", ln)
        if m:
            out.append((i, m.group(1)))
    return out


def random_key_cases(n: int, seed: int) -> list:
    rng = random.Random(seed)
    cases = []
    for i in range(n):
        source = rng.choice(["4rpr.yaml", "4rpr.loops.yml"])
        cases.append(pytest.param(source, rng.random(), rng.choice(TYPED_KEYS),
                                  id=f"key-{i:02d}-{source}"))
    return cases


@pytest.mark.parametrize("source, where, key", random_key_cases(KEY_CASES, SEED))
def test_random_typed_key(tmp_path, source, where, key):
    """A typed key added before a random key line of the robot file or the URDF loop file:
    refused with one line that names the file and the key as written, never as Python's
    None/True/False (or accepted, where the place takes any key)."""
    from mrpgen import urdf

    text = (ROOT / "robots" / source).read_text()
    places = _mapping_lines(text)
    i, indent = places[int(where * len(places))]
    lines = text.splitlines()
    lines.insert(i, f"{indent}{key}: 1")
    path = tmp_path / source
    path.write_text("\n".join(lines) + "\n")
    written = key.split(" ", 1)[-1] if key.startswith("!!") else key
    try:
        if source.endswith(".yaml"):
            load(path)
        else:
            (tmp_path / "4rpr.urdf").write_bytes((ROOT / "robots" / "4rpr.urdf").read_bytes())
            urdf.load(tmp_path / "4rpr.urdf", path)
    except MrpgenError as exc:
        msg = str(exc)
        assert "\n" not in msg
        assert f"{source}:" in msg, msg
        for py in {"None", "True", "False"} - {written}:
            assert f"'{py}'" not in msg and f": {py}:" not in msg, msg
        if "unknown key" in msg:
            assert f"'{written}'" in msg, msg
        return


#: number forms YAML 1.1 or Python read as another number than the digits say, silently:
#: (the text after ``nominal:`` of k, its value before the fix)
ODD_NUMBERS = [("1_5", 15), ("0.1_5", 0.15), ("0x10", 16), ("0b11", 3), ("1:30", 90),
               ("015", 13), ('"2*1_0"', 20), ('"0x10"', 16), ('"0o7"', 7), ('"0b1*k"', None)]


@pytest.mark.parametrize("text, was", ODD_NUMBERS, ids=[t for t, _ in ODD_NUMBERS])
def test_odd_number_forms_in_the_robot_file_are_refused(tmp_path, text, was):
    """``nominal: 1_5`` was k = 15, ``0x10`` 16, ``1:30`` 90 (sexagesimal), ``015`` 13
    (octal), ``"2*1_0"`` 20 (Python literals in an expression): refused on their line."""
    path = tmp_path / "r.yaml"
    path.write_text(ROBOT.replace("nominal: 0.15", f"nominal: {text}", 1))
    line = 1 + ROBOT[:ROBOT.index("nominal: 0.15")].count("\n")
    msg = _error(path)
    assert msg.startswith(f"{path}:{line}: parameters.k.nominal: number '"), msg
    assert "written in a form mrpgen does not read" in msg, msg


@pytest.mark.parametrize("text", ["0.15", "+.15", "1.5e-1", '"1.5e-1"', '"3/20"', "0.150",
                                  '"1E-1*1.5"'])
def test_plain_decimal_numbers_still_read(tmp_path, text):
    path = tmp_path / "r.yaml"
    path.write_text(ROBOT.replace("nominal: 0.15", f"nominal: {text}", 1))
    robot = load(path)
    assert robot.parameters[robot.parameter_names.index("k")].nominal == pytest.approx(0.15)
