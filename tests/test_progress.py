"""The progress line of long runs, and Monte Carlo figures that do not depend on the workers."""

from __future__ import annotations

import io

from conftest import ROOT

from mrpgen.description import load
from mrpgen.experiments import fig4
from mrpgen.experiments.progress import progress


class _Tty(io.StringIO):
    def isatty(self):
        return True


def test_progress_draws_on_a_terminal_only():
    tty, pipe = _Tty(), io.StringIO()
    assert list(progress(range(4), 4, "trials", tty)) == [0, 1, 2, 3]
    assert list(progress(range(4), 4, "trials", pipe)) == [0, 1, 2, 3]
    assert pipe.getvalue() == ""
    lines = tty.getvalue().split("\r")
    assert lines[-1].startswith("trials  4/4  [" + "#" * 30 + "]") and tty.getvalue()[-1] == "\n"


def _fake_trial(job):
    """A stand-in for fig4._trial: a function of the job's encoder phases only."""
    phase = job[4]
    return {name: float(phase.sum() + k * phase[0]) for k, name in enumerate(fig4.STUDY_DESIGNS)}


def test_offset_study_same_figures_for_any_number_of_workers(monkeypatch):
    """The phases are drawn before the (forked) workers run, so 1 and 3 workers give the same
    figures. The trial itself (plant, calibration) is replaced by a function of the phases:
    the real one is covered by the fig4 tests."""
    monkeypatch.setattr(fig4, "_trial", _fake_trial)
    monkeypatch.setattr(fig4, "designs", lambda robot, pkg, kind: [])
    monkeypatch.setattr(fig4, "all_scheme_designs", lambda robot, pkg, dx: [])
    robot = load(ROOT / "robots" / "4rpr.yaml")
    folder = ROOT / "generated" / robot.name
    one = fig4.offset_study(robot, folder, 1e-4, trials=9, seed=7, processes=1)
    three = fig4.offset_study(robot, folder, 1e-4, trials=9, seed=7, processes=3)
    assert one == three
    other = fig4.offset_study(robot, folder, 1e-4, trials=9, seed=8, processes=3)
    assert other != one
