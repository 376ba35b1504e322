"""Measurement-CSV fuzz cases for ``mrpgen calibrate`` and the standalone ``<robot>_calibrate``.

The seed file ``mrp_grid.csv`` beside this module is the output of
``mrpgen simulate robots/4rpr.yaml --points grid --dx 1e-4 --seed 0 -o mrp.csv`` (32 MRPs of the
paper's two schemes; the plant simulation takes ~10 s, so the file is kept, not remade).
A case is a file (name, bytes) and the extra arguments of the command.
"""

from __future__ import annotations

import random
from dataclasses import dataclass
from pathlib import Path

SEED_CSV = Path(__file__).with_name("mrp_grid.csv")
VALID = SEED_CSV.read_text()
HEADER, *ROWS = VALID.strip().split("\n")


@dataclass(frozen=True)
class DataCase:
    id: str
    data: bytes
    args: tuple[str, ...] = ()
    filename: str = "mrp.csv"


def rows(*lines: str, header: str = HEADER) -> bytes:
    return ("\n".join([header, *lines]) + "\n").encode()


def cell(value: str, row: int = 0, col: int = 4) -> bytes:
    """The valid file with one field replaced (col 4 = theta2)."""
    lines = VALID.strip().split("\n")
    fields = lines[row + 1].split(",")
    fields[col] = value
    lines[row + 1] = ",".join(fields)
    return ("\n".join(lines) + "\n").encode()


def scaled(factor: float) -> bytes:
    """Every reading of every record multiplied by ``factor``."""
    out = [HEADER]
    for r in ROWS:
        f = r.split(",")
        out.append(",".join(f[:3] + [repr(float(v) * factor) for v in f[3:7]] + f[7:]))
    return ("\n".join(out) + "\n").encode()


GOOD = VALID.encode()
BIG = "1" * 308
ONE = ROWS[0]

#: (id, file bytes, extra arguments) -- for both ``mrpgen calibrate`` (python and c engines)
#: and the standalone program (arguments it does not know are left out there)
REGRESSION = [
    DataCase("valid", GOOD),
    DataCase("valid-use-driver", GOOD, ("--use-driver",)),
    DataCase("max-iter-int-max", GOOD, ("--max-iter", "2147483647")),
    DataCase("max-iter-minus-1", GOOD, ("--max-iter", "-1")),
    DataCase("max-iter-minus-2", GOOD, ("--max-iter", "-2")),
    DataCase("max-iter-int-min", GOOD, ("--max-iter", "-2147483648")),
    DataCase("max-iter-zero", GOOD, ("--max-iter", "0")),
    DataCase("max-iter-garbage", GOOD, ("--max-iter", "garbage")),
    DataCase("max-iter-overflow", GOOD, ("--max-iter", "99999999999999999999")),
    DataCase("calibrate-empty", GOOD, ("--calibrate", "")),
    DataCase("calibrate-comma", GOOD, ("--calibrate", ",")),
    DataCase("calibrate-repeated", GOOD, ("--calibrate", "L1,L1,k")),
    DataCase("calibrate-unknown", GOOD, ("--calibrate", "L1,zz")),
    DataCase("calibrate-newline", GOOD, ("--calibrate", "L1\nk")),
    DataCase("filename-newline-bad-file", rows(ONE.replace("0.2044", "abc")),
             filename="bad\nname.csv"),
    DataCase("filename-newline-valid-file", GOOD, filename="good\nname.csv"),
    DataCase("filename-dash", GOOD, filename="-m.csv"),
    DataCase("empty", b""),
    DataCase("header-only", rows()),
    DataCase("nul-bytes", GOOD.replace(b"0.2044", b"0.20\x0044", 1)),
    DataCase("not-utf8", GOOD.replace(b"0.2044", b"0.2\xff44", 1)),
    DataCase("utf16", VALID.encode("utf-16")),
    DataCase("bom-crlf", ("\ufeff" + VALID).replace("\n", "\r\n").encode()),
    DataCase("cr-only", VALID.replace("\n", "\r").encode()),
    DataCase("reading-nan", cell("nan")),
    DataCase("reading-inf", cell("-inf")),
    DataCase("reading-1e999", cell("1e999")),
    DataCase("reading-hex-float", cell("0x1p-2")),
    DataCase("reading-underscore", cell("0_2")),
    DataCase("reading-denormal", cell("4.9e-324")),
    DataCase("reading-underflow", cell("1e-400")),
    DataCase("reading-1e308", cell("1e308")),
    DataCase("reading-1e154", cell("1e154")),
    DataCase("reading-308-digits", cell(BIG)),
    DataCase("reading-400-digits", cell("1" * 400)),
    DataCase("reading-leading-space", cell(" 0.2044")),
    DataCase("reading-trailing-space", cell("0.2044 ")),
    DataCase("reading-fullwidth-digits", cell("０.２０４４")),
    DataCase("reading-minus-zero", cell("-0")),
    DataCase("all-readings-1e308", scaled(1e308 / 0.4)),
    DataCase("all-readings-1e150", scaled(1e150)),
    DataCase("all-readings-tiny", scaled(1e-300)),
    DataCase("all-readings-zero", scaled(0.0)),
    DataCase("all-readings-negative", scaled(-1.0)),
    DataCase("weight-denormal", rows(*(r + ",5e-324" for r in ROWS), header=HEADER + ",weight")),
    DataCase("weight-1e308", rows(*(r + ",1e308" for r in ROWS), header=HEADER + ",weight")),
    DataCase("weight-mixed-extreme", rows(*(r + (",1e300" if i % 2 else ",1e-300")
                                            for i, r in enumerate(ROWS)),
                                          header=HEADER + ",weight")),
    DataCase("weight-zero", rows(*(r + ",0" for r in ROWS), header=HEADER + ",weight")),
    DataCase("dx-1e308", rows(*(r.rsplit(",", 1)[0] + ",1e308" for r in ROWS))),
    DataCase("locked-empty-name", cell("theta1+", col=0)),
    DataCase("locked-plus-only", cell("+", col=0)),
    DataCase("locked-three", cell("theta1+theta4+theta2", col=0)),
    DataCase("locked-twice", cell("theta1+theta1", col=0)),
    DataCase("locked-lookalike", cell("thetа1+theta4", col=0)),
    DataCase("driver-unknown-newline", cell('"theta3\nx"', col=1)),
    DataCase("header-duplicate-newline", rows(ONE + ",1,2", header=HEADER + ',"a\nb","a\nb"')),
    DataCase("header-missing-actuator", rows(ONE, header=HEADER.replace("theta3", "theta9"))),
    DataCase("header-257-columns", rows(ONE + ",0" * 257,
                                        header=HEADER + "".join(f",c{i}" for i in range(257)))),
    DataCase("header-long-line", rows(ONE + ",x", header=HEADER + ",h" + "h" * 10000)),
    DataCase("record-long-line", rows(ONE + "," + "x" * 10000, header=HEADER + ",note")),
    DataCase("record-quoted-comma", rows(ONE + ',"a,b"', header=HEADER + ",note")),
    DataCase("record-unclosed-quote", rows(ONE + ',"abc', header=HEADER + ",note")),
    DataCase("record-too-few-fields", rows(ONE.rsplit(",", 2)[0])),
    DataCase("record-wrong-scheme-readings", rows(*ROWS[:4], ONE.replace("theta3,theta2",
                                                                          "theta2,theta3"))),
    DataCase("records-one", rows(ONE)),
    DataCase("records-duplicated-2000", rows(*(ROWS * 63))),
    DataCase("blank-lines", ("\n\n" + VALID.replace("\n", "\n\n")).encode()),
]

VALUES = ["", " ", "nan", "NaN", "inf", "-inf", "1e999", "-1e999", "1e308", "-1e308", "1e154",
          "4.9e-324", "1e-400", "0", "-0", "0x10", "1_0", "1,5", "abc", "theta1", "theta9",
          "theta1+theta4", "+", "theta1+theta1", "ｔheta1", "\0", '"', '""', "'", "\\", "1e-5",
          "0.3", "-0.3", "3", "1" * 400, "9" * 310, "0." + "0" * 400 + "1", "é", "\u2028",
          "theta3", "theta2", "theta4+theta1", "dx", "weight", "locked"]
COLUMNS = ["locked", "driver", "passive", "theta1", "theta2", "theta3", "theta4", "dx",
           "weight", "note", "", "theta1 ", "THETA1", "x"]


def random_cases(n: int, seed: int) -> list[DataCase]:
    """n seeded mutations of the seed file (cells, columns, rows, bytes), some with arguments."""
    out = []
    for i in range(n):
        rng = random.Random(f"csv-{seed}-{i}")
        table = [line.split(",") for line in VALID.strip().split("\n")]
        ops = []
        for _ in range(rng.choice([1, 1, 2, 3])):
            op = rng.choice(["cell", "cell", "cell", "header", "addcol", "dropcol", "duprow",
                             "droprows", "scale"])
            r = rng.randrange(1, len(table))
            c = rng.randrange(len(table[0]))
            if op == "cell":
                table[r][c] = rng.choice(VALUES)
            elif op == "header":
                table[0][c] = rng.choice(COLUMNS)
            elif op == "addcol":
                table[0].append(rng.choice(COLUMNS))
                for row in table[1:]:
                    row.append(rng.choice(VALUES))
            elif op == "dropcol":
                for row in table:
                    del row[c:c + 1]
            elif op == "duprow":
                table += [table[r]] * rng.randrange(1, 50)
            elif op == "droprows":
                del table[1:rng.randrange(1, len(table))]
            else:
                f = rng.choice([1e-300, 1e-9, -1.0, 1.001, 2.0, 1e9, 1e154, 1e300])
                for row in table[1:]:
                    for j in range(3, 7):
                        try:
                            row[j] = repr(float(row[j]) * f)
                        except (ValueError, IndexError):
                            pass
            ops.append(op)
        data = ("\n".join(",".join(row) for row in table) + "\n").encode()
        if rng.random() < 0.15:
            cut = rng.randrange(len(data))
            data = data[:cut] + bytes([rng.randrange(256)]) + data[cut + 1:]
            ops.append("byte")
        if rng.random() < 0.1:
            data = data[:rng.randrange(len(data))]
            ops.append("truncate")
        args: list[str] = []
        if rng.random() < 0.3:
            args.append("--use-driver")
        if rng.random() < 0.2:
            args += ["--max-iter", rng.choice(["0", "1", "3", "-1", "100", "2147483647"])]
        if rng.random() < 0.15:
            args += ["--calibrate", rng.choice(["L1", "L1,L4", "k,k", "", "LH,LV,k", "q"])]
        out.append(DataCase(f"csv-random-{seed}-{i:03d} ({'+'.join(ops)})", data, tuple(args)))
    return out


#: argument vectors of the standalone program (the file is the valid seed file, as FILE)
PROGRAM_ARGV = [
    ["FILE"], ["FILE", "--use-driver"], [], ["FILE", "FILE"], ["--max-iter"],
    ["FILE", "--max-iter"],
    ["FILE", "--max-iter", "2147483647"], ["FILE", "--max-iter", "2147483646"],
    ["FILE", "--max-iter", "-1"], ["FILE", "--max-iter", "-2"],
    ["FILE", "--max-iter", "-2147483648"], ["FILE", "--max-iter", "garbage"],
    ["FILE", "--max-iter", "99999999999999999999"], ["FILE", "--max-iter", "0"],
    ["FILE", "--calibrate", ""], ["FILE", "--calibrate", ","], ["FILE", "--calibrate", "L1,L1"],
    ["FILE", "--calibrate", "zz"], ["FILE", "--calibrate"], ["FILE", "--bogus"], ["-"],
    ["/nonexistent/file.csv"], ["."], ["/dev/null"], ["FILE", "x" * 100000],
    ["FILE", "%s%s%n%n"], ["%s%n%s.csv"], ["FILE", "--use-driver", "--use-driver"],
]
