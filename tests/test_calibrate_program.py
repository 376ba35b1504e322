"""The standalone C calibration program generated beside the library (<robot>_calibrate)."""

from __future__ import annotations

import subprocess

import numpy as np
import pytest
from programs import CC, build_program, check_clean, run_program
from test_calibration import PKG, TRUE, exact_records

pytestmark = pytest.mark.skipif(CC is None, reason="no C compiler")


@pytest.fixture(scope="module", params=["strict", "sanitized"])
def program(request):
    return build_program("fourrpr", sanitized=request.param == "sanitized")


def write_csv(path, schemes, readings, extra_column=True):
    names = PKG.ACTUATORS
    with open(path, "w") as f:
        f.write("locked,driver,passive," + ",".join(names) + (",comment" if extra_column else "")
                + "\n")
        for s, t in zip(schemes, readings, strict=True):
            sc = PKG.SCHEMES[s]
            f.write(f"{'+'.join(names[i] for i in reversed(sc.locked))},{names[sc.driver]},"
                    f"{names[sc.passive[0]]}," + ",".join(repr(float(v)) for v in t)
                    + (",x" if extra_column else "") + "\n")


def test_program_recovers_the_true_geometry(program, tmp_path):
    schemes, readings = exact_records(TRUE)
    write_csv(tmp_path / "m.csv", schemes, readings)
    res = subprocess.run([str(program), str(tmp_path / "m.csv")], capture_output=True, text=True)
    assert res.returncode == 0, res.stderr
    lines = res.stdout.strip().splitlines()
    assert lines[0] == "parameter,estimate,sigma,calibrated"
    est = np.array([float(line.split(",")[1]) for line in lines[1:]])
    assert np.abs(est - TRUE).max() < 1e-12
    assert "5 parameters from 32 MRPs" in res.stderr


# the messages are those of mrpgen.data.read_measurements (tests/test_csv_contract.py checks
# the two readers against each other); they replaced the program's own wording
@pytest.mark.parametrize("body,fragment", [
    ("theta1+theta4,theta3,theta2,0.3,abc,0.2,0.3", "column theta2: not a number 'abc'"),
    ("theta1+theta5,theta3,theta2,0.3,0.3,0.2,0.3", "column locked: unknown actuator 'theta5'"),
    ("theta1,theta3,theta2,0.3,0.3,0.2,0.3",
     "column locked: expected 2 actuator names joined by '+' (dof - 1), got 1 in 'theta1'"),
    ("theta1+theta4,theta4,theta2,0.3,0.3,0.2,0.3", "column driver: 'theta4' is locked"),
    ("theta1+theta4,theta3,theta2,0.3,0.3,0.2", "expected 7 fields as in the header, got 6"),
    ("theta1+theta4,theta3,theta2,0.3,nan,0.2,0.3", "column theta2: not a finite number 'nan'"),
    ("theta1+theta4+,theta3,theta2,0.3,0.3,0.2,0.3",
     "column locked: empty actuator name in 'theta1+theta4+'"),
])
def test_program_rejects_bad_rows(program, tmp_path, body, fragment):
    path = tmp_path / "bad.csv"
    path.write_text("locked,driver,passive,theta1,theta2,theta3,theta4\n" + body + "\n")
    res = subprocess.run([str(program), str(path)], capture_output=True, text=True)
    assert res.returncode == 2
    assert res.stderr.strip().splitlines() == [res.stderr.strip()]
    assert res.stderr.startswith(f"{path}:2: ") and fragment in res.stderr


def test_program_names_rank_deficiency(program, tmp_path):
    schemes, readings = exact_records(TRUE, 2)
    write_csv(tmp_path / "few.csv", schemes[:3], readings[:3], extra_column=False)
    res = subprocess.run([str(program), str(tmp_path / "few.csv")], capture_output=True,
                         text=True)
    assert res.returncode == 1 and "rank_deficient" in res.stderr and "L1" in res.stderr


def test_program_names_excluded_records_by_line(program, tmp_path):
    """A record with no model MRP near its readings is reported with its CSV line (blank lines
    and a quoted two-line note before it count), not with its record index."""
    schemes, readings = exact_records(TRUE)
    write_csv(tmp_path / "m.csv", schemes, readings)
    lines = (tmp_path / "m.csv").read_text().splitlines()
    lines[1] = lines[1].replace(",x", ',"two\nlines"')
    lines.insert(5, "")
    lines.insert(9, "theta1+theta4,theta3,theta2,0.3,0.7,0.1,0.3,far")  # line 10
    (tmp_path / "m.csv").write_text("\n".join(lines) + "\n")
    res = run_program(program, str(tmp_path / "m.csv"))
    check_clean(res, "excluded")
    excluded = [x for x in res.stderr.splitlines() if "excluded" in x]
    assert excluded == [f"{tmp_path / 'm.csv'}:11: excluded: no model MRP near the readings "
                        "(mrp_not_found)"], res.stderr
    assert res.returncode == 0 and "5 parameters from 32 MRPs" in res.stderr


def test_program_check_lists_the_records(program, tmp_path):
    path = tmp_path / "m.csv"
    path.write_text("\ufeffnote,locked,driver,passive,theta1,theta2,theta3,theta4,dx,weight\r\n"
                    "\r\n"
                    'a,"theta4 + theta1",theta3,theta2,0.32016,0.24051, 0.25425 ,.5,1e-05,\r\n'
                    "b,theta1+theta4,theta2,theta3,-0,2.,1E+2,1e-400,,2.5\r\n", encoding="utf-8")
    res = run_program(program, str(path), "--check")
    check_clean(res, "check")
    assert res.returncode == 0 and res.stderr == f"{path}: 2 records, valid\n"
    assert res.stdout.splitlines() == [
        "line,locked,driver,passive,theta1,theta2,theta3,theta4,dx,weight",
        "3,theta1+theta4,theta3,theta2,0.32016,0.24051,0.25424999999999998,0.5,"
        "1.0000000000000001e-05,1",
        "4,theta1+theta4,theta2,theta3,-0,2,100,0,,2.5"]


NAMES = "L1, L4, LH, LV, k"


@pytest.mark.parametrize("args,message", [
    ([], "usage: fourrpr_calibrate measurements.csv [--use-driver] [--calibrate NAME,...] "
         "[--max-iter N] [--check]"),
    (["--max-iter", "2147483647"], "fourrpr_calibrate: --max-iter: expected an integer from 0 "
                                   "to 1000, got '2147483647'"),
    (["--max-iter", "-1"], "fourrpr_calibrate: --max-iter: expected an integer from 0 to 1000, "
                           "got '-1'"),
    (["--max-iter", "1001"], "fourrpr_calibrate: --max-iter: expected an integer from 0 to "
                             "1000, got '1001'"),
    (["--max-iter", "99999999999999999999999"], "fourrpr_calibrate: --max-iter: expected an "
     "integer from 0 to 1000, got '99999999999999999999999'"),
    (["--max-iter", "5x"], "fourrpr_calibrate: --max-iter: expected an integer from 0 to 1000, "
                           "got '5x'"),
    (["--max-iter", " 5"], "fourrpr_calibrate: --max-iter: expected an integer from 0 to 1000, "
                           "got ' 5'"),
    (["--max-iter="], "fourrpr_calibrate: --max-iter: expected an integer from 0 to 1000, "
                      "got ''"),
    (["--max-iter"], "fourrpr_calibrate: option --max-iter needs a value"),
    (["--calibrate"], "fourrpr_calibrate: option --calibrate needs a value"),
    (["--max-iter", "5", "--max-iter=6"], "fourrpr_calibrate: option --max-iter given twice"),
    (["--use-driver", "--use-driver"], "fourrpr_calibrate: option --use-driver given twice"),
    (["--calibrate", "L1", "--calibrate", "L4"],
     "fourrpr_calibrate: option --calibrate given twice"),
    (["--check=yes"], "fourrpr_calibrate: option --check takes no value"),
    (["--max_iter", "5"], "fourrpr_calibrate: unknown option '--max_iter' (options: "
     "--use-driver, --calibrate NAME,..., --max-iter N, --check, --help)"),
    (["-x"], "fourrpr_calibrate: unknown option '-x' (options: --use-driver, --calibrate "
     "NAME,..., --max-iter N, --check, --help)"),
    (["--bad\nname"], "fourrpr_calibrate: unknown option '--bad\\nname' (options: "
     "--use-driver, --calibrate NAME,..., --max-iter N, --check, --help)"),
    (["--calibrate", "L1,X"], f"fourrpr_calibrate: --calibrate: unknown parameter 'X' "
                              f"(parameters: {NAMES})"),
    (["--calibrate", "L1, L4"], f"fourrpr_calibrate: --calibrate: unknown parameter ' L4' "
                                f"(parameters: {NAMES})"),
    (["--calibrate", "L1,,L4"], "fourrpr_calibrate: --calibrate: empty parameter name in "
                                "'L1,,L4'"),
    (["--calibrate", "L1,"], "fourrpr_calibrate: --calibrate: empty parameter name in 'L1,'"),
    (["--calibrate", ""], "fourrpr_calibrate: --calibrate: empty parameter name in ''"),
    (["--calibrate", "L1,k,L1"], "fourrpr_calibrate: --calibrate: parameter 'L1' is listed "
                                 "twice"),
    (["other.csv"], "fourrpr_calibrate: more than one measurement file: '{path}' and "
                    "'other.csv'"),
    ([""], "fourrpr_calibrate: empty measurement file name"),
])
def test_program_checks_its_arguments(program, tmp_path, args, message):
    """Every bad command line: exit 2 and one line naming the problem, before the file is read."""
    path = tmp_path / "m.csv"
    path.write_text("locked,driver,passive,theta1,theta2,theta3,theta4\n"
                    "theta1+theta4,theta3,theta2,0.32016,0.24051,0.25425,0.32016\n")
    res = run_program(program, *([str(path)] if args != [] else []), *args)
    check_clean(res, str(args))
    assert res.returncode == 2
    assert res.stderr == message.replace("{path}", str(path)) + "\n"
    assert res.stdout == ""


def test_program_arguments_in_range_are_accepted(program, tmp_path):
    schemes, readings = exact_records(TRUE, 2)
    write_csv(tmp_path / "m.csv", schemes, readings)
    for args in (["--max-iter", "1000"], ["--max-iter=1"], ["--max-iter", "+3", "--use-driver"],
                 ["--calibrate=L1,L4", "--", str(tmp_path / "m.csv")]):
        res = run_program(program, *(args if "--" in args else [str(tmp_path / "m.csv"), *args]))
        check_clean(res, str(args))
        assert res.returncode in (0, 1), res.stderr
        assert "parameter,estimate" in res.stdout or "calibration failed" in res.stderr
    res = run_program(program, "--help")
    assert res.returncode == 0 and res.stdout.startswith("usage: fourrpr_calibrate ")


def _estimate(program, path):
    res = run_program(program, str(path))
    check_clean(res, "weights")
    assert res.returncode == 0, res.stderr
    return np.array([float(line.split(",")[1]) for line in res.stdout.strip().splitlines()[1:]])


def test_program_weight_is_a_repeated_record(program, tmp_path):
    """Least squares: an integer weight w on a record is that record given w times. The
    program on noisy records with a weight column (1..3) against the program on the same
    records repeated, without one; the unweighted estimate differs."""
    schemes, readings = exact_records(TRUE)
    rng = np.random.default_rng(21)
    readings = readings + 1e-5 * rng.standard_normal(readings.shape)
    w = rng.integers(1, 4, len(schemes))
    names = PKG.ACTUATORS

    def row(s, t):
        sc = PKG.SCHEMES[s]
        return (f"{'+'.join(names[i] for i in sc.locked)},{names[sc.driver]},"
                f"{names[sc.passive[0]]}," + ",".join(repr(float(v)) for v in t))

    head = "locked,driver,passive," + ",".join(names)
    weighted, repeated = tmp_path / "weighted.csv", tmp_path / "repeated.csv"
    weighted.write_text(head + ",weight\n" + "".join(
        f"{row(s, t)},{int(c)}\n" for s, t, c in zip(schemes, readings, w)))
    repeated.write_text(head + "\n" + "".join(
        f"{row(s, t)}\n" * int(c) for s, t, c in zip(schemes, readings, w)))
    write_csv(tmp_path / "plain.csv", schemes, readings)
    a, b = _estimate(program, weighted), _estimate(program, repeated)
    plain = _estimate(program, tmp_path / "plain.csv")
    assert np.abs(a - b).max() < 1e-10, a - b
    assert np.abs(a - plain).max() > 1e-7  # the check has teeth: the weights matter


def test_program_max_iter_0_is_the_python_drivers(program, tmp_path):
    """``--max-iter 0`` (refused by the program, accepted by ``mrpgen calibrate``): both
    evaluate at the start parameters without a step and end not converged, exit 1."""
    import json

    from test_cli import mrpgen

    schemes, readings = exact_records(TRUE, 2)
    write_csv(tmp_path / "m.csv", schemes, readings)
    res = run_program(program, str(tmp_path / "m.csv"), "--max-iter", "0")
    check_clean(res, "--max-iter 0")
    assert res.returncode == 1 and res.stdout == "", res.stderr
    assert res.stderr == f"{tmp_path / 'm.csv'}: calibration failed: no_convergence\n"
    py = mrpgen("calibrate", "robots/4rpr.yaml", str(tmp_path / "m.csv"), "--max-iter", "0",
                "--json", "--no-outlier-test")
    out = json.loads(py.stdout)
    assert py.returncode == 1 and out["status"] == "no_convergence", py.stderr
    assert [h["iteration"] for h in out["iterations"]] == [0]
    assert out["parameters"] == dict(zip(PKG.PARAMETERS, map(float, PKG.NOMINAL)))
