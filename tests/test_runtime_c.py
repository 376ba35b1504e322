"""The hand-written C runtime on its own, through the closed-form toy model of
tests/runtime/toy_model.h: fold problems, every failure status, linear-algebra edge cases;
compiled strict (-Wall -Wextra -Werror -pedantic) and run under ASan/UBSan."""

from __future__ import annotations

import shutil
import subprocess

import pytest
from conftest import ROOT

RUNTIME = ROOT / "mrpgen" / "runtime" / "c"
TEST = ROOT / "tests" / "runtime" / "toy_test.c"
STRICT = ["-std=c99", "-Wall", "-Wextra", "-Werror", "-pedantic"]

pytestmark = pytest.mark.skipif(shutil.which("gcc") is None, reason="needs gcc")


@pytest.mark.parametrize("flags", [["-O2"], ["-O1", "-g", "-fsanitize=address,undefined",
                                             "-fno-sanitize-recover=all"]],
                         ids=["O2", "sanitizers"])
def test_runtime_checks_pass(flags, tmp_path):
    exe = tmp_path / "toy_test"
    subprocess.run(["gcc", *STRICT, *flags, f"-I{RUNTIME}", str(TEST), "-o", str(exe), "-lm"],
                   check=True, capture_output=True, text=True)
    res = subprocess.run([str(exe)], capture_output=True, text=True, timeout=60)
    assert res.returncode == 0, res.stdout + res.stderr
    assert res.stdout.strip().endswith(", 0 failed"), res.stdout
    assert int(res.stdout.split()[-4]) >= 100  # the checks did run


def test_runtime_refuses_fast_math(tmp_path):
    res = subprocess.run(["gcc", "-std=c99", "-ffast-math", f"-I{RUNTIME}", "-c", str(TEST),
                          "-o", str(tmp_path / "x.o")], capture_output=True, text=True)
    assert res.returncode != 0 and "#error" in res.stderr
