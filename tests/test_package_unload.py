"""A build into another folder of the same name leaves this process's other packages usable."""

from __future__ import annotations

from conftest import ROOT

from mrpgen.codegen.build import build
from mrpgen.package import load_package


def test_build_elsewhere_keeps_generated_package_importable(tmp_path):
    """Building robots/4rpr.yaml into tmp/fourrpr once unloaded generated/fourrpr's modules too
    (same folder name), and its c_library() then failed with ModuleNotFoundError."""
    pkg = load_package(ROOT / "generated" / "fourrpr")
    build(ROOT / "robots" / "4rpr.yaml", tmp_path / "fourrpr")
    lib = pkg.c_library()
    assert lib.indicators(pkg.HOME).shape == (len(pkg.SUBSETS),)
    other = load_package(tmp_path / "fourrpr")
    assert other is not pkg and other.MODEL_HASH == pkg.MODEL_HASH
