"""Function specs: what a generated function computes, independent of the target language.

A spec names its inputs (array name -> symbols) and outputs (array name -> expressions) and
points at the straight-line program the expressions may refer to. :func:`lower` turns it into a
:class:`Lowered` function: the needed program statements, one joint CSE over all of them, in a
deterministic dependency order, with the op count. Printers only print ``Lowered`` objects.
"""

from __future__ import annotations

import heapq
from dataclasses import dataclass

import sympy as sp

from ..errors import MrpgenError
from ..model.slp import Program


@dataclass(frozen=True)
class Output:
    name: str
    exprs: tuple[sp.Expr, ...]
    doc: str
    #: checked for finiteness before the function returns OK; intermediate arrays another
    #: kernel consumes are not (a non-finite entry reaches that kernel's checked outputs)
    checked: bool = True


@dataclass(frozen=True)
class FunctionSpec:
    name: str
    doc: str
    inputs: tuple[tuple[str, tuple[sp.Symbol, ...]], ...]
    outputs: tuple[Output, ...]
    static: bool = False  # internal helper (C: static, not in the header)
    #: arrays that are the caller's own scratch, never overlapping another argument: the C
    #: reads them where first needed and writes them where computed (codegen.layout); empty:
    #: every read first, every write last
    private: tuple[str, ...] = ()


@dataclass(frozen=True)
class Lowered:
    spec: FunctionSpec
    #: (input array, index, symbol) for every input symbol the body reads
    reads: tuple[tuple[str, int, sp.Symbol], ...]
    body: tuple[tuple[sp.Symbol, sp.Expr], ...]
    writes: tuple[tuple[str, int, sp.Expr], ...]
    ops: int


def lower(spec: FunctionSpec, program: Program) -> Lowered:
    """Collect needed statements, CSE them jointly with the outputs, order by dependency."""
    defs = dict(program.statements)
    order = {sym: i for i, (sym, _) in enumerate(program.statements)}
    outputs = [e for o in spec.outputs for e in o.exprs]
    # program symbols among the inputs (a tape of values another kernel computed) are read,
    # not recomputed
    given = {sym for _, syms in spec.inputs for sym in syms}
    needed: set[sp.Symbol] = set()
    stack = [s for e in outputs for s in e.free_symbols if s in defs and s not in given]
    while stack:
        s = stack.pop()
        if s not in needed:
            needed.add(s)
            stack.extend(u for u in defs[s].free_symbols
                         if u in defs and u not in needed and u not in given)
    stmts = sorted(needed, key=order.__getitem__)

    exprs = [defs[s] for s in stmts] + outputs
    repl, reduced = sp.cse(exprs, symbols=sp.numbered_symbols("c", real=True), order="none")
    body_defs: dict[sp.Symbol, sp.Expr] = dict(repl)
    body_defs.update(zip(stmts, reduced[: len(stmts)]))
    outs = reduced[len(stmts):]
    body = _topological([(s, e) for s, e in repl] + list(zip(stmts, reduced[: len(stmts)])))
    body, outs = _drop_aliases(body, outs)

    inputs = {sym: (arr, i) for arr, syms in spec.inputs for i, sym in enumerate(syms)}
    used = set().union(*(e.free_symbols for _, e in body), *(e.free_symbols for e in outs))
    unknown = used - set(inputs) - set(body_defs)
    if unknown:  # PyDy-style loud check: every free symbol must be an input
        raise MrpgenError(f"internal error: function {spec.name} uses symbols that are not "
                          f"inputs: {', '.join(sorted(map(str, unknown)))}")
    reads = tuple(sorted(((inputs[s][0], inputs[s][1], s) for s in used if s in inputs),
                         key=lambda t: ([a for a, _ in spec.inputs].index(t[0]), t[1])))
    writes, k = [], 0
    for o in spec.outputs:
        for i in range(len(o.exprs)):
            writes.append((o.name, i, outs[k]))
            k += 1
    ops = sum(sp.count_ops(e) for _, e in body) + sum(sp.count_ops(e) for e in outs)
    return Lowered(spec, reads, tuple(body), tuple(writes), int(ops))


def _drop_aliases(body, outs):
    """Statements that only rename another symbol (``s2 = c0``) are substituted away."""
    alias: dict[sp.Symbol, sp.Expr] = {}
    kept = []
    for s, e in body:
        e = e.xreplace(alias) if alias else e
        if e.is_Symbol:
            alias[s] = e
        else:
            kept.append((s, e))
    if alias:
        outs = [e.xreplace(alias) for e in outs]
    return kept, outs


def _topological(stmts: list[tuple[sp.Symbol, sp.Expr]]) -> list[tuple[sp.Symbol, sp.Expr]]:
    """Kahn's algorithm, smallest original position first: deterministic and valid."""
    pos = {s: i for i, (s, _) in enumerate(stmts)}
    deps = {s: {u for u in e.free_symbols if u in pos} for s, e in stmts}
    users: dict[sp.Symbol, list[sp.Symbol]] = {s: [] for s, _ in stmts}
    for s, ds in deps.items():
        for u in ds:
            users[u].append(s)
    missing = {s: len(ds) for s, ds in deps.items()}
    ready = [pos[s] for s, n in missing.items() if n == 0]
    heapq.heapify(ready)
    out = []
    while ready:
        s, e = stmts[heapq.heappop(ready)]
        out.append((s, e))
        for u in users[s]:
            missing[u] -= 1
            if missing[u] == 0:
                heapq.heappush(ready, pos[u])
    if len(out) != len(stmts):
        raise MrpgenError("internal error: cyclic straight-line program")
    return out
