"""Every subcommand documents every option and prints JSON on --json."""

from __future__ import annotations

import argparse
import json

import pytest
from conftest import ROOT

from mrpgen import cli


def _subcommands():
    for a in cli.parser()._actions:
        if isinstance(a, argparse._SubParsersAction):
            return a.choices
    raise AssertionError("no subcommands")


@pytest.mark.parametrize("name", sorted(_subcommands()))
def test_every_option_has_help_and_json(name):
    sub = _subcommands()[name]
    missing = [a.option_strings or [a.dest] for a in sub._actions
               if not a.help and not isinstance(a, argparse._HelpAction)]
    assert not missing, f"{name}: options without help: {missing}"
    assert any("--json" in a.option_strings for a in sub._actions), f"{name}: no --json"


def test_build_and_verify_json(tmp_path, capsys):
    assert cli.main(["build", str(ROOT / "robots" / "4rpr.yaml"), "-o", str(tmp_path / "g"),
                     "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert (out["robot"], out["m"], out["dof"], out["schemes"]) == ("fourrpr", 4, 3, 12)
    assert cli.main(["verify", str(ROOT / "robots" / "4rpr.yaml"), "-g", str(tmp_path / "g"),
                     "--samples", "3", "--json"]) == 0
    rep = json.loads(capsys.readouterr().out)
    assert rep["ok"] and rep["errors"]["fk vs pinocchio fk"]["c"] < 1e-10


@pytest.mark.parametrize("name", sorted(_subcommands()))
def test_every_nonzero_default_is_stated_in_the_help(name):
    """An option whose default is a value other than off / 0 / None says which in its help
    (`--help` is what a user reads; the docs quote these defaults)."""
    sub = _subcommands()[name]
    silent = [a.option_strings for a in sub._actions
              if a.option_strings and not isinstance(a, argparse._HelpAction)
              and a.default not in (None, False, 0, 0.0) and "default" not in (a.help or "")]
    assert not silent, f"{name}: options whose help does not state the default: {silent}"


def test_an_unknown_option_is_named_with_its_subcommand(capsys):
    """`mrpgen verify ROBOT --bogus` points at `mrpgen verify --help`, where the options are
    (argparse's top-level parser alone said `mrpgen: unrecognized arguments`)."""
    with pytest.raises(SystemExit) as exc:
        cli.main(["verify", str(ROOT / "robots" / "4rpr.yaml"), "--bogus", "7"])
    assert exc.value.code == 2
    err = capsys.readouterr().err
    assert err == ("mrpgen: error: mrpgen verify: unrecognized arguments: --bogus 7 "
                   "(see mrpgen verify --help)\n")


def test_verify_json_of_a_stale_package_is_json(capsys):
    """`verify --json` on a package it cannot compare (stale here) still prints JSON: the
    failure, ok false, exit 1 (the text form prints the one-line reason, as before)."""
    assert cli.main(["verify", str(ROOT / "robots" / "4rpr.yaml"), "-g",
                     str(ROOT / "generated" / "hexapod7"), "--samples", "2", "--json"]) == 1
    rep = json.loads(capsys.readouterr().out)
    assert rep["ok"] is False and rep["robot"] == "fourrpr"
    assert "is stale" in rep["error"] and rep["failures"] == [rep["error"]]


def test_the_plan_study_documents_every_option_and_its_default():
    """bench/study_plan.py: --trials, --processes, --dx, --seed, --criterion, --cases and -o
    had no help at all (`--help` showed bare names)."""
    import importlib.util

    spec = importlib.util.spec_from_file_location("study_plan", ROOT / "bench" / "study_plan.py")
    study = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(study)
    ap = study.parser()
    opts = [a for a in ap._actions if not isinstance(a, argparse._HelpAction)]
    assert len(opts) >= 11
    assert not [a.option_strings for a in opts if not a.help]
    assert not [a.option_strings for a in opts if a.default not in (None, False)
                and "default" not in a.help]
