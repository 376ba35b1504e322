"""Measurement data: the MRP records that ``mrpgen calibrate`` reads (``docs/data-format.md``).

One CSV row per measured motion reversal point (docs/method.md §5): the actuation scheme it was
measured in (``locked``, ``driver``, ``passive`` by actuator name) and every actuator's reading at
the MRP. This module validates the *form* of the file only; whether a record's readings lie near
an MRP of the model is the calibration's business.
"""

from __future__ import annotations

import csv
import math
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .description import RobotDescription
from .errors import MrpgenError
from .limits import NONFINITE, NUMBER
from .model.schemes import Scheme, enumerate_schemes

SCHEME_COLUMNS = ("locked", "driver", "passive")
OPTIONAL_COLUMNS = ("dx", "weight")

#: limits of a measurement file, the same in the generated C program (docs/data-format.md §1)
MAX_RECORD_BYTES = 1 << 20  # bytes of one record (header or data row), inner line breaks included
MAX_COLUMNS = 4096  # fields of the header
MAX_RECORDS = 100_000  # data records
_SHOW = 64  # characters of file text quoted in a message; longer text is cut, followed by "..."
_WS = " \t"  # the only whitespace stripped around fields (not Unicode spaces)
#: a plain decimal number: ASCII digits only (no Unicode digits, underscores, hex, nan or inf)
_NUMBER, _NONFINITE = NUMBER, NONFINITE
_ESCAPES = {"\\": "\\\\", "'": "\\'", "\t": "\\t", "\n": "\\n", "\r": "\\r"}


def _escape(text: str) -> str:
    """``text`` with backslash, quote, control characters (C0, DEL, C1) and the Unicode line
    separators escaped, the rest as is: the same rule as the C program's ``csv_put_text``
    (which writes a byte that is not UTF-8 as \\xNN, as here for an undecodable file name)."""
    out = []
    for c in text:
        o = ord(c)
        if c in _ESCAPES:
            out.append(_ESCAPES[c])
        elif o < 0x20 or 0x7F <= o <= 0x9F:
            out.append(f"\\x{o:02x}")
        elif o in (0x2028, 0x2029):
            out.append(f"\\u{o:04x}")
        elif 0xDC80 <= o <= 0xDCFF:  # a byte of a file name that is not UTF-8 (surrogateescape)
            out.append(f"\\x{o - 0xDC00:02x}")
        else:
            out.append(c)
    return "".join(out)


def _quote(text: str) -> str:
    """Text from the file as it appears in a message: quoted, escaped, cut after _SHOW chars."""
    return f"'{_escape(text[:_SHOW])}'" + ("..." if len(text) > _SHOW else "")


def _shown(number: str) -> str:
    """A field that matched the number grammar (plain ASCII), cut after _SHOW characters."""
    return number[:_SHOW] + ("..." if len(number) > _SHOW else "")


def _column_label(name: str) -> str:
    """A column name in ``column NAME:``: as is when it needs no escape, otherwise quoted."""
    return name if len(name) <= _SHOW and _escape(name) == name else _quote(name)


def _path_label(path: str) -> str:
    """The file name in a message: as is when it needs no escape, otherwise quoted (never cut),
    so that a message is one line whatever the name."""
    return path if _escape(path) == path else f"'{_escape(path)}'"


class DataFileError(MrpgenError):
    """A measurement file is invalid. One line: ``path:row: column name: problem``.

    ``row`` is the 1-based line number in the file (header = line 1) or None when the problem
    concerns the whole file; ``column`` is the column name or None.
    """

    def __init__(self, path: str, row: int | None, column: str | None, problem: str):
        self.path, self.row, self.column, self.problem = str(path), row, column, problem
        shown = _path_label(self.path)
        where = f"{shown}:{row}" if row is not None else shown
        col = f" column {_column_label(column)}:" if column is not None else ""
        super().__init__(f"{where}:{col} {problem}")


class SchemeError(MrpgenError):
    """Names that do not form an actuation scheme of the robot; ``column`` says which name."""

    def __init__(self, column: str, problem: str):
        self.column, self.problem = column, problem
        super().__init__(f"column {column}: {problem}")


@dataclass(frozen=True, eq=False)
class Measurements:
    """Validated MRP records, one entry per record (N records, m actuators). Arrays are read-only.

    ``schemes``: index into ``enumerate_schemes(m, dof)``; ``passive``: position k of the record's
    passive actuator in that scheme's ``passive`` tuple (always 0 when rho = 1); ``readings``:
    (N, m) actuator readings in the robot file's units and actuator order; ``weights``: (N,)
    (1 where not given); ``dx``: (N,) encoder resolution, NaN where not given; ``rows``: the
    1-based line number of each record in ``path``; ``ignored_columns``: header names not used.
    """

    schemes: np.ndarray
    passive: np.ndarray
    readings: np.ndarray
    weights: np.ndarray
    dx: np.ndarray
    rows: tuple[int, ...]
    path: str
    ignored_columns: tuple[str, ...]

    def __len__(self) -> int:
        return len(self.rows)


# ----------------------------------------------------------------------------- schemes

def _scheme_table(robot: RobotDescription) -> dict[tuple[frozenset[int], int], Scheme]:
    return {(frozenset(s.locked), s.driver): s for s in enumerate_schemes(robot.m, robot.dof)}


class _Lookup:
    """Actuator names and schemes of a robot, built once per file read."""

    def __init__(self, robot: RobotDescription):
        self.names = robot.actuator_names
        self.index = {n: i for i, n in enumerate(self.names)}
        self.need = robot.dof - 1
        self.table = _scheme_table(robot)

    def actuator(self, column: str, name: str) -> int:
        if name == "":
            raise SchemeError(column, "empty (expected an actuator name)")
        i = self.index.get(name)
        if i is None:
            raise SchemeError(column, f"unknown actuator {_quote(name)} "
                              f"(actuators: {', '.join(self.names)})")
        return i

    def scheme(self, locked_field: str | None, parts: list[str], driver_name: str,
               passive_name: str) -> tuple[int, int]:
        """``parts``: the locked names, stripped; ``locked_field``: the text they were split
        from (None for a list of names)."""
        shown = locked_field if locked_field is not None else "+".join(parts)
        if "" in parts:
            raise SchemeError("locked", f"empty actuator name in {_quote(shown)}")
        if len(parts) != self.need:
            raise SchemeError("locked", f"expected {self.need} actuator names joined by '+' "
                              f"(dof - 1), got {len(parts)}"
                              + (f" in {_quote(shown)}" if shown else ""))
        locked = [self.actuator("locked", p) for p in parts]
        for a, p in zip(locked, parts):
            if locked.count(a) > 1:
                raise SchemeError("locked", f"actuator {_quote(p)} is listed twice")
        driver = self.actuator("driver", driver_name)
        if driver in locked:
            raise SchemeError("driver", f"{_quote(driver_name)} is locked")
        passive = self.actuator("passive", passive_name)
        if passive in locked:
            raise SchemeError("passive", f"{_quote(passive_name)} is locked")
        if passive == driver:
            raise SchemeError("passive", f"{_quote(passive_name)} is the driver")
        scheme = self.table[(frozenset(locked), driver)]
        return scheme.index, scheme.passive.index(passive)


def _split_locked(field: str) -> list[str]:
    """The names of a ``locked`` field: split at '+', each stripped; none for an empty field."""
    return [p.strip(_WS) for p in field.split("+")] if field else []


def scheme_of(robot: RobotDescription, locked_names: str | Iterable[str], driver_name: str,
              passive_name: str) -> tuple[int, int]:
    """(scheme index, k) of the record measured with ``locked_names`` held (a sequence of names
    or one string joined by ``+``, any order), ``driver_name`` driven and the MRP of
    ``passive_name``; k is its position in the scheme's ``passive`` tuple. Names are stripped of
    spaces and tabs. Raises :class:`SchemeError` when the names do not form a scheme of
    ``robot``."""
    if isinstance(locked_names, str):
        field = locked_names.strip(_WS)
        parts = _split_locked(field)
    else:
        field, parts = None, [str(p).strip(_WS) for p in locked_names]
    return _Lookup(robot).scheme(field, parts, driver_name.strip(_WS),
                                 passive_name.strip(_WS))


# ----------------------------------------------------------------------------- reading

def _number(text: str) -> float:
    """A finite float from a plain decimal string (already stripped); ValueError with the
    problem otherwise. The grammar is checked first, so ``float`` only ever sees ASCII."""
    if text == "":
        raise ValueError("empty (expected a number)")
    if not _NUMBER.fullmatch(text):
        if _NONFINITE.fullmatch(text):
            raise ValueError(f"not a finite number {_quote(text)}")
        raise ValueError(f"not a number {_quote(text)}")
    value = float(text)
    if not math.isfinite(value):  # e.g. 1e999
        raise ValueError(f"not a finite number {_quote(text)}")
    return value


def _read(path: str) -> bytes:
    try:
        return Path(path).read_bytes()
    except FileNotFoundError:
        raise DataFileError(path, None, None, "no such file") from None
    except IsADirectoryError:
        raise DataFileError(path, None, None, "is a directory, not a file") from None
    except OSError as e:
        raise DataFileError(path, None, None, f"cannot read: {e.strerror or e}") from None


def _check_line(path: str, line: int, base: int, chunk: bytes, crlf: bool, cut: bool) -> None:
    """The first problem of a line's bytes (``chunk``, at file offset ``base``), by position: a
    NUL byte, a carriage return that does not end the line (``crlf``: a final CR is the CRLF
    ending), invalid UTF-8. ``cut``: the line goes on beyond the record limit, so a character
    cut in two at the end is not an error (the line is too long)."""
    problems = []
    i = chunk.find(b"\0")
    if i >= 0:
        problems.append((i, f"not text: NUL byte at offset {base + i}"))
    i = chunk.find(b"\r", 0, len(chunk) - 1 if crlf and chunk.endswith(b"\r") else len(chunk))
    if i >= 0:
        problems.append((i, f"carriage return without a line feed at offset {base + i} "
                            "(line endings must be LF or CRLF)"))
    try:
        chunk.decode("utf-8")
    except UnicodeDecodeError as e:
        if not (cut and e.reason == "unexpected end of data"):
            problems.append((e.start, f"not UTF-8 text (byte 0x{chunk[e.start]:02x} "
                                      f"at offset {base + e.start})"))
    if problems:
        raise DataFileError(path, line, None, min(problems)[1])


_START, _BARE, _QUOTED, _AFTER = range(4)  # states of a field: see _records


def _records(path: str, data: bytes) -> Iterable[tuple[int, list[str]]]:
    """(first line number, fields) of every non-blank record of the file's bytes, in order;
    raises DataFileError at the first problem (its physical line). The same algorithm as
    ``csv_next`` in the generated C program (mrpgen/runtime/c/mrp_csv.c, mrp_calibrate_main.c)."""
    n, pos, line = len(data), 0, 0
    in_record, used, first, quote_line = False, 0, 0, 0
    fields: list[str] = []
    cur: list[str] = []
    state = _START
    too_long = f"line too long (a record may hold at most {MAX_RECORD_BYTES} bytes)"
    while pos < n:
        nl = data.find(b"\n", pos)
        end = n if nl < 0 else nl
        base, size, line = pos, end - pos, line + 1
        pos = end + 1 if nl >= 0 else n
        allowed = max(0, MAX_RECORD_BYTES - used) if in_record else MAX_RECORD_BYTES
        if in_record and used > MAX_RECORD_BYTES:
            raise DataFileError(path, line, None, too_long)
        cut = size > allowed
        chunk = data[base:base + (allowed if cut else size)]
        _check_line(path, line, base, chunk, nl >= 0 and not cut, cut)
        if cut:
            raise DataFileError(path, line, None, too_long)
        if nl >= 0 and chunk.endswith(b"\r"):
            chunk = chunk[:-1]
        text = chunk.decode("utf-8")
        if line == 1 and text.startswith("\ufeff"):
            text = text[1:]  # the byte-order mark
        if not in_record:
            if not text.strip(_WS):
                continue  # a blank line
            if '"' not in text:  # the common case: one line, no quotes
                yield line, [f.strip(_WS) for f in text.split(",")]
                continue
            in_record, used, first, fields, cur, state = True, 0, line, [], [], _START
        used += size + 1
        i, length = 0, len(text)
        while i < length:
            c = text[i]
            if state == _QUOTED:
                j = text.find('"', i)
                if j < 0:
                    cur.append(text[i:])
                    break
                cur.append(text[i:j])
                if j + 1 < length and text[j + 1] == '"':  # "" is one quote
                    cur.append('"')
                    i = j + 2
                else:
                    state, i = _AFTER, j + 1
                continue
            if c == ",":
                fields.append("".join(cur).strip(_WS))
                cur, state = [], _START
            elif state == _AFTER:
                if c not in _WS:
                    raise DataFileError(path, line, None,
                                        "malformed CSV: text after the closing quote of a field")
            elif c == '"':
                if state != _START:
                    raise DataFileError(path, line, None, "malformed CSV: quote inside an "
                                        "unquoted field (quote the whole field)")
                state, quote_line, cur = _QUOTED, line, []
            elif state == _BARE or c not in _WS:
                cur.append(c)
                state = _BARE
            i += 1
        if state == _QUOTED:
            cur.append("\n")  # a line break inside a quoted field
            continue
        fields.append("".join(cur).strip(_WS))
        in_record = False
        yield first, fields
    if in_record:
        raise DataFileError(path, quote_line, None, "malformed CSV: unclosed quote")


def read_measurements(path: str | Path, robot: RobotDescription) -> Measurements:
    """Read and validate an MRP measurement file for ``robot``.

    Every problem raises a one-line :class:`DataFileError` naming the file, the line and the
    column; the first problem in file order is reported. Only the form is checked; records far
    from any MRP are the calibration's concern. The generated ``<robot>_calibrate`` program
    applies exactly the same rules with the same messages.
    """
    path = str(path)
    rows = _records(path, _read(path))
    first = next(rows, None)
    if first is None:
        raise DataFileError(path, None, None, "empty file (expected a header row: "
                            f"{','.join((*SCHEME_COLUMNS, *robot.actuator_names))})")
    header_line, header = first
    if len(header) > MAX_COLUMNS:
        raise DataFileError(path, header_line, None, f"too many columns ({len(header)}; the "
                            f"limit is {MAX_COLUMNS})")
    col: dict[str, int] = {}
    for j, name in enumerate(header):
        if name == "":
            raise DataFileError(path, header_line, None, f"header field {j + 1} is empty")
        if name in col:
            raise DataFileError(path, header_line, name,
                                f"duplicate column (fields {col[name] + 1} and {j + 1})")
        col[name] = j
    for name in (*SCHEME_COLUMNS, *robot.actuator_names):
        if name not in col:
            raise DataFileError(path, header_line, name, "required column is missing")
    known = {*SCHEME_COLUMNS, *robot.actuator_names, *OPTIONAL_COLUMNS}
    ignored = tuple(h for h in header if h not in known)
    lookup = _Lookup(robot)
    c_locked, c_driver, c_passive = (col[c] for c in SCHEME_COLUMNS)
    c_readings = [col[name] for name in robot.actuator_names]
    c_dx, c_weight = col.get("dx"), col.get("weight")

    schemes, passive, readings, weights, dxs, lines = [], [], [], [], [], []
    for line, fields in rows:
        if len(lines) == MAX_RECORDS:
            raise DataFileError(path, line, None, f"too many records (the limit is "
                                f"{MAX_RECORDS})")
        if len(fields) != len(header):
            raise DataFileError(path, line, None, f"expected {len(header)} fields as in the "
                                f"header, got {len(fields)}")
        try:
            s, k = lookup.scheme(fields[c_locked], _split_locked(fields[c_locked]),
                                 fields[c_driver], fields[c_passive])
        except SchemeError as e:
            raise DataFileError(path, line, e.column, e.problem) from None
        values = []
        for name, j in zip(robot.actuator_names, c_readings):
            try:
                values.append(_number(fields[j]))
            except ValueError as e:
                raise DataFileError(path, line, name, str(e)) from None
        dx, weight = math.nan, 1.0
        if c_dx is not None and fields[c_dx]:
            try:
                dx = _number(fields[c_dx])
            except ValueError as e:
                raise DataFileError(path, line, "dx", str(e)) from None
            if dx < 0:
                raise DataFileError(path, line, "dx", f"negative resolution "
                                    f"{_shown(fields[c_dx])}")
        if c_weight is not None and fields[c_weight]:
            try:
                weight = _number(fields[c_weight])
            except ValueError as e:
                raise DataFileError(path, line, "weight", str(e)) from None
            if weight <= 0:
                raise DataFileError(path, line, "weight", f"must be > 0, got "
                                    f"{_shown(fields[c_weight])}")
        schemes.append(s)
        passive.append(k)
        readings.append(values)
        weights.append(weight)
        dxs.append(dx)
        lines.append(line)
    if not lines:
        raise DataFileError(path, None, None, "no records (only a header)")
    return Measurements(
        schemes=_frozen(np.array(schemes, dtype=int)),
        passive=_frozen(np.array(passive, dtype=int)),
        readings=_frozen(np.array(readings, dtype=float).reshape(len(lines), robot.m)),
        weights=_frozen(np.array(weights, dtype=float)),
        dx=_frozen(np.array(dxs, dtype=float)),
        rows=tuple(lines), path=path, ignored_columns=ignored)


def _frozen(a: np.ndarray) -> np.ndarray:
    a.setflags(write=False)
    return a


# ----------------------------------------------------------------------------- writing

def write_measurements(path: str | Path, robot: RobotDescription, schemes: Sequence[int],
                       passive: Sequence[int], readings, dx=None, weights=None) -> None:
    """Write records in the contract :func:`read_measurements` reads, floats as ``repr``.

    ``schemes``/``passive`` as in :class:`Measurements`; ``readings`` (N, m). ``dx`` and
    ``weights`` (N,) are optional: their columns are written only when given (a NaN dx is an
    empty cell). Reading the file back gives identical arrays. Raises ValueError on input the
    reader would reject.
    """
    table = enumerate_schemes(robot.m, robot.dof)
    names = robot.actuator_names
    schemes = np.asarray(schemes, dtype=int).reshape(-1)
    passive = np.asarray(passive, dtype=int).reshape(-1)
    n = len(schemes)
    readings = np.asarray(readings, dtype=float).reshape(n, robot.m)
    if len(passive) != n:
        raise ValueError(f"{len(passive)} passive indices for {n} records")
    if not np.all(np.isfinite(readings)):
        raise ValueError("readings must be finite")
    extra: list[tuple[str, np.ndarray]] = []
    if dx is not None:
        dx = np.asarray(dx, dtype=float).reshape(n)
        if np.any(dx < 0) or np.any(np.isinf(dx)):
            raise ValueError("dx must be >= 0 and finite (NaN for absent)")
        extra.append(("dx", dx))
    if weights is not None:
        weights = np.asarray(weights, dtype=float).reshape(n)
        if not np.all(np.isfinite(weights) & (weights > 0)):
            raise ValueError("weights must be finite and > 0")
        extra.append(("weight", weights))
    with open(path, "w", newline="", encoding="utf-8") as fh:
        w = csv.writer(fh, lineterminator="\n")
        w.writerow([*SCHEME_COLUMNS, *names, *(c for c, _ in extra)])
        for r in range(n):
            if not 0 <= schemes[r] < len(table):
                raise ValueError(f"record {r}: no scheme {schemes[r]} (0..{len(table) - 1})")
            s = table[schemes[r]]
            if not 0 <= passive[r] < len(s.passive):
                raise ValueError(f"record {r}: scheme {s.index} has {len(s.passive)} passive "
                                 f"actuators, not index {passive[r]}")
            w.writerow(["+".join(names[i] for i in s.locked), names[s.driver],
                        names[s.passive[passive[r]]], *(repr(float(v)) for v in readings[r]),
                        *("" if math.isnan(a[r]) else repr(float(a[r])) for _, a in extra)])
