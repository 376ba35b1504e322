"""Measurement data: the MRP records that ``mrpgen calibrate`` reads (``docs/data-format.md``).

One CSV row per measured motion reversal point (METHOD.md §5): the actuation scheme it was
measured in (``locked``, ``driver``, ``passive`` by actuator name) and every actuator's reading at
the MRP. This module validates the *form* of the file only; whether a record's readings lie near
an MRP of the model is the calibration's business.
"""

from __future__ import annotations

import csv
import io
import math
import re
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .description import RobotDescription
from .errors import MrpgenError
from .model.schemes import Scheme, enumerate_schemes

SCHEME_COLUMNS = ("locked", "driver", "passive")
OPTIONAL_COLUMNS = ("dx", "weight")
#: a plain decimal number, as Python's float repr writes it (no underscores, no hex, no nan/inf)
_NUMBER = re.compile(r"[+-]?(?:\d+(?:\.\d*)?|\.\d+)(?:[eE][+-]?\d+)?")


class DataFileError(MrpgenError):
    """A measurement file is invalid. One line: ``path:row: column name: problem``.

    ``row`` is the 1-based line number in the file (header = line 1) or None when the problem
    concerns the whole file; ``column`` is the column name or None.
    """

    def __init__(self, path: str, row: int | None, column: str | None, problem: str):
        self.path, self.row, self.column, self.problem = str(path), row, column, problem
        where = f"{self.path}:{row}" if row is not None else self.path
        if column is not None and not column.isprintable():
            column = repr(column)  # a quoted header name may hold a line break
        col = f" column {column}:" if column is not None else ""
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


def _actuator(robot: RobotDescription, column: str, name: str) -> int:
    names = robot.actuator_names
    if name == "":
        raise SchemeError(column, "empty (expected an actuator name)")
    if name not in names:
        raise SchemeError(column, f"unknown actuator {name!r} (actuators: {', '.join(names)})")
    return names.index(name)


def scheme_of(robot: RobotDescription, locked_names: str | Iterable[str], driver_name: str,
              passive_name: str) -> tuple[int, int]:
    """(scheme index, k) of the record measured with ``locked_names`` held (a sequence of names
    or one string joined by ``+``, any order), ``driver_name`` driven and the MRP of
    ``passive_name``; k is its position in the scheme's ``passive`` tuple. Raises
    :class:`SchemeError` when the names do not form a scheme of ``robot``."""
    if isinstance(locked_names, str):
        parts = [p.strip() for p in locked_names.split("+")] if locked_names.strip() else []
    else:
        parts = [str(p).strip() for p in locked_names]
    need = robot.dof - 1
    if len(parts) != need:
        shown = "+".join(parts)
        raise SchemeError("locked", f"expected {need} actuator names joined by '+' (dof - 1), "
                          f"got {len(parts)}" + (f" in {shown!r}" if shown else ""))
    locked = [_actuator(robot, "locked", p) for p in parts]
    for a, p in zip(locked, parts):
        if locked.count(a) > 1:
            raise SchemeError("locked", f"actuator {p!r} is listed twice")
    driver = _actuator(robot, "driver", driver_name.strip())
    if driver in locked:
        raise SchemeError("driver", f"{driver_name.strip()!r} is locked")
    passive = _actuator(robot, "passive", passive_name.strip())
    if passive in locked:
        raise SchemeError("passive", f"{passive_name.strip()!r} is locked")
    if passive == driver:
        raise SchemeError("passive", f"{passive_name.strip()!r} is the driver")
    scheme = _scheme_table(robot)[(frozenset(locked), driver)]
    return scheme.index, scheme.passive.index(passive)


# ----------------------------------------------------------------------------- reading

def _number(text: str) -> float:
    """A finite float from a plain decimal string; ValueError with the problem otherwise."""
    s = text.strip()
    if s == "":
        raise ValueError("empty (expected a number)")
    if not _NUMBER.fullmatch(s):
        try:
            value = float(s)
        except ValueError:
            value = 0.0
        if not math.isfinite(value):
            raise ValueError(f"not a finite number {s!r}")
        raise ValueError(f"not a number {s!r}")
    value = float(s)
    if not math.isfinite(value):  # e.g. 1e999
        raise ValueError(f"not a finite number {s!r}")
    return value


def _decode(path: str) -> str:
    try:
        data = Path(path).read_bytes()
    except FileNotFoundError:
        raise DataFileError(path, None, None, "no such file") from None
    except IsADirectoryError:
        raise DataFileError(path, None, None, "is a directory, not a file") from None
    except OSError as e:
        raise DataFileError(path, None, None, f"cannot read: {e.strerror or e}") from None
    try:
        return data.decode("utf-8-sig")
    except UnicodeDecodeError as e:
        line = data[:e.start].count(b"\n") + 1
        raise DataFileError(path, line, None, f"not UTF-8 text (byte 0x{data[e.start]:02x} "
                            f"at offset {e.start})") from None


def _records(path: str, text: str) -> Iterable[tuple[int, list[str]]]:
    """(first line number, fields) of every non-blank CSV row."""
    reader = csv.reader(io.StringIO(text, newline=""), strict=True)
    end = 0
    while True:
        start = end + 1
        try:
            fields = next(reader)
        except StopIteration:
            return
        except csv.Error as e:
            raise DataFileError(path, reader.line_num or start, None,
                                f"malformed CSV: {e}") from None
        end = reader.line_num
        if fields:
            yield start, fields


def read_measurements(path: str | Path, robot: RobotDescription) -> Measurements:
    """Read and validate an MRP measurement file for ``robot``.

    Every problem raises a one-line :class:`DataFileError` naming the file, the line and the
    column. Only the form is checked; records far from any MRP are the calibration's concern.
    """
    path = str(path)
    rows = _records(path, _decode(path))
    first = next(rows, None)
    if first is None:
        raise DataFileError(path, None, None, "empty file (expected a header row: "
                            f"{','.join((*SCHEME_COLUMNS, *robot.actuator_names))})")
    header_line, header = first
    header = [h.strip() for h in header]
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

    schemes, passive, readings, weights, dxs, lines = [], [], [], [], [], []
    for line, fields in rows:
        if len(fields) != len(header):
            raise DataFileError(path, line, None, f"expected {len(header)} fields as in the "
                                f"header, got {len(fields)}")
        try:
            s, k = scheme_of(robot, fields[col["locked"]], fields[col["driver"]],
                             fields[col["passive"]])
        except SchemeError as e:
            raise DataFileError(path, line, e.column, e.problem) from None
        values = []
        for name in robot.actuator_names:
            try:
                values.append(_number(fields[col[name]]))
            except ValueError as e:
                raise DataFileError(path, line, name, str(e)) from None
        dx, weight = math.nan, 1.0
        if "dx" in col and fields[col["dx"]].strip():
            try:
                dx = _number(fields[col["dx"]])
            except ValueError as e:
                raise DataFileError(path, line, "dx", str(e)) from None
            if dx < 0:
                raise DataFileError(path, line, "dx", f"negative resolution {dx!r}")
        if "weight" in col and fields[col["weight"]].strip():
            try:
                weight = _number(fields[col["weight"]])
            except ValueError as e:
                raise DataFileError(path, line, "weight", str(e)) from None
            if weight <= 0:
                raise DataFileError(path, line, "weight", f"must be > 0, got {weight!r}")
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
