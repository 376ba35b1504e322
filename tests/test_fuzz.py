"""Fuzz suite: hostile robot files, measurement files, argument vectors and C inputs.

Four families, each a table of named regression cases plus seeded random mutations:

- robot files through ``mrpgen build FILE -o OUT`` (mutations of robots/4rpr.yaml: types, keys,
  YAML aliases and tags, names, expressions, text payloads, file names);
- measurement CSVs through ``mrpgen calibrate`` (python and c engines);
- the standalone ``fourrpr_calibrate`` program, built with ASan + UBSan, with mutated files and
  argument vectors;
- every function of the generated C library, with special and random inputs, in a harness built
  with ``-fsanitize=address,undefined -fno-sanitize-recover=all`` (tests/fuzz/harness.c).

Every command runs in a subprocess in a fresh folder (its cwd) and is judged by
tests/fuzz/runner.py: it fails on a Python traceback, an exit code other than 0/1/2, an error
message of more than one line, a hang, a crash, a sanitizer report, a marker file created by a
payload, or a file written outside the output folder. Generated code must stay inert (payloads in
comments only) and an OK status must come with finite outputs.

Deterministic: cases derive from MRPGEN_FUZZ_SEED (default 0). MRPGEN_FUZZ_CASES (default 40)
sets the random cases per family (the C harness runs 50 times as many calls per function),
MRPGEN_FUZZ_BUILDS (default 6) caps the random robot mutations that reach a full build and is
the number of random hostile title/doc/unit texts (always built), and
MRPGEN_FUZZ_JOBS (default 2) the parallel subprocesses. Run more locally, e.g.
``MRPGEN_FUZZ_CASES=1000 MRPGEN_FUZZ_BUILDS=50 .venv/bin/python -m pytest tests/test_fuzz.py``.
"""

from __future__ import annotations

import ast
import json
import math
import os
import re
import shutil
import signal
import subprocess
import warnings
from pathlib import Path

import pytest
from fuzz import data as dcases
from fuzz import robots as rcases
from fuzz.runner import ROOT, SANITIZER, Outcome, mrpgen_argv, run, run_all, snapshot

SEED = int(os.environ.get("MRPGEN_FUZZ_SEED", "0"))
CASES = int(os.environ.get("MRPGEN_FUZZ_CASES", "40"))
BUILDS = int(os.environ.get("MRPGEN_FUZZ_BUILDS", "6"))
CC = shutil.which("gcc") or shutil.which("cc")
SANITIZE = ["-std=c99", "-O1", "-g", "-fsanitize=address,undefined", "-fno-sanitize-recover=all"]
HARNESS = ROOT / "tests" / "fuzz" / "harness.c"
ROBOT = ROOT / "robots" / "4rpr.yaml"
#: seconds; the 4RPR builds in ~1-2 s on a busy 2-core machine, a load error takes ~0.5 s
LOAD_TIMEOUT, BUILD_TIMEOUT, CALIBRATE_TIMEOUT, PROGRAM_TIMEOUT = 10, 12, 20, 20

pytestmark = pytest.mark.skipif(CC is None, reason="no C compiler")


def report(family: str, results: dict) -> None:
    """With MRPGEN_FUZZ_REPORT=FILE, append one JSON line per case (for triage and timing)."""
    path = os.environ.get("MRPGEN_FUZZ_REPORT")
    if not path:
        return
    with open(path, "a") as f:
        for key, value in results.items():
            out, what = value if isinstance(value, tuple) else (value, "")
            f.write(json.dumps({"family": family, "case": str(key), "kind": out.kind,
                                "rc": out.rc, "seconds": round(out.seconds, 2), "ran": what,
                                "problems": out.problems}) + "\n")


def fail(out: Outcome, case_id: str) -> None:
    if out.problems:
        pytest.fail(f"{case_id}: " + "; ".join(out.problems) + f" -- {out.describe()}",
                    pytrace=False)


# ----------------------------------------------------------------------------- shared set-up

@pytest.fixture(scope="session")
def fuzz_root(tmp_path_factory) -> Path:
    return tmp_path_factory.mktemp("fuzz")


@pytest.fixture(scope="session")
def cache(fuzz_root) -> Path:
    path = fuzz_root / "cache"
    path.mkdir()
    return path


@pytest.fixture(scope="session")
def baseline(fuzz_root, cache) -> Path:
    """The 4RPR built by the CLI from a copy of robots/4rpr.yaml: folder with 4rpr.yaml and out/."""
    folder = fuzz_root / "baseline"
    folder.mkdir()
    shutil.copy(ROBOT, folder / "4rpr.yaml")
    out = run(mrpgen_argv("build", "4rpr.yaml", "-o", "out"), folder, cache, 120,
              [folder / "out"])
    assert out.rc == 0 and not out.problems, out.problems or out.stderr
    return folder


def strip_c(path: Path) -> str:
    """C text without comments (the preprocessor's -fpreprocessed pass)."""
    res = subprocess.run([CC, "-fpreprocessed", "-dD", "-E", "-P", "-x", "c", str(path)],
                         capture_output=True, text=True, errors="replace")
    if res.returncode != 0:
        return f"<cannot preprocess: {res.stderr.strip()[:200]}>"
    return res.stdout


def strip_py(path: Path) -> str:
    """Python AST dump without docstrings and with the model hash replaced."""
    source = path.read_bytes()
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # e.g. invalid escape sequences from a payload
            tree = ast.parse(source)
    except (SyntaxError, ValueError) as exc:
        return f"<not valid Python: {exc}>"
    hashes = set(re.findall(rb'MODEL_HASH = "([0-9a-f]+)"', source))
    for node in ast.walk(tree):
        body = getattr(node, "body", None)
        if (isinstance(body, list) and body and isinstance(body[0], ast.Expr)
                and isinstance(body[0].value, ast.Constant)
                and isinstance(body[0].value.value, str)):
            body[0].value.value = "<doc>"
        if isinstance(node, ast.Constant) and isinstance(node.value, str) \
                and node.value.encode() in hashes:
            node.value = "<hash>"
    return ast.dump(tree)


def code_of(folder: Path) -> dict[str, str]:
    """File name -> code with comments and docstrings removed, of a generated folder."""
    out = {}
    init = folder / "__init__.py"
    hashes = re.findall(r'MODEL_HASH = "([0-9a-f]+)"', init.read_text(errors="replace")
                        if init.exists() else "")
    for p in sorted(folder.iterdir()):
        if p.suffix in (".c", ".h"):
            out[p.name] = strip_c(p)
            for h in hashes:  # the library reports its model hash
                out[p.name] = out[p.name].replace(h, "<hash>")
        elif p.suffix == ".py":
            out[p.name] = strip_py(p)
        elif p.name == "Makefile":
            out[p.name] = "\n".join(ln for ln in p.read_text(errors="replace").splitlines()
                                    if not ln.startswith("#"))
    return out


@pytest.fixture(scope="session")
def baseline_code(baseline) -> dict[str, str]:
    return code_of(baseline / "out")


# ----------------------------------------------------------------------------- robot files

ROBOT_REGRESSION = rcases.regression_cases()
ROBOT_RANDOM = rcases.random_cases(CASES, SEED) + rcases.random_text_cases(BUILDS, SEED)


class _Timeout(Exception):
    pass


def loads(path: Path) -> str:
    """'rejected', 'loads', 'slow' or 'crash' for the in-process loader (5 s alarm)."""
    from mrpgen.description import load
    from mrpgen.errors import MrpgenError

    def alarm(*_):
        raise _Timeout

    old = signal.signal(signal.SIGALRM, alarm)
    signal.alarm(5)
    try:
        load(path)
        return "loads"
    except MrpgenError:
        return "rejected"
    except _Timeout:
        return "slow"
    except Exception:  # noqa: BLE001 -- the CLI run reports it
        return "crash"
    finally:
        signal.alarm(0)
        signal.signal(signal.SIGALRM, old)


def inert_problems(case, out_dir: Path, baseline_code: dict[str, str]) -> list[str]:
    got = code_of(out_dir)
    return [f"payload reached the generated code of {name} (it differs from the unmutated "
            "build outside comments and docstrings)"
            for name in sorted(set(got) | set(baseline_code))
            if got.get(name) != baseline_code.get(name)]


def generated_problems(out_dir: Path) -> list[str]:
    """A successful build's files: valid Python, and the standalone program compiles."""
    problems = []
    for p in sorted(out_dir.glob("*.py")):
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                ast.parse(p.read_bytes())
        except (SyntaxError, ValueError) as exc:
            problems.append(f"generated {p.name} is not valid Python: {exc}")
    for p in sorted(out_dir.glob("*_calibrate.c")):
        res = subprocess.run([CC, "-std=c99", "-fsyntax-only", f"-I{out_dir}", str(p)],
                             capture_output=True, text=True, errors="replace")
        if res.returncode != 0:
            problems.append(f"generated {p.name} does not compile: "
                            f"{res.stderr.strip().splitlines()[0][:200]!r}")
    return problems


@pytest.fixture(scope="module")
def robot_results(fuzz_root, cache, baseline_code) -> dict[str, tuple[Outcome, str]]:
    """Run every robot case (regression and random) once; id -> (outcome, what ran)."""
    jobs, builds = [], 0
    for i, case in enumerate(ROBOT_REGRESSION + ROBOT_RANDOM):
        folder = fuzz_root / "robots" / f"{i:04d}"
        folder.mkdir(parents=True)
        path = folder / case.filename
        path.write_bytes(case.data)
        state = loads(path)
        regression = i < len(ROBOT_REGRESSION) or case.inert  # hostile text: always built
        build = state != "loads" or regression or builds < BUILDS
        builds += state == "loads" and not regression and build
        command = "build" if build else "schemes"
        argv = mrpgen_argv(command, "./" + case.filename, *(["-o", "out"] if build else []))
        timeout = BUILD_TIMEOUT if state != "rejected" else LOAD_TIMEOUT
        jobs.append((case, folder, argv, timeout, f"{command} ({state} in-process)"))

    def one(job):
        case, folder, argv, timeout, what = job
        out = run(argv, folder, cache, timeout, [folder / "out"])
        out_dir = folder / "out"
        if out.rc == 0 and out_dir.is_dir():
            out.problems += generated_problems(out_dir)
            if case.inert:
                out.problems += inert_problems(case, out_dir, baseline_code)
        if case.reject and out.rc != 2 and not out.problems:
            out.problems.append("accepted: this input must be rejected with a one-line error")
        return case.id, (out, what)

    results = dict(run_all(jobs, one))
    report("robot", results)
    return results


@pytest.mark.parametrize("case", ROBOT_REGRESSION, ids=[c.id for c in ROBOT_REGRESSION])
def test_robot_regression(case, robot_results):
    out, _ = robot_results[case.id]
    fail(out, case.id)


@pytest.mark.parametrize("case", ROBOT_RANDOM, ids=[c.id.split(" ")[0] for c in ROBOT_RANDOM])
def test_robot_random(case, robot_results):
    out, what = robot_results[case.id]
    if out.problems:
        out.problems.append(f"ran {what}; file:\n{case.text[:3000]}")
    fail(out, case.id)


def test_robot_families_reach_the_builder(robot_results):
    """The random mutations exercise both the loader's rejections and full builds."""
    kinds = [robot_results[c.id][1] for c in ROBOT_RANDOM]
    assert sum("rejected" in k for k in kinds) >= len(kinds) // 3
    assert BUILDS == 0 or sum(k.startswith("build (loads") for k in kinds) >= min(1, BUILDS)


# ----------------------------------------------------------------------------- measurement CSVs

CSV_CASES = dcases.REGRESSION + dcases.random_cases(CASES, SEED)
#: regression cases that reach the calibration run with both engines (the file checks are
#: shared), random ones with the python and c engine in turn
BOTH = ("valid", "max-iter", "calibrate-", "all-readings", "weight-")
CSV_RUNS = [(c, e) for c in dcases.REGRESSION
            for e in (("python", "c") if c.id.startswith(BOTH) else ("python",))] + [
    (c, "c" if i % 2 else "python") for i, c in enumerate(CSV_CASES[len(dcases.REGRESSION):])]


def calibrate_json_problems(out: Outcome) -> list[str]:
    """An exit 0 means converged: then every estimate and sigma must be finite."""
    if out.rc != 0:
        return []
    try:
        res = json.loads(out.stdout)
    except ValueError:
        return [f"exit 0 but stdout is not the JSON report: {out.stdout[:200]!r}"]
    bad = {k: v for part in ("parameters", "sigma") for k, v in res.get(part, {}).items()
           if not (isinstance(v, float) and math.isfinite(v))}
    return [f"converged with non-finite results {bad}"] if bad else []


@pytest.fixture(scope="module")
def csv_results(fuzz_root, cache, baseline) -> dict[tuple[str, str], Outcome]:
    robot, gen = baseline / "4rpr.yaml", baseline / "out"
    jobs = []
    for i, (case, engine) in enumerate(CSV_RUNS):
        folder = fuzz_root / "csv" / f"{i:04d}"
        folder.mkdir(parents=True)
        (folder / case.filename).write_bytes(case.data)
        argv = mrpgen_argv("calibrate", str(robot), "./" + case.filename, "-g", str(gen),
                           "--engine", engine, "--json", *case.args)
        jobs.append((case, engine, folder, argv))

    def one(job):
        case, engine, folder, argv = job
        out = run(argv, folder, cache, CALIBRATE_TIMEOUT)
        out.problems += calibrate_json_problems(out)
        return (case.id, engine), out

    before = snapshot(baseline, [])
    results = dict(run_all(jobs, one))
    after = snapshot(baseline, [])
    changed = sorted(p for p in after if before.get(p) != after[p])
    assert not changed, f"calibrate wrote into the generated package folder: {changed[:5]}"
    report("csv", results)
    return results


@pytest.mark.parametrize(("case", "engine"), CSV_RUNS,
                         ids=[f"{c.id.split(' ')[0]}-{e}" for c, e in CSV_RUNS])
def test_calibrate_csv(case, engine, csv_results):
    out = csv_results[(case.id, engine)]
    if out.problems and case not in dcases.REGRESSION:
        out.problems.append(f"file (first 600 bytes): {case.data[:600]!r}")
    fail(out, f"{case.id} ({engine} engine)")


# ----------------------------------------------------------------------------- standalone program

@pytest.fixture(scope="session")
def program(fuzz_root, baseline) -> Path:
    gen = baseline / "out"
    exe = fuzz_root / "fourrpr_calibrate_sanitized"
    res = subprocess.run([CC, *SANITIZE, f"-I{gen}", str(gen / "fourrpr_calibrate.c"),
                          str(gen / "fourrpr.c"), "-lm", "-o", str(exe)],
                         capture_output=True, text=True)
    assert res.returncode == 0, res.stderr
    return exe


PROGRAM_ARGS = ("--use-driver", "--max-iter", "--calibrate")
PROGRAM_CASES = ([(f"argv-{i:02d}", dcases.GOOD, argv)
                  for i, argv in enumerate(dcases.PROGRAM_ARGV)]
                 + [(c.id.split(" ")[0], c.data, ["FILE", *c.args]) for c in CSV_CASES
                    if not c.filename.startswith("-")])


def program_problems(out: Outcome) -> list[str]:
    """Exit 0: the CSV of 5 finite estimates; exit 2: one line; exit 1: a named failure."""
    if out.rc == 0:
        lines = out.stdout.strip().splitlines()
        if lines[:1] != ["parameter,estimate,sigma,calibrated"] or len(lines) != 6:
            return [f"exit 0 without the estimate table: {out.stdout[:200]!r}"]
        bad = [ln for ln in lines[1:] if not math.isfinite(float(ln.split(",")[1]))]
        return [f"exit 0 with non-finite estimates {bad}"] if bad else []
    problems = []
    if out.rc == 1 and not re.search(r"rank_deficient|calibration failed", out.stderr) \
            and not SANITIZER.search(out.stderr):  # a sanitizer halt is reported already
        problems.append(f"exit 1 without a named failure: {out.stderr[-200:]!r}")
    unknown = [ln for ln in out.stderr.splitlines() if "(unknown)" in ln]
    if unknown:  # a record status that is not a status: uninitialised memory was read
        problems.append(f"record status 'unknown' printed ({len(unknown)} lines, first "
                        f"{unknown[0]!r})")
    return problems


@pytest.fixture(scope="module")
def program_results(fuzz_root, cache, program) -> dict[str, Outcome]:
    jobs = []
    for i, (cid, blob, argv) in enumerate(PROGRAM_CASES):
        folder = fuzz_root / "program" / f"{i:04d}"
        folder.mkdir(parents=True)
        (folder / "mrp.csv").write_bytes(blob)
        jobs.append((cid, folder, [str(program), *["mrp.csv" if a == "FILE" else a
                                                   for a in argv]]))

    def one(job):
        cid, folder, argv = job
        out = run(argv, folder, cache, PROGRAM_TIMEOUT)
        out.problems += program_problems(out)
        return cid, out

    results = dict(run_all(jobs, one))
    report("program", results)
    return results


@pytest.mark.parametrize(("cid", "blob", "argv"), PROGRAM_CASES,
                         ids=[c[0] for c in PROGRAM_CASES])
def test_calibrate_program(cid, blob, argv, program_results):
    fail(program_results[cid], f"{cid} (argv {argv!r})")


# ----------------------------------------------------------------------------- C library

C_FUNCTIONS = ["closure", "jacobian_pose", "jacobian_theta", "jacobian_params",
               "closure_and_jacobian", "ik", "indicators", "indicators_gradient",
               "indicator_gradient", "fk", "mrp", "trace", "fit_pose", "calibrate", "tables"]


@pytest.fixture(scope="session")
def harness(fuzz_root, baseline) -> Path:
    gen = baseline / "out"
    exe = fuzz_root / "harness"
    res = subprocess.run([CC, *SANITIZE, "-Wall", "-Wextra", "-Werror",
                          '-DROBOT_HEADER="fourrpr.h"', "-DPREFIX=fourrpr",
                          "-DPREFIX_UPPER=FOURRPR", f"-I{gen}", str(HARNESS),
                          str(gen / "fourrpr.c"), "-lm", "-o", str(exe)],
                         capture_output=True, text=True)
    assert res.returncode == 0, res.stderr
    return exe


@pytest.mark.parametrize("function", C_FUNCTIONS)
def test_c_function(function, harness, fuzz_root, cache):
    folder = fuzz_root / "c" / function
    folder.mkdir(parents=True)
    out = run([str(harness), function, str(SEED), str(50 * CASES)], folder, cache, 120)
    lines = out.stdout.splitlines()
    bad = [ln for ln in lines if ln.startswith("VIOLATION")]
    if bad:
        kinds = sorted({ln.split(" (status")[0].split(" ", 3)[3] for ln in bad})
        out.problems.append(f"{len(bad)} of {50 * CASES} calls broke the contract ({kinds}); "
                            "first: " + " | ".join(bad[:3]))
    if out.rc == 0 and not any(ln.startswith("DONE") for ln in lines):
        out.problems.append("harness did not finish")
    if out.rc not in (0, None) and not out.problems:
        out.problems.append(f"harness exit {out.rc}: {out.stderr[-500:]!r}")
    fail(out, function)
