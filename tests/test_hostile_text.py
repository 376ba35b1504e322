"""User text never reaches generated code unescaped, and the output ignores the file's name.

A robot's title is free text that lands in C comments and Python docstrings of every generated
file. Hostile titles must leave the generated programs unchanged: the Python parses to the same
tree as with a plain title (string constants aside), the C preprocesses to the same tokens
(comments removed) and the compiled library exports exactly the functions of the header.
"""

from __future__ import annotations

import ast
import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest
import yaml

from mrpgen.codegen.build import generate
from mrpgen.errors import RobotFileError

ROOT = Path(__file__).resolve().parent.parent
ROBOT = ROOT / "robots" / "4rpr.yaml"
PLAIN = "Planar 4RPR RA-PKM (3 DOF, 4 prismatic actuators)"

HOSTILE_TITLES = [
    'x """; __import__("os").system("touch PWNED"); """',
    "x */ int mrpgen_injected_symbol; /* y",
    'x */ __asm__(".section .init_array"); /* y',
    "trailing backslash \\",
    'a \\""" b \\\\',
    "'''; import os; '''",
    "??/ trigraph ??= ??( ??'",
    "*/ /* // # %s %n {{ name }} {% if 1 %}",
    "Müller & Ruggiu: δ-subsets, ρ ≥ 1, θ̇ⁱ = 0",
    '"',
    "\\N{BULLET}\\x00\\u2028",
]
CONTROL_TITLES = ["two\nlines", "nul\x00byte", "tab\there", "line\u2028separator",
                  "bidi \u202e override", "bell\x07", "x\r"]


def _robot_text(title: str) -> str:
    doc = yaml.safe_load(ROBOT.read_text())
    doc["title"] = title
    return yaml.safe_dump(doc, allow_unicode=True, sort_keys=False)


def _write(folder: Path, title: str, filename: str = "robot.yaml") -> Path:
    folder.mkdir(parents=True, exist_ok=True)
    path = folder / filename
    path.write_text(_robot_text(title), encoding="utf-8")
    return path


def _normalised_ast(text: str) -> str:
    """The module's syntax tree with every string constant blanked (docstrings, the hash)."""
    tree = ast.parse(text)
    for node in ast.walk(tree):
        if isinstance(node, ast.Constant) and isinstance(node.value, str):
            node.value = ""
    return ast.dump(tree)


def _c_tokens(folder: Path, name: str) -> str:
    """The C file with its comments removed (gcc's preprocessor on already-preprocessed text)
    and the model hash (which covers the title: it is part of the description) blanked."""
    res = subprocess.run(["gcc", "-fpreprocessed", "-dD", "-E", "-P", str(folder / name)],
                         capture_output=True, text=True, check=True)
    return re.sub(r'"[0-9a-f]{16}"', '"<hash>"', res.stdout)


@pytest.fixture(scope="module")
def plain(tmp_path_factory):
    folder = tmp_path_factory.mktemp("plain")
    files = generate(_write(folder, PLAIN)).files
    for name, text in files.items():
        (folder / name).write_text(text)
    return folder, files


@pytest.mark.parametrize("title", HOSTILE_TITLES)
def test_hostile_title_changes_no_code(title, plain, tmp_path):
    plain_dir, plain_files = plain
    files = generate(_write(tmp_path / "robot", title)).files
    assert files.keys() == plain_files.keys()
    for name, text in files.items():
        (tmp_path / name).write_text(text)
        if name.endswith(".py"):
            assert _normalised_ast(text) == _normalised_ast(plain_files[name]), name
        elif name.endswith((".c", ".h")):
            assert _c_tokens(tmp_path, name) == _c_tokens(plain_dir, name), name
            assert text.isascii(), name
        else:
            assert text == plain_files[name], name
    # the title reads back unchanged from the module docstring
    doc = ast.get_docstring(ast.parse(files["__init__.py"]), clean=False)
    assert f"({title})" in doc


def _exported(lib: Path) -> set[str]:
    out = subprocess.run(["nm", "-D", "--defined-only", str(lib)], capture_output=True,
                         text=True, check=True).stdout
    return {line.split()[-1] for line in out.splitlines() if line.split()[1] in "TDBR"}


@pytest.mark.skipif(shutil.which("gcc") is None or shutil.which("nm") is None,
                    reason="needs gcc and nm")
@pytest.mark.parametrize("title", HOSTILE_TITLES[1:3])
def test_compiled_library_exports_only_the_header(title, tmp_path):
    files = generate(_write(tmp_path / "robot", title)).files
    for name, text in files.items():
        (tmp_path / name).write_text(text)
    lib = tmp_path / "lib.so"
    subprocess.run(["gcc", "-std=c99", "-Wall", "-Wextra", "-Werror", "-pedantic", "-O0",
                    "-fPIC", "-shared", str(tmp_path / "fourrpr.c"), "-o", str(lib), "-lm"],
                   check=True, capture_output=True)
    declared = set(re.findall(r"\b(fourrpr_\w+)\s*\(", files["fourrpr.h"]))
    exported = _exported(lib)
    assert exported == declared, exported ^ declared


@pytest.mark.parametrize("title", CONTROL_TITLES, ids=repr)
def test_control_characters_are_refused_at_load(title, tmp_path):
    with pytest.raises(RobotFileError) as info:
        generate(_write(tmp_path, title))
    message = str(info.value)
    assert "title" in message and "control character" in message
    assert "\n" not in message


def test_output_ignores_file_name_and_folder(tmp_path):
    text = _robot_text(PLAIN)
    a = tmp_path / "one" / "4rpr.yaml"
    b = tmp_path / 'two """ *' / 'a"""; __import__("os").system("touch PWNED_FN"); """.yaml'
    for p in (a, b):
        p.parent.mkdir()
        p.write_text(text)
    assert generate(a).files == generate(b).files


def test_hostile_file_name_builds_without_running_it(tmp_path):
    name = 'a"""; __import__("os").system("touch PWNED_FN"); """.yaml'
    (tmp_path / name).write_text(ROBOT.read_text())
    res = subprocess.run([sys.executable, "-m", "mrpgen.cli", "build", name, "-o", "out"],
                         cwd=tmp_path, capture_output=True, text=True, timeout=120)
    assert res.returncode == 0, res.stderr
    assert not list(tmp_path.rglob("PWNED*"))
    assert "PWNED" not in "".join(p.read_text() for p in (tmp_path / "out").iterdir())


def test_hostile_title_builds_and_imports_without_running_it(tmp_path):
    _write(tmp_path, HOSTILE_TITLES[0])
    res = subprocess.run([sys.executable, "-m", "mrpgen.cli", "build", "robot.yaml", "-o", "out"],
                         cwd=tmp_path, capture_output=True, text=True, timeout=120)
    assert res.returncode == 0, res.stderr
    assert not list(tmp_path.rglob("PWNED*"))
