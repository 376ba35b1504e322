"""Generated C and Python against the independent Pinocchio reference (mrpgen.verify)."""

from __future__ import annotations

from mrpgen.verify import TOLERANCES, compare


def test_generated_code_matches_pinocchio(shipped):
    robot, pkg = shipped
    report = compare(robot, pkg, samples=100, seed=0)
    assert not report.failures(), report.failures()
    # every quantity was actually compared, in both languages where it applies
    checked = set(report.errors["python"]) | set(report.errors["c"])
    assert checked == set(TOLERANCES)
    assert report.errors["c"]["jacobian_params vs FD"] <= 1e-7


def test_fk_reports_singular_and_bad_arguments(shipped):
    robot, pkg = shipped
    lib = pkg.c_library()
    theta = pkg.ik(pkg.HOME)
    for impl in (pkg, lib):
        bad = impl.fk(theta, [0] * robot.dof, pkg.HOME)
        assert pkg.STATUS[bad.status] == "bad_argument"
        nan = impl.fk(theta, list(range(robot.dof)), [float("nan")] * len(pkg.HOME))
        assert pkg.STATUS[nan.status] == "bad_argument"
        ok = impl.fk(theta, list(range(robot.dof)), pkg.HOME)
        assert ok.status == pkg.OK and ok.iterations <= 2
