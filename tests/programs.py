"""Builds of the generated standalone calibration program (<robot>_calibrate), shared by the test
modules that run it: one strict and one sanitized (ASan + UBSan) build per test session."""

from __future__ import annotations

import atexit
import functools
import os
import shutil
import subprocess
import tempfile
from pathlib import Path

from conftest import ROOT
from test_c_library import SANITIZE, STRICT

CC = shutil.which("gcc") or shutil.which("cc")
#: sanitizer reports exit with these codes (not 1, a legitimate exit code of the program)
SANITIZER_EXIT = 86
SANITIZER_ENV = {
    **os.environ,
    "ASAN_OPTIONS": f"exitcode={SANITIZER_EXIT}:detect_leaks=1:abort_on_error=0",
    "UBSAN_OPTIONS": f"exitcode={SANITIZER_EXIT}:halt_on_error=1:print_stacktrace=1",
}
SANITIZER_MARKS = ("Sanitizer", "runtime error:")


@functools.cache
def _folder() -> Path:
    folder = Path(tempfile.mkdtemp(prefix="mrpgen-calibrate-"))
    atexit.register(shutil.rmtree, folder, True)
    return folder


@functools.cache
def build_program(robot: str = "fourrpr", sanitized: bool = False) -> Path:
    """Compile generated/<robot>/<robot>_calibrate.c with the strict flags (and sanitizers)."""
    folder = ROOT / "generated" / robot
    exe = _folder() / f"{robot}_calibrate{'_sanitized' if sanitized else ''}"
    flags = STRICT + (SANITIZE if sanitized else [])
    res = subprocess.run([CC, *flags, str(folder / f"{robot}_calibrate.c"),
                          str(folder / f"{robot}.c"), "-lm", "-o", str(exe)],
                         capture_output=True, text=True)
    assert res.returncode == 0, res.stderr
    return exe


def run_program(exe: Path, *args: str, timeout: float = 30) -> subprocess.CompletedProcess:
    """Run the program (stdout/stderr as text, undecodable bytes escaped) under the sanitizer
    options; a sanitizer report fails the caller's assertion via ``check_clean``."""
    return subprocess.run([str(exe), *args], capture_output=True, timeout=timeout,
                          env=SANITIZER_ENV, text=True, errors="backslashreplace")


def check_clean(res: subprocess.CompletedProcess, what: str) -> None:
    """No sanitizer report, no signal, and an exit code of the program's (0, 1 or 2)."""
    assert not any(m in res.stderr for m in SANITIZER_MARKS), f"{what}:\n{res.stderr[-4000:]}"
    assert res.returncode in (0, 1, 2), f"{what}: exit {res.returncode}\n{res.stderr[-4000:]}"
