"""The model hash is a true fingerprint: it covers the description's content, the mrpgen version,
the templates and the runtime; the C library carries it; every stale package or library is
refused with a one-line message that says to rebuild."""

from __future__ import annotations

import importlib
import os
import shutil
import subprocess
import sys

import pytest
from conftest import ROOT

from mrpgen.codegen.build import build
from mrpgen.codegen.fingerprint import model_hash
from mrpgen.description import load
from mrpgen.package import load_package

ROBOT = ROOT / "robots" / "4rpr.yaml"
CHECK = ("import sys; from mrpgen.description import load; "
         "from mrpgen.package import load_generated; import mrpgen; print(mrpgen.__file__); "
         "load_generated(load(sys.argv[1]), sys.argv[2]); print('accepted')")


def _checkout(tmp_path):
    """A copy of the package and its templates (what an installed mrpgen is made of)."""
    root = tmp_path / "checkout"
    shutil.copytree(ROOT / "mrpgen", root / "mrpgen",
                    ignore=shutil.ignore_patterns("__pycache__"))
    shutil.copytree(ROOT / "templates", root / "templates")
    return root


def _accepts(root, folder) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-c", CHECK, str(ROBOT), str(folder)],
                          capture_output=True, text=True, timeout=120,
                          env={**os.environ, "PYTHONPATH": str(root)}, cwd=root)


@pytest.mark.parametrize("edit", ["templates/c/robot.c.j2", "mrpgen/runtime/c/mrp_runtime.c",
                                  "mrpgen/__init__.py"])
def test_one_changed_byte_makes_the_package_stale(edit, tmp_path):
    root = _checkout(tmp_path)
    same = _accepts(root, ROOT / "generated" / "fourrpr")
    assert same.returncode == 0 and "accepted" in same.stdout, same.stderr
    assert same.stdout.startswith(str(root)), same.stdout  # the copy is what runs
    path = root / edit
    text = path.read_text()
    if edit.endswith("__init__.py"):
        text = text.replace('__version__ = "', '__version__ = "9')
    else:
        text = text.replace("*/", "* /", 1).replace("* /", "*/", 1) + "\n"  # one byte more
    path.write_text(text)
    stale = _accepts(root, ROOT / "generated" / "fourrpr")
    assert stale.returncode != 0 and "is stale" in stale.stderr and "rebuild" in stale.stderr


def test_fingerprint_covers_content_not_file_name(tmp_path):
    copy = tmp_path / "other name.yaml"
    copy.write_bytes(ROBOT.read_bytes())
    assert model_hash(load(copy)) == model_hash(load(ROBOT))
    copy.write_bytes(ROBOT.read_bytes() + b"# a comment\n")
    assert model_hash(load(copy)) != model_hash(load(ROBOT))


@pytest.mark.skipif(shutil.which("gcc") is None, reason="needs gcc")
def test_c_library_carries_the_fingerprint(tmp_path, monkeypatch):
    monkeypatch.setenv("MRPGEN_CACHE", str(tmp_path / "cache"))
    out = tmp_path / "pkg"
    build(ROBOT, out)
    pkg = load_package(out)
    lib = pkg.c_library()
    assert lib._lib.fourrpr_fingerprint().decode() == pkg.MODEL_HASH == model_hash(load(ROBOT))
    # a package whose Python and C disagree (a stale cached library) is refused on load
    init = out / "__init__.py"
    init.write_text(init.read_text().replace(pkg.MODEL_HASH, "0123456789abcdef"))
    stale = load_package(out)
    binding = importlib.import_module(stale.__name__ + ".cbinding")
    with pytest.raises(RuntimeError, match="stale library, rebuild"):
        binding.CLibrary(lib.path)
