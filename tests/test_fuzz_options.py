"""Fuzz suite: hostile command-line options of every subcommand on the 4RPR.

Two families, every command in a subprocess in a fresh folder (its cwd) holding the robot file
``r.yaml``, the measurement file ``d.csv`` (tests/fuzz/mrp_grid.csv) and a one-point file
``pts.csv``, judged by tests/fuzz/runner.py (no traceback, exit 0/1/2, a one-line error, no hang,
nothing written outside ``out/``, the inputs unchanged):

- named regression cases, one per defect this suite found, each with the text its one-line
  error must hold (numbers that overflowed or hung the solvers, NaN readings written to a CSV,
  figure names Matplotlib silently extended -- ``--plot out`` wrote ``out.png`` beside the
  folder --, outputs that replaced an input file);
- seeded random option values (MRPGEN_FUZZ_SEED, default 0; MRPGEN_FUZZ_OPTION_CASES, default
  16) on commands kept small (one point, two MRPs, a 2 x 2 grid, a few iterations).
"""

from __future__ import annotations

import os
import random
import shutil
from pathlib import Path

import pytest
from fuzz.runner import ROOT, mrpgen_argv, run

SEED = int(os.environ.get("MRPGEN_FUZZ_SEED", "0"))
CASES = int(os.environ.get("MRPGEN_FUZZ_OPTION_CASES", "16"))
GEN = str(ROOT / "generated" / "fourrpr")
TIMEOUT = 60
LOCKS = ["--lock", "theta1=0.3", "--lock", "theta4=0.3", "--driver", "theta3",
         "--passive", "theta2"]

#: command -> its small, quick argument vector (robot, data, package, bounded work)
BASE = {
    "calibrate": ["calibrate", "r.yaml", "d.csv", "-g", GEN, "--max-iter", "3"],
    "identify": ["identify", "r.yaml", "d.csv", "-g", GEN],
    "simulate": ["simulate", "r.yaml", "-g", GEN, "--points", "pts.csv", "--method", "events",
                 "-o", "out/m.csv"],
    "plan": ["plan", "r.yaml", "-g", GEN, "--mrps", "1", "--grid", "2", "--no-refine",
             "--processes", "1", "--json", "-o", "out/p.json"],  # --json: no progress lines
    "mrp": ["mrp", "r.yaml", "-g", GEN, *LOCKS],
    "fig4": ["fig4", "r.yaml", "-g", GEN, "-o", "out/f4", "--iterations", "1"],
    "verify": ["verify", "r.yaml", "-g", GEN, "--json"],
}


def case(cid: str, command: str, extra: list[str], needle: str, base: list[str] | None = None):
    return pytest.param(base or BASE[command], extra, needle, id=cid)


REGRESSION = [
    # --- numbers: the solvers overflowed (internal errors), hung, or wrote NaN readings ---
    case("calibrate-noise-1e308", "calibrate", ["--noise", "1e308"],
         "--noise: '1e308': larger than 1 [m]"),  # OverflowError
    case("calibrate-noise-kind-1e308", "calibrate", ["--noise", "1e-4,passive=1e308"],
         "'passive=1e308': larger than 1 [m]"),
    case("calibrate-dx-1e308", "calibrate", ["--dx", "1e308"],
         "argument --dx: '1e308' is larger than 1"),  # RuntimeWarnings, sigma NaN, exit 0
    case("identify-noise-1e308", "identify", ["--noise", "1e308"],
         "argument --noise: '1e308' is larger than 1"),  # OverflowError
    case("identify-dx-1e308", "identify", ["--dx", "1e308"], "argument --dx"),  # OverflowError
    case("identify-rank-tol-1e308", "identify", ["--rank-tol", "1e308"],
         "argument --rank-tol: '1e308' is larger than 1"),  # RuntimeWarning, rank 0
    case("simulate-noise-1e308", "simulate", ["--noise", "1e308"],
         "argument --noise"),  # ran for minutes
    case("simulate-dx-1e308", "simulate", ["--dx", "1e308"], "argument --dx"),
    case("simulate-true-nan", "simulate", ["--true", "k=nan"],
         "--true 'k=nan': expected a finite number of magnitude at most 1e+15"),  # LinAlgError
    case("simulate-true-1e308", "simulate", ["--true", "k=1e308"], "--true 'k=1e308'"),
    case("simulate-offset-nan", "simulate", ["--offset", "theta1=nan"],
         "--offset 'theta1=nan'"),  # NaN readings in the CSV, exit 0
    case("simulate-offset-twice", "simulate", ["--offset", "theta1=0", "--offset", "theta1=1"],
         "--offset 'theta1=1': theta1 given twice"),  # the last one silently won
    case("mrp-lock-nan", "mrp", ["--lock", "theta2=nan"], "--lock 'theta2=nan'"),
    case("mrp-lock-twice", "mrp", ["--lock", "theta1=0.31"], "theta1 given twice"),
    case("mrp-param-inf", "mrp", ["--param", "k=inf"], "--param 'k=inf'"),
    case("mrp-guess-nan-wording", "mrp", ["--guess", "nan", "0", "0"],
         "'nan' is not a finite number (see"),  # was "is not a finite (see"
    case("identify-param-twice", "identify", ["--param", "k=0.15", "--param", "k=0.2"],
         "k given twice"),
    case("simulate-dx-subnormal", "simulate", ["--dx", "1e-320"],
         "argument --dx: '1e-320' is neither 0 nor at least 1e-12"),  # OverflowError
    case("calibrate-dx-subnormal", "calibrate", ["--dx", "1e-320"],
         "argument --dx: '1e-320'"),  # converged, residuals in units of dx infinite
    case("calibrate-noise-subnormal", "calibrate", ["--noise", "1e-320"],
         "--noise: '1e-320': neither 0 nor at least 1e-12 [m]"),
    case("identify-noise-subnormal", "identify", ["--noise", "5e-324"], "argument --noise"),
    case("plan-dx-1e308", "plan", ["--dx", "1e308"], "argument --dx"),
    case("fig4-dx-1e308", "fig4", ["--dx", "1e308"], "argument --dx"),  # LinAlgError after 60 s
    # --- figure files: Matplotlib appends .png to a name without a known suffix ---
    case("calibrate-plot-folder", "calibrate", ["--plot", "out"],
         "argument --plot: 'out': expected a file name"),  # wrote out.png beside out/
    case("calibrate-plot-empty", "calibrate", ["--plot", ""], "argument --plot: ''"),  # .png
    case("calibrate-plot-no-suffix", "calibrate", ["--plot", "out/x"],
         "expected a file name ending in a figure format"),  # wrote out/x.png
    case("calibrate-plot-txt", "calibrate", ["--plot", "out/x.txt"],
         "'out/x.txt': expected a file name ending in a figure format"),  # internal error
    case("calibrate-plot-no-folder", "calibrate", ["--plot", "nodir/x.png"],
         "'nodir/x.png': no folder 'nodir'"),  # refused only after the work
    case("identify-plot-trailing-slash", "identify", ["--plot", "out/"],
         "argument --plot: 'out/'"),
    case("identify-plot-csv", "identify", ["--plot", "out/sv.csv"], "figure format"),
    case("plan-map-txt", "plan", ["--map", "out/m.txt"], "argument --map"),  # internal error
    # --- outputs that are inputs, or no file at all ---
    case("simulate-output-is-the-robot", "simulate", ["-o", "r.yaml"],
         "r.yaml: is the robot file 'r.yaml' too"),  # replaced the robot file by a CSV
    case("simulate-output-is-the-robot-dotted", "simulate", ["-o", "./sub/../r.yaml"],
         "is the robot file"),
    case("simulate-plant-file-is-the-robot", "simulate", [], "is the robot file",
         base=["simulate", "r.plant.json", *BASE["simulate"][2:-1], "r"]),  # writes r.plant.json
    case("simulate-output-is-the-points", "simulate", ["-o", "pts.csv"], "--points"),
    case("plan-output-is-the-robot", "plan", ["-o", "r.yaml"], "is the robot file"),
    case("identify-save-design-is-the-data", "identify", ["--save-design", "d.csv"],
         "is the measurement file 'd.csv' too"),
    case("simulate-output-empty", "simulate", ["-o", ""],
         "--output '': expected a file name (empty)"),  # "No such file or directory"
    case("simulate-output-folder", "simulate", ["-o", "out"], "--output 'out': expected a "
         "file name (a folder)"),
    case("identify-save-design-empty", "identify", ["--save-design", ""],
         "--save-design ''"),  # silently ignored
    # --- simulate --points FILE ---
    case("simulate-points-z-for-planar", "simulate", ["--points", "pz.csv"],
         "pz.csv:1: the points of a planar robot are rows (x, y)"),  # no file named
    case("simulate-points-column-twice", "simulate", ["--points", "pdup.csv"],
         "pdup.csv:1: the header names column 'x' twice"),  # the first x used silently
    case("simulate-points-5001", "simulate", ["--points", "pmany.csv"],
         "more than 5000 points"),  # hours of plant sweeps
    case("simulate-points-times-pairs", "simulate", ["--points", "phalf.csv"],
         "2501 points x 2 (scheme, watched) pairs = 5002 MRPs, at most 5000"),
    # --- work bounds: counts that were accepted and ran for hours ---
    case("verify-samples-100000", "verify", ["--samples", "100000"],
         "argument --samples: --samples 100000: more than 1000, the bound on the work"),
    case("fig4-trials-100000", "fig4", ["--trials", "100000"],
         "argument --trials: --trials 100000: more than 100"),  # ~30 s a trial
    case("identify-per-scheme-1000", "identify", ["--per-scheme", "1000"],
         "--per-scheme 1000: more than 20"),
    case("plan-processes-1024", "plan", ["--processes", "1024"],
         "--processes 1024: more than 64"),  # 1024 forked workers on 2 cores
    case("plan-mrps-5000", "plan", [], "--mrps 5000: at most 1000 MRPs per plan",
         base=["plan", "r.yaml", "-g", GEN, "--mrps", "5000", "--no-refine", "--json",
               "-o", "out/p.json"]),  # 10584 candidates at grid 21: accepted
    case("simulate-mrps-100000", "simulate", ["--points", "design", "--mrps", "100000"],
         "argument --mrps: --mrps 100000: more than 5000"),
    # --- numbers: float()/int() took underscores, spaces, Unicode digits, 'infinity' ---
    case("verify-samples-underscore", "verify", ["--samples", "1_0"],
         "argument --samples: '1_0' is not an integer"),  # ran 10 samples
    case("verify-samples-arabic-digit", "verify", ["--samples", "\u0663"],
         "'\u0663' is not an integer"),  # ran 3 samples
    case("verify-samples-space", "verify", ["--samples", " 3"], "' 3' is not an integer"),
    case("mrp-lock-underscore", "mrp", ["--lock", "theta2=0.3_0"],
         "--lock 'theta2=0.3_0': '0.3_0' is not a number"),
    case("mrp-guess-arabic-digit", "mrp", ["--guess", "\u0660", "0", "0"],
         "argument --guess: '\u0660' is not a number"),
    case("simulate-true-infinity", "simulate", ["--true", "k=infinity"],
         "--true 'k=infinity': expected a finite number"),
    case("simulate-seed-underscore", "simulate", ["--seed", "1_000"], "'1_000' is not an"),
    case("calibrate-noise-underscore", "calibrate", ["--noise", "1_0e-5"],
         "--noise: '1_0e-5': expected a finite number"),  # sigma 1e-4 (not 1e-5)
    case("calibrate-noise-kind-arabic", "calibrate", ["--noise", "passive=\u0661e-5"],
         "--noise: 'passive=\u0661e-5'"),
    case("calibrate-outlier-threshold-underscore", "calibrate", ["--outlier-threshold", "1_0"],
         "argument --outlier-threshold: '1_0' is not a number"),
    case("identify-rank-tol-space", "identify", ["--rank-tol", "1e-9 "], "is not a number"),
    case("simulate-scheme-arabic-digit", "simulate", ["--scheme", "\u0663"],
         "--scheme '\u0663': no scheme"),  # was scheme 3
    case("simulate-points-underscore", "simulate", ["--points", "pund.csv"],
         "pund.csv:2: column x: x and y must be plain decimal numbers, got '0.3_6'"),
    case("simulate-points-arabic", "simulate", ["--points", "parab.csv"],
         "parab.csv:2: column y:"),
    case("simulate-points-infinity", "simulate", ["--points", "pinf.csv"],
         "pinf.csv:2: column x: x and y must be finite, got 'Infinity'"),
    # --- outputs in a folder that does not exist: were refused only after the work ---
    case("simulate-output-no-folder", "simulate", ["-o", "nodir/m.csv"],
         "--output 'nodir/m.csv': no folder 'nodir' (checked before the work)"),
    case("plan-output-no-folder", "plan", ["-o", "nodir/p.json"], "no folder 'nodir'"),
    case("identify-save-design-no-folder", "identify", ["--save-design", "nodir/d.json"],
         "--save-design 'nodir/d.json': no folder"),
    # --- plan: progress lines on stderr before the one-line error of a bad --mrps ---
    case("plan-mrps-too-few-no-progress", "plan", [], "a plan needs at least 5 MRPs",
         base=["plan", "r.yaml", "-g", GEN, "--mrps", "2", "--grid", "3", "--no-refine",
               "--processes", "1", "-o", "out/p.json"]),  # no --json: progress on
]


@pytest.fixture
def folder(tmp_path) -> Path:
    """A case folder: r.yaml, d.csv, point files (pts.csv: one point; pz, pdup, pmany, phalf:
    bad ones), r.plant.json (the robot file again, under the name ``simulate -o r`` writes its
    plant to) and an empty out/."""
    shutil.copy(ROOT / "robots" / "4rpr.yaml", tmp_path / "r.yaml")
    shutil.copy(ROOT / "robots" / "4rpr.yaml", tmp_path / "r.plant.json")
    shutil.copy(ROOT / "tests" / "fuzz" / "mrp_grid.csv", tmp_path / "d.csv")
    (tmp_path / "pts.csv").write_text("x,y\n0.36,0.35\n")
    (tmp_path / "pz.csv").write_text("x,y,z\n0.36,0.35,0\n")
    (tmp_path / "pdup.csv").write_text("x,y,x\n0.36,0.35,0.1\n")
    (tmp_path / "pmany.csv").write_text("x,y\n" + "0.36,0.35\n" * 5001)
    (tmp_path / "phalf.csv").write_text("x,y\n" + "0.36,0.35\n" * 2501)
    (tmp_path / "pund.csv").write_text("x,y\n0.3_6,0.35\n")
    (tmp_path / "parab.csv").write_text("x,y\n0.36,\u0660.35\n")
    (tmp_path / "pinf.csv").write_text("x,y\nInfinity,0.35\n")
    (tmp_path / "out").mkdir()
    return tmp_path


def one(folder: Path, argv: list[str], cache: Path):
    """The run, judged; a file written or changed outside out/ is a problem (runner.run)."""
    return run(mrpgen_argv(*argv), folder, cache, TIMEOUT, [folder / "out"])


@pytest.mark.parametrize(("base", "extra", "needle"), REGRESSION)
def test_option_regression(base, extra, needle, folder, tmp_path_factory):
    out = one(folder, [*base, *extra], tmp_path_factory.mktemp("cache"))
    assert not out.problems, f"{out.problems} -- {out.describe()}"
    assert out.rc == 2 and needle in out.stderr, out.describe()


#: option -> (the commands that take it, hostile values); an output outside out/ is always one
#: the command must refuse (an input, a folder, no name)
HOSTILE_NUMBERS = ["nan", "inf", "-inf", "1e308", "-1e308", "1e-320", "-0", "0", "1", "2",
                   "1e15", "1e16", "0x10", "1_0", " 1", "", "1e", "\u0663"]
OPTIONS = {
    "--dx": (("calibrate", "identify", "simulate", "plan"), HOSTILE_NUMBERS),
    "--noise": (("calibrate", "identify", "simulate"),
                HOSTILE_NUMBERS + ["locked=1e308", "passive=nan,1e-4", "driver=1,driver=1"]),
    "--rank-tol": (("identify",), HOSTILE_NUMBERS),
    "--outlier-threshold": (("calibrate",), HOSTILE_NUMBERS),
    "--true": (("simulate",), ["k=" + v for v in HOSTILE_NUMBERS] + ["k", "=1", "zz=1"]),
    "--offset": (("simulate",), ["theta1=" + v for v in HOSTILE_NUMBERS] + ["theta9=0"]),
    "--param": (("mrp", "identify"), ["LH=" + v for v in HOSTILE_NUMBERS] + ["LH==1"]),
    "--lock": (("mrp",), ["theta2=" + v for v in HOSTILE_NUMBERS] + ["theta1=0.3"]),
    "--plot": (("calibrate", "identify"), ["out", "out/", "", "out/x", "out/x.txt",
                                           "out/x.PNG", "out/x.svg", "nodir/x.png", "r.yaml",
                                           "d.csv", "out/.png", "out/x.png.", "/dev/null"]),
    "--map": (("plan",), ["out", "", "out/m", "out/m.json", "out/m.pdf", "r.yaml"]),
    "--save-design": (("identify",), ["", "out", "d.csv", "./d.csv", "r.yaml", "out/s.json"]),
    "-o": (("simulate", "plan"), ["", "out", "r.yaml", "./r.yaml", "out/x", "nodir/x"]),
    "--parameters": (("identify", "plan"), ["", ",", "k,k", "L1,zz", "k\nL1", "LH,LV,LH"]),
    "--seed": (("identify", "simulate", "plan"), ["-1", "4294967296", "1e3", "x", "7"]),
    "--points": (("simulate",), ["pts.csv", "pz.csv", "pdup.csv", "pmany.csv", "phalf.csv",
                                 "d.csv", "r.yaml", "nodir/p.csv", "out", ""]),
}


def random_cases(n: int, seed: int) -> list:
    """(command, extra arguments): one or two options of the command, hostile values."""
    rng = random.Random(seed)
    out = []
    for i in range(n):
        command = rng.choice(["calibrate", "identify", "simulate", "plan", "mrp"])
        mine = sorted(o for o, (cs, _) in OPTIONS.items() if command in cs)
        extra = []
        for option in rng.sample(mine, rng.choice([1, 1, 2])):
            extra += [option, rng.choice(OPTIONS[option][1])]
        out.append(pytest.param(command, extra, id=f"random-{i:02d}-{command}"))
    return out


@pytest.mark.parametrize(("command", "extra"), random_cases(CASES, SEED))
def test_option_random(command, extra, folder, tmp_path_factory):
    """Any value: a run (exit 0/1) or a one-line error, never a traceback, a hang, a warning,
    a file written outside out/ or a changed input."""
    out = one(folder, [*BASE[command], *extra], tmp_path_factory.mktemp("cache"))
    assert not out.problems, f"{out.problems} -- {out.describe()}"


def test_repeated_parameter_names_count_once():
    """``identify/plan --parameters k,k`` analysed a duplicated column: k 'not identifiable'
    and held; now each name once, as ``calibrate --calibrate k,k``."""
    from mrpgen import identify as ident
    from mrpgen.description import load
    from mrpgen.package import load_package

    robot, pkg = load(ROOT / "robots" / "4rpr.yaml"), load_package(GEN)
    rec = ident.records_from_csv(robot, pkg, ROOT / "tests" / "fuzz" / "mrp_grid.csv", None)
    once, twice = (ident.analyse(robot, pkg, rec, names, dx=1e-4)
                   for names in (["k", "L1"], ["k", "L1", "k"]))
    assert twice["rank"] == once["rank"] == 2
    assert twice == once
