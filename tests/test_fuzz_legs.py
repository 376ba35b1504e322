"""Seeded, bounded fuzz of the crank / slider / point-platform fields of a robot file: every
mutation of robots/4rrr.yaml and robots/fivebar3.yaml either loads or gives one RobotFileError
line naming the file, never another exception, and never takes long."""

from __future__ import annotations

import random
import time
from pathlib import Path

import pytest

from mrpgen.description import load
from mrpgen.errors import RobotFileError

ROOT = Path(__file__).resolve().parents[1]
HOSTILE = ["nan", ".nan", "1e400", "-1e400", "0", "-0.3", "1e15", "1e-300", "k#1", "ｋ",
           "__import__('os')", "[1, 2]", "{a: 1}", "''", "a1 + ", "sqrt(-1)", "1/0",
           "0.5**(10**10)", "\"x\\ny\"", "true", "a1*" * 60 + "a1"]
#: (text to replace, where) per field kind: vectors, scalars, the home readings, the kind keys
SITES = {
    "4rrr.yaml": ["crank: [a1, 0]", "length: d2", "stroke: [1.4, 4.5]", "offset: o4",
                  "theta1: -0.21443805686287343", "joints: [R, R, R], actuated: 1, actuator: "
                  "theta3", "dof: 3"],
    "fivebar3.yaml": ["crank: [a3, 0]", "length: d1", "platform_type: point", "pose: [0.2, 0.22]",
                      "theta2: -2.732551597565303", "P: [0, 0]"],
}


def _mutations(text: str, sites: list[str], rng: random.Random, n: int):
    for _ in range(n):
        site = rng.choice(sites)
        key, _, _ = site.partition(":")
        value = rng.choice(HOSTILE)
        if rng.random() < 0.3:  # a vector of the wrong length or with a hostile entry
            value = rng.choice([f"[{value}]", f"[{value}, 0, 0]", f"[0, {value}]", "[]"])
        yield text.replace(site, f"{key}: {value}", 1)


@pytest.mark.parametrize("name", sorted(SITES))
def test_leg_fields_fuzz(name, tmp_path):
    rng = random.Random(20261215)
    text = (ROOT / "robots" / name).read_text()
    path = tmp_path / name
    loaded = refused = 0
    for site in SITES[name]:
        assert site in text, site  # the site still exists: the mutation takes effect
    for mutated in _mutations(text, SITES[name], rng, 120):
        assert mutated != text
        path.write_text(mutated)
        t0 = time.perf_counter()
        try:
            load(path)
            loaded += 1
        except RobotFileError as exc:
            msg = str(exc)
            assert "\n" not in msg and msg.startswith(str(path)), msg
            refused += 1
        assert time.perf_counter() - t0 < 5.0
    assert refused > 60 and loaded + refused == 120
