"""generated/ is reproduced byte for byte from robots/ (regenerate with `pytest --update`).

The serialised casadi Functions (``*.casadi``, optional extras of a package) are excluded
from the byte comparison and from the repository (.gitignore): their bytes depend on the
casadi version and they are large (MB for the spatial robots). They are checked instead by
tests/test_casadi_export.py (values against the generated code, bytes identical between two
builds with one casadi version)."""

from __future__ import annotations

import os
from pathlib import Path

import pytest
from conftest import ROBOT_FILES, ROOT

from mrpgen.codegen.build import generate

CASADI = ".casadi"  # serialised casadi Functions: see the module docstring


@pytest.mark.parametrize("robot_file", ROBOT_FILES, ids=lambda p: p.name)
def test_generated_files_are_reproduced(robot_file: Path, update: bool, monkeypatch):
    monkeypatch.chdir(ROOT)
    result = generate(os.path.relpath(robot_file, ROOT))
    folder = ROOT / "generated" / result.robot.name
    if update:
        folder.mkdir(parents=True, exist_ok=True)
        for name, text in result.files.items():
            if not name.endswith(CASADI):
                (folder / name).write_text(text)
    for name, text in result.files.items():
        if name.endswith(CASADI):
            continue
        target = folder / name
        assert target.exists(), f"{target} missing: run `pytest --update` or `mrpgen build`"
        assert target.read_text() == text, f"{target} differs from a fresh build"
    built = (".o", ".a", ".so", "_calibrate", CASADI)  # Makefile products, casadi extras
    extra = {p.name for p in folder.iterdir() if p.is_file() and not p.name.endswith(built)}
    extra -= set(result.files)
    assert not extra, f"unexpected files in {folder}: {extra}"


def test_generation_is_deterministic():
    a = generate(ROBOT_FILES[0]).files
    b = generate(ROBOT_FILES[0]).files
    assert a == b
