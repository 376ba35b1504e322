"""Bounds on numbers the command line and the measurement tools take, in one place."""

import re

#: largest and smallest non-zero encoder resolution or reading noise [m]: no encoder is that
#: coarse and squares of 1e155 overflow; readings in counts of a subnormal dx (1e-320), or
#: residuals normalised by it, are infinite
MAX_NOISE, MIN_NOISE = 1.0, 1e-12
#: default iteration limit of `mrpgen calibrate` and the generated drivers (the hexapod7u
#: planned-design study's weakly identified base heights and U offsets took up to 28
#: iterations; the former default, 20, stopped 2 of its 30 trials)
MAX_ITER = 50

#: a plain decimal number (the grammar of every number mrpgen reads from text: options,
#: NAME=VALUE items, measurement and point CSVs): ASCII digits only, an optional sign, point and
#: exponent; no Unicode digits, underscores, hex, spaces, nan or inf (none of these is a
#: resolution, a reading or a count the user meant)
NUMBER = re.compile(r"[+-]?(?:[0-9]+(?:\.[0-9]*)?|\.[0-9]+)(?:[eE][+-]?[0-9]+)?")
#: a plain decimal integer: ASCII digits with an optional sign
INTEGER = re.compile(r"[+-]?[0-9]+")
#: the words Python's float() reads as infinite or NaN: refused everywhere, but named as such
NONFINITE = re.compile(r"[+-]?(?:nan|inf|infinity)", re.ASCII | re.IGNORECASE)


class NotFinite(ValueError):
    """A number in the grammar (or a nan/inf word) whose value is not finite."""


def parse_number(text: str) -> float:
    """``text`` as a finite float under the NUMBER grammar; ValueError otherwise (``float``
    alone takes '1_0', ' 3 ', '\u0663', 'infinity')."""
    if not isinstance(text, str) or not NUMBER.fullmatch(text):
        if isinstance(text, str) and NONFINITE.fullmatch(text):
            raise NotFinite(f"{text!r} is not a finite number")
        raise ValueError(f"{str(text)[:40]!r} is not a number")
    value = float(text)
    if not abs(value) < float("inf"):  # 1e999
        raise NotFinite(f"{text[:40]!r} is not a finite number")
    return value


def parse_integer(text: str) -> int:
    """``text`` as an int under the INTEGER grammar (at most 30 digits); ValueError otherwise
    (``int`` alone takes '1_0', ' 3', '\u0663')."""
    if not isinstance(text, str) or not INTEGER.fullmatch(text) or len(text) > 31:
        raise ValueError(f"{str(text)[:40]!r} is not an integer")
    return int(text)
