"""The measurement data contract (docs/data-format.md): good files read exactly, bad ones fail
with one line naming the file, the line and the column.

Each file in tests/bad_data/ is a 4RPR measurement file with one defect. The table gives, per
file, the line and the column the message must name (None when there is none) and a fragment
of the problem text.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from mrpgen.data import (
    DataFileError,
    Measurements,
    SchemeError,
    read_measurements,
    scheme_of,
    write_measurements,
)
from mrpgen.description import load
from mrpgen.errors import MrpgenError
from mrpgen.model.schemes import enumerate_schemes

HERE = Path(__file__).parent
BAD = HERE / "bad_data"
ROOT = HERE.parent

HEADER = "locked,driver,passive,theta1,theta2,theta3,theta4"
ROW_A = "theta1+theta4,theta3,theta2,0.32016,0.24051,0.25425,0.32016"  # lock 1+4, drive 3, watch 2
ROW_B = "theta1+theta4,theta2,theta3,0.34828,0.25821,0.21235,0.31828"  # the reverse scheme

CASES = [
    # the file as a whole
    ("no_such_file.csv", None, None, "no such file"),
    ("empty.csv", None, None, "empty file (expected a header row: locked,driver,passive,theta1"),
    ("header_only.csv", None, None, "no records (only a header)"),
    ("not_utf8.csv", 3, None, "not UTF-8 text (byte 0xe9"),
    ("unclosed_quote.csv", 2, None, "malformed CSV"),
    # the header
    ("missing_column.csv", 1, "theta3", "required column is missing"),
    ("duplicate_column.csv", 1, "theta2", "duplicate column (fields 5 and 7)"),
    ("empty_header_field.csv", 1, None, "header field 8 is empty"),
    # row shape
    ("wrong_field_count.csv", 3, None, "expected 8 fields as in the header, got 7"),
    ("too_many_fields.csv", 3, None, "expected 8 fields as in the header, got 9"),
    ("semicolon.csv", 2, None, "expected 8 fields as in the header, got 5"),
    # the scheme
    ("unknown_locked.csv", 3, "locked",
     "unknown actuator 'theta9' (actuators: theta1, theta2, theta3, theta4)"),
    ("unknown_driver.csv", 4, "driver", "unknown actuator 'theta5'"),
    ("unknown_passive.csv", 2, "passive", "unknown actuator 'Theta2'"),
    ("lock_too_small.csv", 2, "locked", "expected 2 actuator names joined by '+' (dof - 1), "
     "got 1 in 'theta1'"),
    ("lock_too_large.csv", 2, "locked", "got 3 in 'theta1+theta2+theta4'"),
    ("lock_empty.csv", 2, "locked", "expected 2 actuator names joined by '+' (dof - 1), got 0"),
    ("lock_duplicate.csv", 2, "locked", "actuator 'theta1' is listed twice"),
    ("driver_locked.csv", 3, "driver", "'theta1' is locked"),
    ("passive_locked.csv", 2, "passive", "'theta4' is locked"),
    ("passive_is_driver.csv", 2, "passive", "'theta3' is the driver"),
    ("passive_empty.csv", 2, "passive", "empty (expected an actuator name)"),
    # readings and optional columns
    ("reading_empty.csv", 3, "theta3", "empty (expected a number)"),
    ("reading_not_number.csv", 7, "theta3", "not a number 'abc'"),
    ("reading_nan.csv", 2, "theta2", "not a finite number 'NaN'"),
    ("reading_inf.csv", 2, "theta1", "not a finite number '-inf'"),
    ("reading_overflow.csv", 2, "theta4", "not a finite number '1e999'"),
    ("reading_underscore.csv", 2, "theta4", "not a number '0.32_016'"),
    ("dx_negative.csv", 3, "dx", "negative resolution -1e-05"),
    ("weight_zero.csv", 3, "weight", "must be > 0, got 0"),  # the text as written
    ("weight_negative.csv", 2, "weight", "must be > 0, got -1"),
    ("weight_not_number.csv", 2, "weight", "not a number 'heavy'"),
    # line numbers count physical lines: CRLF, a quoted two-line field, a blank line
    ("multiline_crlf.csv", 6, "dx", "not a number 'x'"),
]


@pytest.fixture(scope="module")
def robot():
    return load(ROOT / "robots" / "4rpr.yaml")


def write(tmp_path: Path, *lines: str, name: str = "mrp.csv") -> Path:
    p = tmp_path / name
    p.write_text("\n".join(lines) + "\n", encoding="utf-8")
    return p


def test_every_bad_file_is_in_the_table():
    listed = {c[0] for c in CASES} - {"no_such_file.csv"}
    assert listed == {p.name for p in BAD.glob("*.csv")}
    assert len(listed) >= 14


@pytest.mark.parametrize("name, line, column, fragment", CASES, ids=[c[0] for c in CASES])
def test_bad_data(robot, name, line, column, fragment):
    path = BAD / name
    with pytest.raises(DataFileError) as info:
        read_measurements(path, robot)
    err = info.value
    msg = str(err)
    assert isinstance(err, MrpgenError)
    assert "\n" not in msg and "\r" not in msg
    assert (err.row, err.column) == (line, column), msg
    prefix = f"{path}:{line}: " if line is not None else f"{path}: "
    assert msg.startswith(prefix), msg
    if column is not None:
        assert msg.startswith(f"{prefix}column {column}: "), msg
    assert fragment in msg, msg


def test_error_format():
    e = DataFileError("mrp.csv", 7, "theta3", "not a number 'abc'")
    assert str(e) == "mrp.csv:7: column theta3: not a number 'abc'"
    assert str(DataFileError("mrp.csv", None, None, "no such file")) == "mrp.csv: no such file"


def test_minimal_file(robot, tmp_path):
    m = read_measurements(write(tmp_path, HEADER, ROW_A, ROW_B), robot)
    schemes = enumerate_schemes(robot.m, robot.dof)
    assert isinstance(m, Measurements) and len(m) == 2
    a, b = (schemes[i] for i in m.schemes)
    assert (a.locked, a.driver, a.passive[m.passive[0]]) == ((0, 3), 2, 1)
    assert (b.locked, b.driver, b.passive[m.passive[1]]) == ((0, 3), 1, 2)
    np.testing.assert_array_equal(m.readings[0], [0.32016, 0.24051, 0.25425, 0.32016])
    np.testing.assert_array_equal(m.weights, [1.0, 1.0])
    assert np.isnan(m.dx).all()
    assert m.rows == (2, 3) and m.ignored_columns == ()
    assert m.path == str(tmp_path / "mrp.csv")
    with pytest.raises(ValueError):
        m.readings[0, 0] = 1.0  # read-only


def test_round_trip_is_exact(robot, tmp_path):
    rng = np.random.default_rng(3)
    n = 40
    schemes = rng.integers(0, len(enumerate_schemes(robot.m, robot.dof)), n)
    passive = np.zeros(n, dtype=int)  # rho = 1
    readings = rng.uniform(0.02, 0.75, (n, robot.m))
    readings[0] = [0.1, 1 / 3, 2.0**-40, 0.75 - 1e-16]
    dx = np.where(rng.uniform(size=n) < 0.3, np.nan, 10.0 ** -rng.integers(3, 7, n))
    weights = rng.uniform(0.1, 10.0, n)
    path = tmp_path / "round.csv"
    write_measurements(path, robot, schemes, passive, readings, dx=dx, weights=weights)
    m = read_measurements(path, robot)
    np.testing.assert_array_equal(m.schemes, schemes)
    np.testing.assert_array_equal(m.passive, passive)
    assert np.array_equal(m.readings, readings)  # bit-exact, not allclose
    assert np.array_equal(m.dx, dx, equal_nan=True)
    assert np.array_equal(m.weights, weights)
    assert m.rows == tuple(range(2, n + 2))
    # and without the optional columns
    write_measurements(path, robot, schemes, passive, readings)
    m2 = read_measurements(path, robot)
    assert np.array_equal(m2.readings, readings) and np.isnan(m2.dx).all()
    assert (m2.weights == 1).all()
    assert path.read_text().splitlines()[0] == HEADER


def test_writer_rejects_what_the_reader_would(robot, tmp_path):
    p = tmp_path / "w.csv"
    ok = np.full((1, 4), 0.3)
    with pytest.raises(ValueError):
        write_measurements(p, robot, [12], [0], ok)
    with pytest.raises(ValueError):
        write_measurements(p, robot, [0], [1], ok)
    with pytest.raises(ValueError):
        write_measurements(p, robot, [0], [0], ok * np.nan)
    with pytest.raises(ValueError):
        write_measurements(p, robot, [0], [0], ok, weights=[0.0])
    with pytest.raises(ValueError):
        write_measurements(p, robot, [0], [0], ok, dx=[-1.0])


def test_column_order_does_not_matter(robot, tmp_path):
    ref = read_measurements(write(tmp_path, HEADER + ",dx", ROW_A + ",1e-05",
                                  ROW_B + ",2e-05"), robot)
    cols = (HEADER + ",dx").split(",")
    order = [7, 6, 2, 4, 0, 3, 1, 5]
    lines = [",".join(cols[j] for j in order)]
    for row in (ROW_A + ",1e-05", ROW_B + ",2e-05"):
        f = row.split(",")
        lines.append(",".join(f[j] for j in order))
    m = read_measurements(write(tmp_path, *lines, name="shuffled.csv"), robot)
    for field in ("schemes", "passive", "readings", "weights", "dx"):
        assert np.array_equal(getattr(m, field), getattr(ref, field)), field


def test_extra_columns_are_ignored_and_reported(robot, tmp_path):
    m = read_measurements(write(tmp_path, "note," + HEADER + ",x,temperature",
                                "first," + ROW_A + ",0.2,21.5", "," + ROW_B + ",not a pose,"),
                          robot)
    assert m.ignored_columns == ("note", "x", "temperature")
    assert len(m) == 2


def test_lock_order_and_whitespace_do_not_matter(robot, tmp_path):
    a = read_measurements(write(tmp_path, HEADER, ROW_A), robot)
    b = read_measurements(write(tmp_path, HEADER, ROW_A.replace("theta1+theta4",
                                                                " theta4 + theta1 "),
                                name="b.csv"), robot)
    assert a.schemes[0] == b.schemes[0] and a.passive[0] == b.passive[0]


def test_utf8_bom_and_crlf_are_accepted(robot, tmp_path):
    p = tmp_path / "excel.csv"
    p.write_bytes(b"\xef\xbb\xbf" + f"{HEADER}\r\n{ROW_A}\r\n".encode())
    assert read_measurements(p, robot).rows == (2,)


def test_scheme_of(robot):
    schemes = enumerate_schemes(robot.m, robot.dof)
    idx, k = scheme_of(robot, "theta4+theta1", "theta3", "theta2")
    assert (schemes[idx].locked, schemes[idx].driver, schemes[idx].passive[k]) == ((0, 3), 2, 1)
    assert scheme_of(robot, ["theta1", "theta4"], "theta3", "theta2") == (idx, k)
    for s in schemes:
        names = robot.actuator_names
        assert scheme_of(robot, [names[i] for i in s.locked], names[s.driver],
                         names[s.passive[0]]) == (s.index, 0)
    with pytest.raises(SchemeError, match="column driver: 'theta1' is locked"):
        scheme_of(robot, "theta1+theta4", "theta1", "theta2")
