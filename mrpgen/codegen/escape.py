"""One escaping function per target for the user text that reaches generated files.

Names that reach generated code are validated identifiers (``description.IDENT``); everything
else a robot file may say (its title) is free text and goes through exactly one of these
functions, chosen by where it lands. The loader already refuses control characters in text, so
these functions are a second, independent wall: whatever they are given, the output cannot end
the comment or string it is placed in, start a new line, or form a trigraph.
"""

from __future__ import annotations

import unicodedata


def _visible(text: str) -> str:
    """Text with every non-printable character (newlines, NUL, bidi controls, line and
    paragraph separators) written as a ``\\uXXXX`` escape."""
    return "".join(ch if ch.isprintable() and unicodedata.category(ch) != "Cf"
                   else f"\\u{ord(ch):04x}" if ord(ch) < 0x10000 else f"\\U{ord(ch):08x}"
                   for ch in text)


def c_comment(text: str) -> str:
    """Text for the inside of a C block comment (``/* ... */``), ASCII only.

    ``*/`` would end the comment, ``/*`` nests (a -Wcomment warning), ``??`` can start a
    trigraph and a trailing backslash joins lines; non-ASCII text is written as ``\\uXXXX``.
    """
    out = _visible(text).encode("ascii", "backslashreplace").decode("ascii")
    return out.replace("*/", "* /").replace("/*", "/ *").replace("??", "? ?")


def c_string(text: str) -> str:
    """A C string literal (quotes included), ASCII only, octal escapes for everything else."""
    out = []
    for byte in text.encode("utf-8"):
        ch = chr(byte)
        if ch in '"\\?':
            out.append("\\" + ch)
        elif 0x20 <= byte < 0x7F:
            out.append(ch)
        else:
            out.append(f"\\{byte:03o}")
    return '"' + "".join(out) + '"'


def py_docstring(text: str) -> str:
    """Text for the inside of a (non-raw) triple-quoted Python docstring: reads back as
    ``text`` with non-printable characters shown as escapes."""
    return _visible(text).replace("\\", "\\\\").replace('"', '\\"')


def py_comment(text: str) -> str:
    """Text for a ``#`` comment (also a Makefile comment): one line, no ``\\`` continuation."""
    return _visible(text).replace("\\", "\\\\")


FILTERS = {"c_comment": c_comment, "c_string": c_string, "py_doc": py_docstring,
           "py_comment": py_comment}
