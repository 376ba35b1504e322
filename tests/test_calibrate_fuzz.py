"""Seeded, bounded fuzz of the standalone program (fourrpr_calibrate) under ASan + UBSan.

Random mutations of a valid measurement file and random command lines run through the
sanitized build. Any sanitizer report, signal, hang (timeout) or exit code other than 0/1/2
fails. Each mutated file is also read by mrpgen.data.read_measurements: both readers must
accept it (the same records and values: --check listing) or reject it with the same message.
Bounded: DATA_CASES + ARGV_CASES runs, a few seconds per thousand on one core.
"""

from __future__ import annotations

import random
import subprocess
from concurrent.futures import ThreadPoolExecutor

import pytest
from conftest import ROOT
from programs import CC, build_program, check_clean, run_program
from test_calibration import PKG, TRUE, exact_records
from test_csv_contract import listing

from mrpgen.data import DataFileError, read_measurements
from mrpgen.description import load

pytestmark = pytest.mark.skipif(CC is None, reason="no C compiler")
SEED = 20240611
DATA_CASES = 600  # mutated files (every 4th one also calibrated)
ARGV_CASES = 200  # command lines
TIMEOUT = 30  # seconds per run: a hang fails the test
ROBOT = load(ROOT / "robots" / "4rpr.yaml")

TOKENS = [b",", b'"', b'""', b"\n", b"\r\n", b"\r", b" ", b"\t", b"\0", b"+", b"-", b".", b"e",
          b"E", b"0", b"7", b"nan", b"-inf", b"0x10", b"1e999", b"1e-400", b"\xef\xbb\xbf",
          b"\xe9", b"\xc0\xaf", b"\xed\xa0\x80", b"\xf4\x90\x80\x80", "😀".encode(),
          "٣".encode(), "\x85".encode(), "\u2028".encode(), b"theta1", b"theta4+", b"++",
          b"locked", b"driver", b"passive", b"dx", b"weight", b"note", b",,,,", b'"\n"']


def base_file() -> bytes:
    """A valid file: 18 exact MRP records with dx, weight and a note column."""
    schemes, readings = exact_records(TRUE, 3)
    names = PKG.ACTUATORS
    lines = ["locked,driver,passive," + ",".join(names) + ",dx,weight,note"]
    for r, (s, t) in enumerate(zip(schemes, readings, strict=True)):
        sc = PKG.SCHEMES[s]
        lines.append(f"{'+'.join(names[i] for i in sc.locked)},{names[sc.driver]},"
                     f"{names[sc.passive[0]]}," + ",".join(repr(float(v)) for v in t)
                     + f",1e-05,{1 + r % 3},\"note {r}\"")
    return ("\n".join(lines) + "\n").encode()


def mutate(rng: random.Random, data: bytes) -> bytes:
    b = bytearray(data)
    for _ in range(rng.randint(1, 3)):
        pos = rng.randrange(len(b) + 1)
        kind = rng.randrange(9)
        if kind == 0 and b:  # replace a byte by a token
            b[pos % len(b):pos % len(b) + 1] = rng.choice(TOKENS)
        elif kind == 1:  # insert a token
            b[pos:pos] = rng.choice(TOKENS)
        elif kind == 2:  # delete a span
            del b[pos:pos + rng.randint(1, 40)]
        elif kind == 3:  # flip a bit
            if b:
                b[pos % len(b)] ^= 1 << rng.randrange(8)
        elif kind == 4:  # truncate
            del b[pos:]
        elif kind == 5:  # a long run of one token
            b[pos:pos] = rng.choice([b"a", b",", b" ", b"+", b"\n", b"9"]) * rng.randint(1, 5000)
        else:  # line surgery: duplicate, drop, swap
            lines = bytes(b).split(b"\n")
            i, j = rng.randrange(len(lines)), rng.randrange(len(lines))
            if kind == 6:
                lines[i:i] = [lines[j]] * rng.randint(1, 50)
            elif kind == 7:
                del lines[i]
            else:
                lines[i], lines[j] = lines[j], lines[i]
            b = bytearray(b"\n".join(lines))
    return bytes(b)


def argv_case(rng: random.Random, path: str, few: str, folder: str) -> list[str]:
    """A command line of random words (`path`: a valid file, `few`: one too small to identify
    the parameters, exit 1)."""
    words = ["--use-driver", "--check", "--max-iter", "--calibrate", "--max-iter=", "--calibrate=",
             "--", "-", "--bogus", "-x", "", path, path, few, folder, folder + "/missing.csv",
             "0", "1", "-1", "3", "1000", "1001", "2147483647", "-2147483649",
             "99999999999999999999", "+5", " 5", "5x", "L1", "L4,LH", "L1,,", "k,k", ",",
             "L1,L4,LH,LV,k", "X", "--max-iter=20", "--calibrate=L1,L4", "--use-driver=1",
             "\n", "\xe9", "--max-iter=1e3", "--check=", "a" * 300]
    argv = [rng.choice(words) for _ in range(rng.randint(0, 6))]
    if rng.random() < 0.7:
        argv.insert(rng.randint(0, len(argv)), rng.choice([path, path, few]))
    return argv


def one_line(stderr: str) -> bool:
    return stderr.endswith("\n") and stderr.count("\n") == 1


def test_fuzz_program_and_readers(tmp_path):
    exe = build_program("fourrpr", sanitized=True)
    rng = random.Random(SEED)
    base = base_file()
    valid = tmp_path / "valid.csv"
    valid.write_bytes(base)
    few = tmp_path / "few.csv"
    few.write_bytes(b"\n".join(base.split(b"\n")[:4]) + b"\n")
    jobs = []  # (what, argv, path or None)
    for i in range(DATA_CASES):
        path = tmp_path / f"case{i}.csv"
        path.write_bytes(mutate(rng, base))
        jobs.append((f"data case {i}", [str(path), "--check"], path))
        if i % 4 == 0:
            jobs.append((f"data case {i} calibrated", [str(path), "--max-iter", "30"], path))
    for i in range(ARGV_CASES):
        jobs.append((f"argv case {i}", argv_case(rng, str(valid), str(few), str(tmp_path)), None))

    def run(job):
        what, argv, _ = job
        try:
            return run_program(exe, *argv, timeout=TIMEOUT)
        except subprocess.TimeoutExpired:
            pytest.fail(f"{what}: no exit within {TIMEOUT} s (hang): {argv!r}")

    with ThreadPoolExecutor(max_workers=2) as pool:
        results = list(pool.map(run, jobs))

    counts = {"accepted": 0, "rejected": 0, "argv": {0: 0, 1: 0, 2: 0}}
    for (what, argv, path), res in zip(jobs, results, strict=True):
        check_clean(res, f"{what} {argv!r}")
        if path is None:
            counts["argv"][res.returncode] += 1
            if res.returncode == 2:
                assert one_line(res.stderr), f"{what} {argv!r}: {res.stderr!r}"
            continue
        try:
            m, py = read_measurements(path, ROBOT), None
        except DataFileError as e:
            m, py = None, str(e)
        if py is not None:
            assert (res.returncode, res.stderr) == (2, py + "\n"), f"{what}: {py}"
            counts["rejected"] += "--check" in argv
        elif "--check" in argv:
            assert res.returncode == 0, f"{what}: {res.stderr}"
            assert res.stdout.splitlines() == listing(m), what
            counts["accepted"] += 1
        else:
            assert res.returncode in (0, 1), f"{what}: {res.stderr}"
    # the mutations reach both sides of the contract, and the command lines all three exits
    assert counts["accepted"] >= 20 and counts["rejected"] >= 100, counts
    assert min(counts["argv"].values()) >= 5, counts
    print(f"fuzz: {len(jobs)} runs: {counts}")


def test_extreme_weight_ratios(tmp_path):
    """Seeded weights of 10^-300 .. 10^300 on the 32 grid MRPs, both engines: the same status
    and estimate, and a converged one with every per-record residual finite. A relative weight
    sqrt(w / wmax) underflowed to 0 beyond a ratio of 1e308: the C engine reported converged
    with NaN residuals, the Python one no_convergence ("no step decreased the residual")."""
    import math

    from mrpgen import calibrate as cal
    from mrpgen.package import load_package

    pkg = load_package(ROOT / "generated" / "fourrpr")
    lines = (ROOT / "tests" / "fuzz" / "mrp_grid.csv").read_text().strip().split("\n")
    rng = random.Random(SEED)
    for case in range(3):
        exps = [300, -300] + [rng.choice([-300, -200, 0, 200, 300]) for _ in lines[3:]]
        path = tmp_path / f"w{case}.csv"
        path.write_text("\n".join([lines[0] + ",weight"] + [
            f"{ln},1e{e}" for ln, e in zip(lines[1:], exps)]) + "\n")
        out = {e: cal.run(ROBOT, pkg, str(path), engine=e, max_iter=10) for e in ("python", "c")}
        py, c = out["python"], out["c"]
        assert py["status"] == c["status"] == "converged", (case, py["status"], c["status"])
        for res in (py, c):
            bad = [r for r in res["record_residuals"] if not math.isfinite(r["residual"])]
            assert not bad, (case, res["engine"], bad[:2])
        for name, value in py["parameters"].items():
            assert abs(value - c["parameters"][name]) <= 1e-12, (case, name)
