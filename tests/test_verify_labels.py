"""verify names the scheme of a rate check by its index and label (it printed
`<built-in method index ...>`: the Python Scheme has no index field)."""

from __future__ import annotations

from conftest import ROOT

from mrpgen.description import load
from mrpgen.package import load_package
from mrpgen.verify import compare


def test_rate_checks_name_the_scheme():
    robot = load(ROOT / "robots" / "4rpr.yaml")
    rep = compare(robot, load_package(ROOT / "generated" / robot.name), 2, 0)
    where = [w for q, w in rep.worst["c"].items() if "rate" in q]
    assert where and all("built-in" not in w and "(lock theta" in w for w in where), where
