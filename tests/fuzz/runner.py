"""Run one fuzz case in a subprocess, in its own folder, and judge what happened.

A case's folder is its working directory. The command may write only inside the case's output
folder (and the shared compile cache, which is outside every case folder); anything else that
appears or changes in the case folder is reported. Payloads in the inputs try to create files
whose names contain ``PWNED``: any such file, anywhere in the case folder, means code ran.
"""

from __future__ import annotations

import os
import re
import subprocess
import sys
import time
from collections.abc import Sequence
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
MARKER = "PWNED"
TRACEBACK = "Traceback (most recent call last)"
SANITIZER = re.compile(r"(ERROR: (Address|Leak|Memory|Thread)Sanitizer|runtime error:|"
                       r"UndefinedBehaviorSanitizer|SUMMARY: \w+Sanitizer)")
WARNING = re.compile(r"^\S*\.py:\d+: \w*Warning: |^\w*Warning: ", re.M)
#: address-space limit of the Python subprocesses (a runaway allocation fails, not the machine)
PY_MEMORY = 6 << 30


def workers() -> int:
    return int(os.environ.get("MRPGEN_FUZZ_JOBS", "2"))


@dataclass
class Outcome:
    """What one run did: its classification and the problems found (empty: the case passes)."""

    argv: list[str]
    rc: int | None
    stdout: str
    stderr: str
    seconds: float
    problems: list[str] = field(default_factory=list)

    @property
    def kind(self) -> str:
        if self.problems:
            return "FAIL"
        return {0: "ok", 1: "numerical failure", 2: "one-line error"}.get(self.rc, "?")

    def describe(self) -> str:
        lines = self.stderr.strip().splitlines()
        head = ([ln for ln in lines if ln.startswith(("mrpgen:", "Traceback"))] + lines)[:1] \
            or self.stdout.strip().splitlines()[-1:]
        argv = ["mrpgen", *self.argv[3:]] if self.argv[1:2] == ["-c"] else self.argv
        return (f"exit {self.rc} after {self.seconds:.1f} s; command {argv!r}; "
                f"output {head[0][:300] if head else ''!r}")


def snapshot(folder: Path, skip: Sequence[Path]) -> dict[str, tuple[int, int]]:
    """relative path -> (size, mtime_ns) of every file and folder, except under ``skip``."""
    out = {}
    skip = [s.resolve() for s in skip]
    for dirpath, dirnames, filenames in os.walk(folder):
        here = Path(dirpath).resolve()
        dirnames[:] = [d for d in dirnames if (here / d).resolve() not in skip]
        for name in dirnames + filenames:
            p = Path(dirpath) / name
            try:
                st = p.lstat()
            except OSError:
                continue
            out[str(p.relative_to(folder))] = (st.st_size if p.is_file() else -1, st.st_mtime_ns)
    return out


def markers(folder: Path) -> list[str]:
    found = []
    for dirpath, dirnames, filenames in os.walk(folder):
        found += [str(Path(dirpath, n).relative_to(folder)) for n in dirnames + filenames
                  if MARKER in n]
    return found


def env_for(cache: Path) -> dict[str, str]:
    env = {k: v for k, v in os.environ.items() if not k.startswith(("MRPGEN_", "PYTHON"))}
    # PYTHONPATH: the mrpgen of this checkout. A case runs in its own folder, so without it
    # the venv's editable install is imported, which in a git worktree is another checkout's.
    env.update(MRPGEN_CACHE=str(cache), PYTHONPATH=str(ROOT), PYTHONDONTWRITEBYTECODE="1",
               MPLBACKEND="Agg",
               ASAN_OPTIONS="abort_on_error=0:detect_leaks=1:allocator_may_return_null=1:"
                            "hard_rss_limit_mb=3000",
               UBSAN_OPTIONS="print_stacktrace=1:halt_on_error=1")
    return env


#: ``python -m mrpgen.cli ARGS`` with an address-space limit set first (no preexec_fn: the
#: cases run on threads)
_PRELUDE = ("import resource, runpy, sys; "
            f"resource.setrlimit(resource.RLIMIT_AS, ({PY_MEMORY}, {PY_MEMORY})); "
            "sys.argv[0] = 'mrpgen'; runpy.run_module('mrpgen.cli', run_name='__main__')")


def mrpgen_argv(*args: str) -> list[str]:
    """The CLI command line (``mrpgen ARGS``, memory-limited)."""
    return [sys.executable, "-c", _PRELUDE, *args]


def run(argv: list[str], cwd: Path, cache: Path, timeout: float, allowed: Sequence[Path] = ()
        ) -> Outcome:
    """Run ``argv`` in ``cwd`` and check it: see the module docstring and :func:`judge`."""
    before = snapshot(cwd, allowed)
    present = set(markers(cwd))  # a file name may itself hold the marker text
    t = time.perf_counter()
    try:
        res = subprocess.run(argv, cwd=cwd, env=env_for(cache), capture_output=True,
                             timeout=timeout, stdin=subprocess.DEVNULL)
        out = Outcome(argv, res.returncode, res.stdout.decode("utf-8", "replace"),
                      res.stderr.decode("utf-8", "replace"), time.perf_counter() - t)
    except subprocess.TimeoutExpired as exc:
        out = Outcome(argv, None, (exc.stdout or b"").decode("utf-8", "replace"),
                      (exc.stderr or b"").decode("utf-8", "replace"), time.perf_counter() - t)
        out.problems.append(f"hang: no exit within {timeout:.0f} s")
    judge(out)
    found = [m for m in markers(cwd) if m not in present]
    if found:
        out.problems.append(f"code execution: marker file(s) {found}")
    after = snapshot(cwd, allowed)
    changed = sorted(p for p in after if p not in before or after[p] != before[p]
                     if MARKER not in p)
    if changed:
        out.problems.append(f"wrote outside the output folder: {changed[:5]}")
    return out


def judge(out: Outcome) -> None:
    """Exit code, traceback, sanitizer report, message shape."""
    text = out.stderr + out.stdout
    if out.rc is not None and out.rc < 0:
        out.problems.append(f"crash: killed by signal {-out.rc}")
    if TRACEBACK in text:
        last = [ln for ln in out.stderr.strip().splitlines() if ln.strip()][-1:]
        out.problems.append(f"Python traceback ending {last[0][:300] if last else ''!r}")
    m = SANITIZER.search(text)
    if m:
        line = next(ln for ln in text.splitlines() if m.group(0) in ln)
        out.problems.append(f"sanitizer report: {line.strip()[:300]!r}")
    if out.rc is not None and out.rc not in (0, 1, 2) and out.rc >= 0:
        out.problems.append(f"exit code {out.rc} (expected 0, 1 or 2)")
    if out.rc == 2 and TRACEBACK not in text:
        lines = out.stderr.strip().splitlines()
        if len(lines) != 1:
            out.problems.append(f"error message of {len(lines)} lines (expected one): "
                                f"{out.stderr.strip()[:300]!r}")
    if WARNING.search(out.stderr):
        out.problems.append(f"warning on stderr: {WARNING.search(out.stderr).group(0)!r} "
                            f"in {out.stderr.strip()[:200]!r}")


def run_all(jobs: list, fn) -> list:
    """``fn(job)`` for every job, on :func:`workers` threads (each runs a subprocess)."""
    with ThreadPoolExecutor(max_workers=workers()) as pool:
        return list(pool.map(fn, jobs))
