"""Render lowered functions into the C library and the Python module through jinja2 templates."""

from __future__ import annotations

import jinja2
import sympy as sp

from .. import __version__
from ..model import SymbolicModel
from ..model.schemes import scheme_label
from .escape import FILTERS
from .layout import interleaved_lines
from .printers import CPrinter, PyPrinter
from .sources import runtime_files, template_dir
from .spec import Lowered


def environment() -> jinja2.Environment:
    """The templates' environment; free text goes through the escaping filters of
    :mod:`.escape` (``c_comment``, ``c_string``, ``py_doc``, ``py_comment``)."""
    env = jinja2.Environment(loader=jinja2.FileSystemLoader(str(template_dir())),
                             keep_trailing_newline=True, trim_blocks=True,
                             lstrip_blocks=True, undefined=jinja2.StrictUndefined)
    env.filters.update(FILTERS)
    return env


def c_lines(f: Lowered, printer: CPrinter) -> list[str]:
    """The C body: reads, statements, and the writes of non-zero entries (the outputs holding
    zeros are cleared by a loop first: a sparse Jacobian is not a column of `= 0.0` lines)."""
    if f.spec.private:
        return interleaved_lines(f, printer)
    lines = [f"const double {s} = {arr}[{i}];" for arr, i, s in f.reads]
    lines += [f"const double {s} = {printer.doprint(e)};" for s, e in f.body]
    for o in f.spec.outputs:
        if any(e == 0 for arr, _, e in f.writes if arr == o.name):
            lines.append(f"for (i = 0; i < {len(o.exprs)}; ++i) {o.name}[i] = 0.0;")
    lines += [f"{arr}[{i}] = {printer.doprint(e)};" for arr, i, e in f.writes if e != 0]
    return lines


def py_lines(f: Lowered, printer: PyPrinter) -> list[str]:
    lines = [f"{s} = {arr}[{i}]" for arr, i, s in f.reads]
    lines += [f"{s} = {printer.doprint(e)}" for s, e in f.body]
    return lines


def _module(line: str) -> str:
    """Scalar math.* calls -> m.* (the kernel's math module argument: math for floats, numpy
    for batches; the printer emits no other 'math.' token)."""
    return line.replace("math.", "m.")


def py_outputs(f: Lowered, printer: PyPrinter) -> list[tuple[str, list[str]]]:
    out: dict[str, list[str]] = {}
    for arr, _, e in f.writes:
        out.setdefault(arr, []).append(printer.doprint(sp.sympify(e)))
    return list(out.items())


def context(model: SymbolicModel, lowered: list[Lowered], model_hash: str) -> dict:
    robot = model.robot
    c, py = CPrinter(), PyPrinter()
    names = robot.actuator_names
    funcs = []
    for f in lowered:
        body = c_lines(f, c)
        funcs.append({
            "name": f.spec.name, "doc": f.spec.doc, "static": f.spec.static, "ops": f.ops,
            "inputs": [a for a, _ in f.spec.inputs],
            "outputs": [{"name": o.name, "size": len(o.exprs), "doc": o.doc,
                         "checked": o.checked} for o in f.spec.outputs],
            "unused": [a for a, _ in f.spec.inputs if a not in {r[0] for r in f.reads}],
            "c_body": body,
            "c_loop": any(line.startswith("for (i = 0;") for line in body),
            # one Python body for floats (m=math) and for numpy batches (m=np)
            "py_body": [_module(line) for line in py_lines(f, py)],
            "py_out": [(n, [_module(v) for v in vals]) for n, vals in py_outputs(f, py)],
        })
    ctx = {
        # no file name or folder: the output depends on the robot's content only
        "robot": robot, "version": __version__,
        "name": robot.name, "NAME": robot.name.upper(),
        "model_hash": model_hash, "functions": funcs,
        "total_ops": sum(f.ops for f in lowered),
        "m": robot.m, "npassive": robot.npassive, "dof": robot.dof, "rho": robot.rho,
        "npose": len(robot.pose_names),
        "nparams": len(robot.parameters), "subsets": model.subsets,
        "schemes": [{"s": s, "label": scheme_label(s, names)} for s in model.schemes],
        "nominal": [repr(float(p.nominal)) for p in robot.parameters],
        "calibrate": [int(p.calibrate) for p in robot.parameters],
        "home": [repr(float(v)) for v in robot.home_pose],
        "strokes": [(repr(float(leg.stroke[0])), repr(float(leg.stroke[1])))
                    if leg.stroke else ("-HUGE_VAL", "HUGE_VAL") for leg in robot.legs],
        "max_passive": max(len(s.passive) for s in model.schemes),
        "glue": model.glue is not None,
        "nminors": len(model.glue.minor_inputs) if model.glue else 0,
        "subset_minors": model.glue.subset_minors if model.glue else [],
        "subset_rows": ([list(r) for r in model.glue.subset_rows] if model.glue else
                        [list(r) + list(range(robot.m, robot.m + robot.npassive))
                         for r in model.subsets] if model.chain is not None else []),
        "ntape": len(model.glue.tape) if model.glue else 0,
        "nk": len(model.glue.minors) if model.glue else 0,
        "orientation": robot.dim,  # the pose is (position[dim], orientation...)
        # chain robots: the configuration is (platform pose, joint coordinates)
        "nplatform": robot.nplatform, "chain": model.chain is not None,
    }
    ctx["banner"] = env_banner().render(ctx).strip().splitlines()
    return ctx


def env_banner() -> jinja2.Template:
    return environment().get_template("banner.j2")


def render(model: SymbolicModel, lowered: list[Lowered], model_hash: str) -> dict[str, str]:
    """File name -> text of every generated file."""
    env = environment()
    ctx = context(model, lowered, model_hash)
    n = model.robot.name
    return {
        **runtime_files(),
        f"{n}.h": env.get_template("c/robot.h.j2").render(ctx),
        f"{n}.c": env.get_template("c/robot.c.j2").render(ctx),
        f"{n}_calibrate.c": env.get_template("c/calibrate_main.c.j2").render(ctx),
        "Makefile": env.get_template("c/Makefile.j2").render(ctx),
        "__init__.py": env.get_template("python/robot.py.j2").render(ctx),
        "cbinding.py": env.get_template("python/cbinding.py.j2").render(ctx),
        "calibration.py": env.get_template("python/calibration.py.j2").render(ctx),
    }
