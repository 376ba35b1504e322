"""A progress line on stderr for long runs (Monte Carlo trials, candidate sets): only on a
terminal, so logs and captured output stay clean."""

from __future__ import annotations

import sys
import time
from collections.abc import Iterable, Iterator
from typing import TypeVar

T = TypeVar("T")


def progress(items: Iterable[T], total: int, label: str, stream=None) -> Iterator[T]:
    """Yield ``items``, drawing ``label  k/total  [####....]  eta`` when ``stream`` (default
    stderr) is a terminal; nothing otherwise."""
    stream = sys.stderr if stream is None else stream
    show = total > 0 and getattr(stream, "isatty", lambda: False)()
    start = time.monotonic()
    for k, item in enumerate(items, 1):
        yield item
        if show:
            done = k / total
            eta = (time.monotonic() - start) * (1 - done) / done
            bar = "#" * int(30 * done) + "." * (30 - int(30 * done))
            stream.write(f"\r{label}  {k}/{total}  [{bar}]  eta {eta:5.0f} s")
            stream.flush()
    if show:
        stream.write("\n")
        stream.flush()
