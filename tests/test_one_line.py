"""``errors.one_line``: the one helper that puts an error message on one line (the CLI's
``mrpgen: error:`` and identify's design-file ``passive`` messages)."""

from __future__ import annotations

import json

import pytest
from fuzz.runner import ROOT

from mrpgen import cli, description
from mrpgen import identify as ident
from mrpgen.data import SchemeError, scheme_of
from mrpgen.errors import MrpgenError, one_line
from mrpgen.package import load_package


def test_one_line_joins_lines_and_strips():
    assert one_line("a\nb\n") == "a b"
    assert one_line(ValueError("  x\n y ")) == "x  y"  # inner spacing kept as given
    assert not hasattr(cli, "_one_line") and not hasattr(ident, "_one_line")


@pytest.mark.parametrize("name", ["theta9", "a  b", "\x01" * 200])
def test_design_passive_message_quotes_the_name_as_the_csv_reader(tmp_path, name):
    """The design file's ``points[0].passive`` problem is the CSV reader's text for the same
    name (quoted and escaped by data._quote), on one line."""
    robot = description.load(ROOT / "robots" / "4rpr.yaml")
    pkg = load_package(ROOT / "generated" / "fourrpr")
    path = tmp_path / "design.json"
    path.write_text(json.dumps({"points": [{"scheme": 0, "passive": name,
                                            "locked": {"theta1": 0.3, "theta2": 0.3}}]}))
    with pytest.raises(SchemeError) as csv:
        scheme_of(robot, ["theta1", "theta2"], "theta3", name)
    with pytest.raises(MrpgenError) as design:
        ident.read_design(robot, pkg, path)
    assert str(design.value) == f"{path}: points[0].passive: {csv.value.problem}"
    assert "\n" not in str(design.value)
