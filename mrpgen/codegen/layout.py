"""The C body of a kernel with private arrays: reads where first needed, writes where computed.

A kernel that loads every input first and stores every output last keeps hundreds of values
live at once, which the compiler spills to the stack (hexapod7's gradient kernels). Private
arrays (``FunctionSpec.private``: the caller's own scratch, overlapping no other argument) are
read just before their first use and written as soon as their value is known; an entry that
is zero is stored once (not cleared by a loop and written again, which is slower) unless most
entries are. Reads of the other inputs are as lazy, but all of them come before the first
write to an output that is not private, so an output overlapping an input (an in-place call)
still finds the input unchanged, as with the plain layout.
"""

from __future__ import annotations

from sympy.printing.c import C99CodePrinter

from .spec import Lowered


def interleaved_lines(f: Lowered, printer: C99CodePrinter) -> list[str]:
    """C statements of ``f``: lazy reads, early writes (see the module docstring)."""
    private = set(f.spec.private)
    pos = {s: k for k, (s, _) in enumerate(f.body)}
    rank = {s: k for k, (_, _, s) in enumerate(f.reads)}
    pending = {s: (arr, i) for arr, i, s in f.reads}
    public_left = sum(arr not in private for arr, _, _ in f.reads)
    lines: list[str] = []
    held: list[str] = []  # writes to public outputs waiting for the last public read

    def load(expr) -> None:
        nonlocal public_left
        for v in sorted((v for v in expr.free_symbols if v in pending), key=rank.__getitem__):
            arr, i = pending.pop(v)
            public_left -= arr not in private
            lines.append(f"const double {v} = {arr}[{i}];")
        if not public_left and held:
            lines.extend(held)
            held.clear()

    def store(line: str, arr: str) -> None:
        (held if public_left and arr not in private else lines).append(line)

    for o in f.spec.outputs:  # zeros: one store each, or a loop first where most entries are
        zeros = [i for arr, i, e in f.writes if arr == o.name and e == 0]
        if 2 * len(zeros) > len(o.exprs):  # (a zeroed entry written again is slower)
            store(f"for (i = 0; i < {len(o.exprs)}; ++i) {o.name}[i] = 0.0;", o.name)
        else:
            for i in zeros:
                store(f"{o.name}[{i}] = 0.0;", o.name)
    after: dict[int, list[tuple[str, int, object]]] = {}
    for arr, i, e in f.writes:
        if e != 0:
            deps = [pos[v] for v in e.free_symbols if v in pos]
            after.setdefault(max(deps, default=-1), []).append((arr, i, e))

    def flush(k: int) -> None:
        for arr, i, e in after.get(k, []):
            load(e)
            store(f"{arr}[{i}] = {printer.doprint(e)};", arr)

    flush(-1)
    for k, (s, e) in enumerate(f.body):
        load(e)
        lines.append(f"const double {s} = {printer.doprint(e)};")
        flush(k)
    lines.extend(held)
    return lines
