"""One CSV contract (docs/data-format.md): the generated C program (``fourrpr_calibrate``,
sanitized build) and the Python reader (``mrpgen.data.read_measurements``, and ``mrpgen
calibrate`` on the command line) accept and reject exactly the same files, with the same
message, naming the same CSV line.

Every entry of CASES is a file and what both readers must make of it: ``Ok(lines)``, the line
numbers of its records (the values read are compared too, through the program's ``--check``
listing), or ``Bad(line, message)``, the exact message (``path:LINE: message``, or
``path: message`` when ``line`` is None).
"""

from __future__ import annotations

import json
import os
from typing import NamedTuple

import numpy as np
import pytest
from conftest import ROOT
from programs import CC, build_program, check_clean, run_program

from mrpgen import cli
from mrpgen.data import (
    MAX_COLUMNS,
    MAX_RECORD_BYTES,
    MAX_RECORDS,
    DataFileError,
    read_measurements,
)
from mrpgen.description import load
from mrpgen.model.schemes import enumerate_schemes

pytestmark = pytest.mark.skipif(CC is None, reason="no C compiler")
ROBOT = load(ROOT / "robots" / "4rpr.yaml")
NAMES = ROBOT.actuator_names
ACTUATORS = "(actuators: theta1, theta2, theta3, theta4)"
HEADER = "locked,driver,passive,theta1,theta2,theta3,theta4"
A = "theta1+theta4,theta3,theta2,0.32016,0.24051,0.25425,0.32016"  # lock 1+4, drive 3, watch 2
B = "theta1+theta4,theta2,theta3,0.34828,0.25821,0.21235,0.31828"  # the reverse scheme
BOM = b"\xef\xbb\xbf"
TOO_LONG = f"line too long (a record may hold at most {MAX_RECORD_BYTES} bytes)"


class Ok(NamedTuple):
    lines: tuple[int, ...]


class Bad(NamedTuple):
    line: int | None
    message: str


def text(*rows: str, end: str = "\n") -> bytes:
    return "".join(r + end for r in rows).encode()


def row(**fields: str) -> str:
    """Record A with some fields replaced (keys: locked, driver, passive, theta1..theta4)."""
    values = dict(zip(HEADER.split(","), A.split(",")))
    values.update(fields)
    return ",".join(values.values())


def latin1(data: bytes) -> bytes:
    """`data` with its UTF-8 e-acute turned into the Latin-1 byte 0xe9 (not UTF-8)."""
    return data.replace("é".encode(), b"\xe9")


def _cases() -> list[tuple[str, bytes, Ok | Bad]]:
    c: list[tuple[str, bytes, Ok | Bad]] = []

    def ok(name, data, rows):
        c.append((name, data, Ok(tuple(rows))))

    def bad(name, data, line, message):
        c.append((name, data, Bad(line, message)))

    def bad_v(name, column, value, message):
        """Record A with `column` (an optional column is appended) set to `value`: line 2."""
        if column in HEADER.split(","):
            data = text(HEADER, row(**{column: value}))
        else:
            data = text(f"{HEADER},{column}", f"{A},{value}")
        bad(name, data, 2, message)

    # ---- accepted: the file's shape
    ok("plain", text(HEADER, A, B), [2, 3])
    ok("bom", BOM + text(HEADER, A, B), [2, 3])
    ok("crlf", text(HEADER, A, B, end="\r\n"), [2, 3])
    ok("bom_crlf", BOM + text(HEADER, A, B, end="\r\n"), [2, 3])
    ok("mixed_line_endings", text(HEADER) + text(A, end="\r\n") + text(B), [2, 3])
    ok("no_final_newline", text(HEADER, A) + B.encode(), [2, 3])
    ok("blank_lines", text(HEADER, "", A, "   ", "\t", B, "", ""), [3, 6])
    ok("leading_blank_lines", text("", "  ", "\t", HEADER, A), [5])
    ok("bom_then_blank_lines", BOM + text("", HEADER, A, end="\r\n"), [3])
    ok("spaces_around_fields", text(" locked , driver,passive\t,theta1 ,theta2, theta3,theta4",
                                    " theta4 + theta1 ,\ttheta3 , theta2,0.3 , 0.24,\t0.25,0.3 "),
       [2])
    ok("quoted_fields", text('"locked","driver",passive,"theta1",theta2,theta3,theta4,note',
                             '"theta1+theta4","theta3",theta2," 0.3 ",0.24,0.25,0.3,'
                             '"a, ""quoted"" note"'), [2])
    ok("quoted_spaces_outside", text(HEADER + ",note", row(locked=' "theta1+theta4" ')
                                     + ',  "x"  '), [2])
    ok("quoted_line_breaks", text(HEADER + ",note", A + ',"first\nsecond', '', 'third"', B + ",x"),
       [2, 6])
    ok("quoted_line_breaks_crlf", text(HEADER + ",note", A + ',"one', 'two"', B + ',""',
                                       end="\r\n"), [2, 4])
    ok("quoted_empty_optional", text(HEADER + ",dx,weight", A + ',"",""'), [2])
    ok("extra_columns_unicode", text("note,température," + HEADER + ",θ",
                                     "café,21.5," + A + ",π ≈ 3.14"), [2])
    ok("bom_character_inside", text(HEADER + ",note", A + ",\ufeffx"), [2])
    ok("reordered_columns", text("theta4,dx,passive,theta1,weight,driver,theta3,locked,theta2",
                                 "0.3,1e-05,theta2,0.3,2,theta3,0.25,theta4+theta1,0.24"), [2])
    ok("optional_empty", text(HEADER + ",dx,weight", A + ",,", B + ", , "), [2, 3])
    ok("numbers", text(HEADER + ",dx,weight",
                       row(theta1=".5", theta2="2.", theta3="1E+2", theta4="-0") + ",0,1e-3",
                       row(theta1="+0.25", theta2="1e-400", theta3="0.3200000000000000000001",
                           theta4="-1.5e-3") + ",-0,1e300",
                       row(theta1="2.4703282292062328e-324", theta2="1.7976931348623157e308",
                           theta3="000.1", theta4="1.e1") + ",4.9e-324,0.5"), [2, 3, 4])
    ok("columns_300", text(HEADER + "".join(f",c{i}" for i in range(293)),
                           A + ",x" * 293), [2])
    ok("columns_at_limit", text(HEADER + "".join(f",c{i}" for i in range(MAX_COLUMNS - 7)),
                                A + "," * (MAX_COLUMNS - 7)), [2])
    ok("long_header", text(HEADER + ",n" + "x" * 200_000, A + ",y"), [2])
    long_note = "z" * (MAX_RECORD_BYTES - len(A) - 1)
    ok("record_at_limit", text(HEADER + ",note", A + "," + long_note), [2])
    ok("record_at_limit_crlf", text(HEADER + ",note", A + "," + long_note[1:], end="\r\n"), [2])
    ok("many_records", text(HEADER, *[A] * 5000), range(2, 5002))

    # ---- rejected: the file as a whole
    empty = "empty file (expected a header row: locked,driver,passive,theta1,theta2,theta3,theta4)"
    bad("empty", b"", None, empty)
    bad("only_bom", BOM, None, empty)
    bad("only_blank_lines", text("", "  ", "\t", end="\r\n"), None, empty)
    bad("header_only", text(HEADER), None, "no records (only a header)")
    bad("header_then_blank", text(HEADER, "", " "), None, "no records (only a header)")

    # ---- rejected: text and CSV syntax, on the physical line of the offending byte
    data = latin1(text(HEADER + ",note", A + ",ok", B + ",opérateur"))
    at = data.index(0xE9)
    bad("not_utf8_latin1", data, 3, f"not UTF-8 text (byte 0xe9 at offset {at})")
    data = latin1(text(HEADER.replace("theta1", "théta1"), A))
    bad("not_utf8_header", data, 1, "not UTF-8 text (byte 0xe9 at offset 24)")
    for name, seq in (("overlong", b"\xc0\xaf"), ("surrogate", b"\xed\xa0\x80"),
                      ("beyond_unicode", b"\xf4\x90\x80\x80"), ("lone_continuation", b"\x80"),
                      ("bad_continuation", b"\xe2\x28\xa1"), ("invalid_byte", b"\xff")):
        data = text(HEADER + ",note") + A.encode() + b",x" + seq + b"y\n"
        bad(f"not_utf8_{name}", data, 2,
            f"not UTF-8 text (byte 0x{seq[0]:02x} at offset {data.index(seq)})")
    data = text(HEADER + ",note") + (A + ",x").encode() + b"\xe2\x82"
    bad("not_utf8_cut_at_end", data, 2, f"not UTF-8 text (byte 0xe2 at offset {len(data) - 2})")
    data = text(HEADER, A) + b"\xef\xbb\xbf\xef\xbb"
    bad("bom_truncated_later", data, 3, f"not UTF-8 text (byte 0xef at offset {len(data) - 2})")
    data = text(HEADER + ",note", A + ",a\0b")
    bad("nul_byte", data, 2, f"not text: NUL byte at offset {data.index(0)}")
    data = text(HEADER, A, end="\r")
    bad("old_mac_line_endings", data, 1, f"carriage return without a line feed at offset "
        f"{len(HEADER)} (line endings must be LF or CRLF)")
    data = text(HEADER + ",note", A + ",a\rb")
    bad("carriage_return_in_field", data, 2, f"carriage return without a line feed at offset "
        f"{data.index(13)} (line endings must be LF or CRLF)")
    data = text(HEADER) + A.encode() + b"\r"
    bad("carriage_return_at_end", data, 2, f"carriage return without a line feed at offset "
        f"{len(data) - 1} (line endings must be LF or CRLF)")
    bad("unclosed_quote", text(HEADER + ",note", A + ',"unclosed'), 2,
        "malformed CSV: unclosed quote")
    bad("unclosed_quote_spanning", text(HEADER + ",note", A + ",x", B + ',"one', "two", "three"),
        3, "malformed CSV: unclosed quote")
    bad("text_after_quote", text(HEADER + ",note", A + ',"a"b'), 2,
        "malformed CSV: text after the closing quote of a field")
    bad("quote_inside_field", text(HEADER + ",note", A + ',say "hi"'), 2,
        "malformed CSV: quote inside an unquoted field (quote the whole field)")
    bad("quote_inside_header", text(HEADER + ',no"te', A + ",x"), 1,
        "malformed CSV: quote inside an unquoted field (quote the whole field)")
    bad("syntax_before_encoding_of_later_line", text(HEADER + ",note", A + ',"a"b')
        + b"\xff\n", 2, "malformed CSV: text after the closing quote of a field")

    # ---- rejected: sizes
    bad("too_many_columns", text(HEADER + "".join(f",c{i}" for i in range(MAX_COLUMNS - 6)),
                                 A + "," * (MAX_COLUMNS - 6)), 1,
        f"too many columns ({MAX_COLUMNS + 1}; the limit is {MAX_COLUMNS})")
    bad("header_too_long", text(HEADER + ",n" + "x" * MAX_RECORD_BYTES, A + ",y"), 1, TOO_LONG)
    bad("record_too_long", text(HEADER + ",note", A + "," + long_note + "z"), 2, TOO_LONG)
    bad("record_too_long_crlf", text(HEADER + ",note", A + "," + long_note, end="\r\n"), 2,
        TOO_LONG)
    data = text(HEADER + ",note", A + ',"' + long_note[:600_000], long_note[:500_000] + '"')
    bad("quoted_record_too_long", data, 3, TOO_LONG)
    data = text(HEADER + ",note", A + ',"' + long_note[:-1], 'x"')  # MAX bytes + its line break
    bad("quoted_record_too_long_by_a_line_break", data, 3, TOO_LONG)
    data = text(HEADER + ",note", A + ',"' + long_note[:-2], "", 'x"')
    bad("quoted_record_too_long_by_line_breaks", data, 4, TOO_LONG)
    data = text(HEADER + ",note", A + "," + long_note[:-1] + "é")  # é's 2nd byte is beyond
    bad("character_cut_by_the_limit", data, 2, TOO_LONG)
    data = latin1(text(HEADER + ",note", A + "," + long_note[:-1] + "é"))
    bad("bad_byte_at_the_limit", data, 2, f"not UTF-8 text (byte 0xe9 at offset {len(data) - 2})")
    data = latin1(text(HEADER + ",note", A + "," + long_note + "é"))
    bad("bad_byte_beyond_the_limit", data, 2, TOO_LONG)
    bad("too_many_records", text(HEADER, *[A] * (MAX_RECORDS + 1)), MAX_RECORDS + 2,
        f"too many records (the limit is {MAX_RECORDS})")

    # ---- rejected: the header
    bad("empty_header_field", text(HEADER + ",,dx", A + ",,1e-05"), 1, "header field 8 is empty")
    bad("empty_header_field_quoted", text(HEADER + ',"  "', A + ",x"), 1,
        "header field 8 is empty")
    bad("trailing_comma_header", text(HEADER + ",", A + ","), 1, "header field 8 is empty")
    bad("duplicate_column", text(HEADER + ",theta2", A + ",0.3"), 1,
        "column theta2: duplicate column (fields 5 and 8)")
    bad("duplicate_after_strip", text(HEADER + ", theta1 ", A + ",0.3"), 1,
        "column theta1: duplicate column (fields 4 and 8)")
    bad("duplicate_ignored_column", text(HEADER + ",note,x,note", A + ",a,b,c"), 1,
        "column note: duplicate column (fields 8 and 10)")
    bad("duplicate_odd_name", text(HEADER + ',"a\nb","a\nb"', A + ",x,y"), 1,
        "column 'a\\nb': duplicate column (fields 8 and 9)")
    bad("missing_column", text(HEADER.replace(",theta3", ""), A), 1,
        "column theta3: required column is missing")
    bad("missing_locked_case", text(HEADER.replace("locked", "Locked"), A), 1,
        "column locked: required column is missing")
    bad("tab_separated", text(HEADER.replace(",", "\t"), A.replace(",", "\t")), 1,
        "column locked: required column is missing")

    # ---- rejected: record shape
    bad("fewer_fields", text(HEADER, A, A.rsplit(",", 1)[0]), 3,
        "expected 7 fields as in the header, got 6")
    bad("more_fields", text(HEADER, A + ",extra"), 2, "expected 7 fields as in the header, got 8")
    bad("semicolons", text(HEADER, A.replace(",", ";", 3)), 2,
        "expected 7 fields as in the header, got 4")
    bad("comma_decimal", text(HEADER, row(theta1="0,3")), 2,
        "expected 7 fields as in the header, got 8")

    # ---- rejected: the scheme
    bad_v("unknown_locked", "locked", "theta1+theta9",
          f"column locked: unknown actuator 'theta9' {ACTUATORS}")
    bad_v("unknown_driver", "driver", "theta5", f"column driver: unknown actuator 'theta5' "
          f"{ACTUATORS}")
    bad_v("unknown_passive", "passive", "Theta2", f"column passive: unknown actuator 'Theta2' "
          f"{ACTUATORS}")
    bad_v("unknown_unicode", "driver", "θ3", f"column driver: unknown actuator 'θ3' {ACTUATORS}")
    bad_v("unknown_nel", "driver", "theta3\x85", "column driver: unknown actuator 'theta3\\x85' "
          f"{ACTUATORS}")
    bad_v("locked_trailing_plus", "locked", "theta1+theta4+",
          "column locked: empty actuator name in 'theta1+theta4+'")
    bad_v("locked_leading_plus", "locked", "+theta1", "column locked: empty actuator name in "
          "'+theta1'")
    bad_v("locked_double_plus", "locked", "theta1++theta4", "column locked: empty actuator name "
          "in 'theta1++theta4'")
    bad_v("locked_empty", "locked", "", "column locked: expected 2 actuator names joined by '+' "
          "(dof - 1), got 0")
    bad_v("locked_too_few", "locked", "theta1", "column locked: expected 2 actuator names "
          "joined by '+' (dof - 1), got 1 in 'theta1'")
    bad_v("locked_too_many", "locked", "theta1 + theta2 + theta4", "column locked: expected 2 "
          "actuator names joined by '+' (dof - 1), got 3 in 'theta1 + theta2 + theta4'")
    bad_v("locked_twice", "locked", "theta1+theta1", "column locked: actuator 'theta1' is "
          "listed twice")
    bad_v("driver_locked", "driver", "theta4", "column driver: 'theta4' is locked")
    bad_v("driver_empty", "driver", "", "column driver: empty (expected an actuator name)")
    bad_v("passive_locked", "passive", "theta1", "column passive: 'theta1' is locked")
    bad_v("passive_is_driver", "passive", "theta3", "column passive: 'theta3' is the driver")
    bad_v("passive_empty", "passive", " ", "column passive: empty (expected an actuator name)")

    # ---- rejected: numbers (readings, dx, weight)
    for value in ("0x10", "٣", "０.３", "1_000", "1.5.2", "1 5", "e5", ".", "+", "--1", "1e",
                  "1e+", "0.3m", "abc", "١.٥", "³", "1e٣"):
        bad_v(f"reading_{value.encode().hex()}", "theta2", value,
              f"column theta2: not a number '{value}'")
    for value in ("nan", "NaN", "-inf", "+Infinity", "INF", "1e999", "-1e400"):
        bad_v(f"reading_nonfinite_{value}", "theta3", value,
              f"column theta3: not a finite number '{value}'")
    bad_v("reading_empty", "theta4", "", "column theta4: empty (expected a number)")
    bad_v("reading_quoted_comma", "theta1", '"1,5"', "column theta1: not a number '1,5'")
    bad_v("reading_control", "theta1", "1\x01", "column theta1: not a number '1\\x01'")
    bad_v("reading_long_text", "theta1", "a" * 100,
          f"column theta1: not a number '{'a' * 64}'...")
    bad_v("dx_nan", "dx", "NaN", "column dx: not a finite number 'NaN'")
    bad_v("dx_inf", "dx", "inf", "column dx: not a finite number 'inf'")
    bad_v("dx_negative", "dx", "-1e-05", "column dx: negative resolution -1e-05")
    bad_v("dx_negative_long", "dx", "-0." + "0" * 70 + "1",
          f"column dx: negative resolution {('-0.' + '0' * 70)[:64]}...")
    bad_v("dx_text", "dx", "fine", "column dx: not a number 'fine'")
    bad_v("dx_hex", "dx", "0x1p-10", "column dx: not a number '0x1p-10'")
    bad_v("weight_zero", "weight", "0", "column weight: must be > 0, got 0")
    bad_v("weight_negative_zero", "weight", "-0.0", "column weight: must be > 0, got -0.0")
    bad_v("weight_negative", "weight", "-1", "column weight: must be > 0, got -1")
    bad_v("weight_text", "weight", "heavy", "column weight: not a number 'heavy'")
    bad_v("weight_inf", "weight", "inf", "column weight: not a finite number 'inf'")
    # the first problem in file order wins: the header before records, earlier lines first,
    # within a record: scheme columns, readings in robot order, dx, weight
    bad("first_problem_wins", text(HEADER + ",dx,weight", A + ",1,1",
                                   row(theta4="x", theta1="y") + ",-1,0", B + ",x,x"), 3,
        "column theta1: not a number 'y'")
    return c


CASES = _cases()


def test_the_table_covers_the_contract():
    names = [n for n, _, _ in CASES]
    assert len(names) == len(set(names))
    accepted = sum(isinstance(e, Ok) for *_, e in CASES)
    assert accepted >= 25 and len(CASES) - accepted >= 100


def listing(m) -> list[str]:
    """The program's --check listing, from the Python reader's Measurements."""
    schemes = enumerate_schemes(ROBOT.m, ROBOT.dof)
    out = ["line,locked,driver,passive," + ",".join(NAMES) + ",dx,weight"]
    for r in range(len(m)):
        s = schemes[m.schemes[r]]
        out.append(",".join([
            str(m.rows[r]), "+".join(NAMES[i] for i in s.locked), NAMES[s.driver],
            NAMES[s.passive[m.passive[r]]], *(f"{v:.17g}" for v in m.readings[r]),
            "" if np.isnan(m.dx[r]) else f"{m.dx[r]:.17g}", f"{m.weights[r]:.17g}"]))
    return out


@pytest.fixture(scope="module")
def program():
    return build_program("fourrpr", sanitized=True)


@pytest.mark.parametrize("name, data, expected", CASES, ids=[c[0] for c in CASES])
def test_both_readers_agree(program, tmp_path, capsys, name, data, expected):
    path = tmp_path / f"{name}.csv"
    path.write_bytes(data)
    res = run_program(program, str(path), "--check", timeout=60)
    check_clean(res, name)
    try:
        m, py = read_measurements(path, ROBOT), None
    except DataFileError as e:
        m, py = None, e
    if isinstance(expected, Bad):
        line, message = expected
        want = f"{path}:{line}: {message}" if line is not None else f"{path}: {message}"
        assert py is not None and (str(py), py.row) == (want, line), "Python reader"
        assert (res.returncode, res.stderr, res.stdout) == (2, want + "\n", ""), "C program"
        # and `mrpgen calibrate` on the command line says the same
        assert cli.main(["calibrate", str(ROOT / "robots" / "4rpr.yaml"), str(path)]) == 2
        assert capsys.readouterr().err == f"mrpgen: error: {want}\n"
    else:
        assert py is None, str(py)
        assert m.rows == expected.lines
        assert res.returncode == 0, res.stderr
        assert res.stderr == f"{path}: {len(m)} records, valid\n"
        assert res.stdout.splitlines() == listing(m)


def test_an_accepted_variant_calibrates_like_the_plain_file(tmp_path, capsys):
    """BOM, CRLF, blank lines, spaces, quotes and a two-line note change nothing: both engines
    of `mrpgen calibrate` and the C program give the estimate of the plain file."""
    from test_calibrate_program import write_csv
    from test_calibration import TRUE, exact_records

    schemes, readings = exact_records(TRUE, 3)
    plain = tmp_path / "plain.csv"
    write_csv(plain, schemes, readings)
    rows = plain.read_text().splitlines()
    fancy = [" " + rows[0].replace(",", " , ")]
    for k, r in enumerate(rows[1:]):
        f = r.split(",")
        f[0] = f'"{f[0].replace("+", " + ")}"'
        f[-1] = '"two\nlines, ""quoted"""' if k == 3 else f[-1]
        fancy += ["", "\t" + ",".join(f) + " "]
    variant = tmp_path / "variant.csv"
    variant.write_bytes(BOM + "\r\n".join(fancy).encode() + b"\r\n")
    estimates = []
    exe = build_program("fourrpr", sanitized=False)
    for path in (plain, variant):
        res = run_program(exe, str(path))
        assert res.returncode == 0, res.stderr
        estimates.append([float(x.split(",")[1]) for x in res.stdout.splitlines()[1:]])
        for engine in ("python", "c"):
            assert cli.main(["calibrate", str(ROOT / "robots" / "4rpr.yaml"), str(path),
                             "--json", "--engine", engine]) == 0
            out = json.loads(capsys.readouterr().out)
            estimates.append(list(out["parameters"].values()))
    # record k on line 3 + 2k, one line later after the two-line note of record 3
    assert read_measurements(variant, ROBOT).rows == tuple(3 + 2 * k + (k > 3) for k in range(18))
    est = np.array(estimates)
    assert np.abs(est - TRUE).max() < 1e-10
    assert np.abs(est[:3] - est[3:]).max() == 0.0  # the same numbers read, the same result


def _both(program, path, capsys) -> tuple[str, str]:
    """(C program's stderr, `mrpgen calibrate`'s message) for a file both must reject."""
    res = run_program(program, os.fsdecode(path), "--check")
    check_clean(res, repr(path))
    assert res.returncode == 2
    assert cli.main(["calibrate", str(ROOT / "robots" / "4rpr.yaml"), os.fsdecode(path)]) == 2
    err = capsys.readouterr().err
    assert err.startswith("mrpgen: error: ")
    return res.stderr, err.removeprefix("mrpgen: error: ")


@pytest.mark.parametrize("name, shown", [
    ("plain.csv", "{folder}/plain.csv"),
    ("two\nlines.csv", "'{folder}/two\\nlines.csv'"),
    ("it's.csv", "'{folder}/it\\'s.csv'"),
    (b"latin\xe9.csv", "'{folder}/latin\\xe9.csv'"),
])
def test_file_names_are_shown_on_one_line(program, tmp_path, capsys, name, shown):
    folder = os.fsencode(tmp_path)
    path = folder + b"/" + (name if isinstance(name, bytes) else name.encode())
    with open(path, "wb") as f:
        f.write(text(HEADER, row(theta2="abc")))
    want = shown.replace("{folder}", str(tmp_path)) + ":2: column theta2: not a number 'abc'\n"
    assert _both(program, path, capsys) == (want, want)


def test_files_that_cannot_be_read(program, tmp_path, capsys):
    for path, problem in ((tmp_path / "missing.csv", "no such file"),
                          (tmp_path, "is a directory, not a file"),
                          (tmp_path / "missing" / "x.csv", "no such file")):
        want = f"{path}: {problem}\n"
        assert _both(program, os.fsencode(path), capsys) == (want, want)


def test_the_contract_holds_for_another_robot(tmp_path):
    """hexapod7 (m = 7, dof = 6: five locked actuators): a few files through both readers."""
    robot = load(ROOT / "robots" / "hexapod7.yaml")
    exe = build_program("hexapod7", sanitized=False)
    names = robot.actuator_names
    header = "locked,driver,passive," + ",".join(names)
    good = "+".join(names[:5]) + f",{names[5]},{names[6]}," + ",".join(["1.25"] * 7)
    files = {
        "good": (text(header, good, end="\r\n"), None),
        "four_locked": (text(header, good.replace(names[0] + "+", "", 1)), 2),
        "driver_locked": (text(header, good.replace(f",{names[5]},", f",{names[0]},")), 2),
        "unknown": (text(header, good.replace(names[6], "nope", 1)), 2),
        "missing": (text(header.replace("," + names[6], ""), good), 1),
    }
    for name, (data, line) in files.items():
        path = tmp_path / f"{name}.csv"
        path.write_bytes(data)
        res = run_program(exe, str(path), "--check")
        check_clean(res, name)
        try:
            m, py = read_measurements(path, robot), None
        except DataFileError as e:
            m, py = None, e
        if line is None:
            assert py is None and res.returncode == 0 and m.rows == (2,), (name, res.stderr)
            assert res.stdout.splitlines()[1].startswith("2," + "+".join(names[:5]) + ",")
        else:
            assert py is not None and py.row == line, name
            assert (res.returncode, res.stderr) == (2, f"{py}\n"), name


@pytest.mark.parametrize("path", sorted((ROOT / "tests" / "bad_data").glob("*.csv")),
                         ids=lambda p: p.name)
def test_bad_data_files_get_the_same_message(program, path):
    """tests/bad_data/ (the Python reader's own table, tests/test_data.py) through the program."""
    with pytest.raises(DataFileError) as info:
        read_measurements(path, ROBOT)
    res = run_program(program, str(path), "--check")
    check_clean(res, path.name)
    assert (res.returncode, res.stderr) == (2, f"{info.value}\n")
