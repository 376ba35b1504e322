"""Command line: a thin layer over description, model, codegen and reference."""

from __future__ import annotations

import argparse
import json
import math
import os
import sys

from . import __version__
from .errors import MrpgenError, one_line
from .expr import MAX_LITERAL
from .limits import MAX_ITER, MAX_NOISE, MIN_NOISE, NotFinite, parse_integer, parse_number


def cmd_build(args) -> int:
    from .codegen.build import build

    res = build(args.robot, args.output, compile=not args.no_compile, closures=args.closures)
    r = res.robot
    for w in r.warnings:
        print(f"mrpgen: warning: {r.path}: {w}", file=sys.stderr)
    if args.json:
        print(json.dumps({"robot": r.name, "m": r.m, "dof": r.dof, "rho": r.rho,
                          "schemes": len(res.model.schemes),
                          "subsets": len(res.model.subsets), "parameters": len(r.parameters),
                          "functions": len(res.lowered), "ops": res.ops,
                          "files": sorted(res.files), "output": str(res.out_dir),
                          "timings": res.timings, "warnings": list(r.warnings)}, indent=1))
        return 0
    print(f"{r.name}: m = {r.m} actuators, dof = {r.dof}, rho = {r.rho}, "
          f"{len(res.model.schemes)} schemes, {len(res.model.subsets)} distinct indicators, "
          f"{len(r.parameters)} parameters")
    print(f"  {len(res.lowered)} functions, {res.ops} ops; wrote "
          f"{', '.join(sorted(res.files))} to {res.out_dir}/")
    stages = ", ".join(f"{k} {v:.2f} s" for k, v in res.timings.items())
    print(f"  time: {stages}; total {sum(res.timings.values()):.2f} s")
    return 0


def cmd_schemes(args) -> int:
    from .description import load
    from .model.schemes import enumerate_schemes, scheme_label, subsets

    robot = load(args.robot)
    names = robot.actuator_names
    subs = subsets(robot.m, robot.dof)
    schemes = enumerate_schemes(robot.m, robot.dof)
    if args.json:
        print(json.dumps({
            "robot": robot.name, "m": robot.m, "dof": robot.dof, "rho": robot.rho,
            "indicators": [[names[i] for i in s] for s in subs],
            "schemes": [{"index": s.index, "locked": [names[i] for i in s.locked],
                         "driver": names[s.driver], "passive": [names[i] for i in s.passive],
                         "indicators": list(s.indicators), "driver_subset": s.driver_subset}
                        for s in schemes]}, indent=2))
        return 0
    print(f"{robot.name}: {len(schemes)} actuation schemes, {len(subs)} distinct indicators")
    for s in schemes:
        inds = ", ".join(f"F{k}" for k in s.indicators)
        print(f"  {s.index:3d}  {scheme_label(s, names)}  (indicator {inds})")
    for k, s in enumerate(subs):
        print(f"  F{k} = det[r of {', '.join(names[i] for i in s)}]")
    return 0


#: largest magnitude of a NAME=VALUE number (a reading, offset or parameter value): the robot
#: file's literal bound (expr.MAX_LITERAL); beyond it the plant and the solvers overflow
MAX_ASSIGNED = MAX_LITERAL


def _assignments(items: list[str], what: str, allowed: tuple[str, ...]) -> dict[str, float]:
    """``--lock/--param/--offset/--true NAME=VALUE`` items: each NAME once, finite values."""
    out = {}
    for item in items or []:
        name, sep, value = item.partition("=")
        if not sep or name not in allowed:
            raise MrpgenError(f"{what} {item!r}: expected NAME=VALUE with NAME one of "
                              f"{', '.join(allowed)}")
        if name in out:
            raise MrpgenError(f"{what} {item!r}: {name} given twice")
        try:
            v = parse_number(value)
        except NotFinite:
            v = math.inf  # nan, inf, 1e999: refused below
        except ValueError:
            raise MrpgenError(f"{what} {item[:80]!r}: {value[:40]!r} is not a number (plain "
                              "ASCII decimal, e.g. 0.25 or 2.5e-1)") from None
        if not abs(v) <= MAX_ASSIGNED:
            raise MrpgenError(f"{what} {item!r}: expected a finite number of magnitude at "
                              f"most {MAX_ASSIGNED:g}")
        out[name] = v
    return out


def _names(text: str | None) -> list[str] | None:
    """``--parameters A,B``: the names in order, each once (as ``calibrate --calibrate``)."""
    return list(dict.fromkeys(text.split(","))) if text else None


def _generated(robot, folder: str | None):
    from .package import load_generated

    return load_generated(robot, folder)


def cmd_mrp(args) -> int:
    import numpy as np

    from .data import SchemeError, scheme_of
    from .description import load
    from .model.schemes import scheme_label

    robot = load(args.robot)
    pkg = _generated(robot, args.generated)
    names = robot.actuator_names
    locked = _assignments(args.lock, "--lock", names)
    params = pkg.NOMINAL.copy()
    for name, value in _assignments(args.param, "--param", robot.parameter_names).items():
        params[robot.parameter_names.index(name)] = value
    try:
        s, k = scheme_of(robot, list(locked), args.driver, args.passive)
    except SchemeError as exc:
        raise MrpgenError(f"no such scheme (see `mrpgen schemes {args.robot}`): "
                          f"--{exc.column if exc.column != 'locked' else 'lock'}: "
                          f"{exc.problem}") from None
    sc = pkg.SCHEMES[s]
    theta = np.zeros(robot.m)
    for n, v in locked.items():
        theta[names.index(n)] = v
    if args.guess:
        if len(args.guess) != len(robot.pose_names):
            raise MrpgenError(f"--guess: expected {len(robot.pose_names)} numbers "
                              f"({', '.join(robot.pose_names)})")
        found = [pkg.mrp(s, theta, args.guess, params, k)]
    else:  # along the curve through the home pose (assembly branch), nearest first
        found = pkg.find_mrps(s, theta, None, params, k) or [
            pkg.mrp(s, theta, None, params, k)]
    res = found[0]
    status = pkg.STATUS[res.status]
    lo, hi = np.asarray(pkg.STROKES, dtype=float).T
    outside = [n for n, t, a, b in zip(names, res.theta, lo, hi)
               if res.status == pkg.OK and not a <= t <= b]
    if outside:  # a model MRP the machine cannot reach
        status = pkg.STATUS[pkg.OUTSIDE_STROKE]
    out = {"scheme": scheme_label(sc, names), "status": status,
           "theta": dict(zip(names, map(float, res.theta))),
           "pose": [float(v) for v in res.x], "pose_names": list(robot.pose_names),
           "others_on_curve": len(found) - 1, "outside_stroke": outside}
    if args.json:
        print(json.dumps(out, indent=2))
    else:
        print(f"{robot.name}: {out['scheme']}: {status}")
        for n in outside:
            q = names.index(n)
            print(f"  {n} = {res.theta[q]:.12g} outside its stroke [{lo[q]:g}, {hi[q]:g}]")
        if res.status == pkg.OK:
            readings = out["theta"].items()
            print("  MRP readings: " + ", ".join(f"{n} = {v:.12g}" for n, v in readings))
            print("  pose: " + ", ".join(f"{n} = {v:.12g}" for n, v in
                                         zip(robot.pose_names, out["pose"])))
            if len(found) > 1:
                print(f"  ({len(found) - 1} more MRP(s) of {args.passive} on this curve)")
    return 0 if res.status == pkg.OK and not outside else 1


def cmd_calibrate(args) -> int:
    from . import calibrate as cal
    from .description import load

    robot = load(args.robot)
    pkg = _generated(robot, args.generated)
    names = args.calibrate.split(",") if args.calibrate else None
    out = cal.run(robot, pkg, args.data, args.use_driver, names, args.engine, args.max_iter,
                  args.dx, not args.no_gauge_fix, noise=args.noise,
                  outlier_threshold=args.outlier_threshold,
                  outlier_test=not args.no_outlier_test, validate=args.validate)
    if args.plot:
        cal.plot(out, args.plot)
    if args.json:
        print(cal.dump(out))
    else:
        cal.print_report(out)
    return 0 if out["status"] == "converged" else 1


def cmd_identify(args) -> int:
    from . import identify as ident
    from .description import load

    robot = load(args.robot)
    pkg = _generated(robot, args.generated)
    if args.data and args.design:
        raise MrpgenError("identify: give a measurement CSV or --design, not both")
    at = None
    if args.param:
        at = pkg.NOMINAL.copy()
        for name, value in _assignments(args.param, "--param", robot.parameter_names).items():
            at[robot.parameter_names.index(name)] = value
    if args.data:
        rec = ident.records_from_csv(robot, pkg, args.data, at)
    elif args.design:
        rec = ident.records_from_design(robot, pkg, args.design, at)
    elif at is not None:
        raise MrpgenError("--param: the candidate set is designed at the nominal parameters; "
                          "give a CSV or --design to analyse elsewhere")
    else:
        rec = ident.candidate_records(robot, pkg, args.per_scheme, args.seed)
    if args.save_design:
        ident.write_design(pkg, rec, args.save_design)
    names = _names(args.parameters)
    out = ident.analyse(robot, pkg, rec, names, args.noise, args.dx, args.rank_tol)
    if args.plot:
        ident.plot(out, args.plot)
    if args.json:
        print(ident.dump(out))
    else:
        ident.print_report(out)
    return 0


def cmd_simulate(args) -> int:
    from .description import load
    from .experiments import simulate as sim

    robot = load(args.robot)
    pkg = _generated(robot, args.generated)
    plant = sim.plant(robot, pkg, _assignments(args.true, "--true", robot.parameter_names),
                      args.seed)
    if getattr(args, "design", None):
        return _simulate_design(args, robot, pkg, plant.params)
    if args.mrps is not None and (args.points or "design") in ("design", "check"):
        from .experiments.design import CHECK_POOL

        _near_home("--mrps", args.mrps, args.mrps * (CHECK_POOL if args.points == "check"
                                                      else 1))
    if args.check:
        raise MrpgenError("simulate --check: measures a plan's check points, give --design "
                          "plan.json (or design check points here with --points check)")
    todo = sim.pairs(robot, pkg, args.scheme, args.watch)
    points = args.points or sim.default_points(robot, args.scheme, args.mrps)
    enc = _encoder(args, robot)
    res = sim.run(robot, pkg, plant.params, points, todo, enc, mrps=args.mrps,
                  seed=args.seed, method=args.method)
    sim.write_csv(res.records, args.output, robot)
    side = f"{args.output}.plant.json"
    sim.write_plant(robot, pkg, plant, side)
    for line in res.notes:
        print(f"  dropped: {line}", file=sys.stderr)
    for r in res.rejected:
        print(f"  rejected: {r}", file=sys.stderr)
    schemes = len({s for s, _ in todo})
    if args.json:
        print(json.dumps({"records": len(res.records), "output": args.output,
                          "rejected": [str(r) for r in res.rejected], "dropped": res.notes,
                          "schemes": schemes, "watched": len(todo), "plant": side,
                          "plant_parameters": dict(zip(robot.parameter_names,
                                                       map(float, plant.params)))}, indent=1))
        return 0 if res.records else 1
    print(f"{len(res.records)} MRP records written to {args.output} ({len(res.rejected)} "
          f"points rejected; points {points}, {schemes} scheme(s), {len(todo)} watched "
          "actuator(s)); plant parameters "
          + ", ".join(f"{n} = {v:.6g}" for n, v in zip(robot.parameter_names, plant.params))
          + f" ({plant.describe()}; also in {side})")
    return 0 if res.records else 1


def _encoder(args, robot):
    """The simulated encoders of `simulate`: --dx, --noise, --offset, --random-phase, --seed."""
    import numpy as np

    from .experiments.plant import Encoder

    rng = np.random.default_rng(args.seed)
    offsets = np.zeros(robot.m)
    for n, v in _assignments(args.offset, "--offset", robot.actuator_names).items():
        offsets[robot.actuator_names.index(n)] = v
    return Encoder(dx=args.dx, offsets=offsets, sigma=args.noise, rng=rng,
                   phase=rng.uniform(0.0, args.dx, robot.m) if args.random_phase else 0.0)


def _simulate_design(args, robot, pkg, params) -> int:
    """``simulate --design plan.json`` (mrpgen.experiments.plan.simulate)."""
    from .experiments import plan

    if args.scheme:
        raise MrpgenError("simulate: give --design or --scheme, not both")
    enc = _encoder(args, robot)
    key = "check" if args.check else "points"
    records, rejected, weights = plan.simulate(robot, pkg, params, args.design, enc,
                                               method=args.method, key=key)
    plan.write_csv(records, weights, args.output, robot)
    if args.json:
        print(json.dumps({"records": len(records), "output": args.output,
                          "design": args.design, "points": key,
                          "rejected": [r.reason for r in rejected],
                          "plant_parameters": dict(zip(robot.parameter_names,
                                                       map(float, params)))}, indent=1))
        return 0 if records else 1
    for r in rejected:
        print(f"  rejected: {r.reason}", file=sys.stderr)
    print(f"{len(records)} MRP records written to {args.output} from {args.design}"
          f"{' (its check points)' if args.check else ''}"
          f" ({len(rejected)} points rejected); plant parameters "
          + ", ".join(f"{n} = {v:.6g}" for n, v in zip(robot.parameter_names, params)))
    return 0 if records else 1


def cmd_plan(args) -> int:
    from .description import load
    from .experiments import plan

    robot = load(args.robot)
    pkg = _generated(robot, args.generated)
    names = _names(args.parameters)
    _plan_bounds(args, robot, pkg)
    log = None if args.json else (lambda text: print(f"  {text}", file=sys.stderr))
    out = plan.plan(robot, pkg, args.mrps, names, args.dx, args.criterion, args.seed,
                    do_refine=not args.no_refine, grid=args.grid, log=log,
                    processes=args.processes, check=args.check)
    plan.write(out, args.output)
    if args.map:
        from .experiments import report

        report.plan_map(robot, pkg, out, args.map)
    if args.json:
        print(json.dumps({k: v for k, v in out.items() if k != "points"}, indent=1))
    else:
        plan.print_summary(out)
        print(f"  wrote {args.output}")
    return 0


#: MRPs designed near home by one command at most (`simulate --points design|check`, `plan
#: --check`, a spatial plan's candidates): 0.05-0.2 s each, so minutes, not hours
MAX_NEAR_HOME = 5000


#: work bounds of the count options, each measured on the shipped robots on this 2-core
#: machine (README, "Command-line input"): a run at the bound takes minutes, not hours
MAX_SAMPLES = 1000  # verify: 0.2 s a sample on octapod8 (2000: 395 s), 0.04 s on hexapod7
MAX_TRIALS = 100  # fig4: 7-30 s a trial (the docs' 100: ~12 min on 2 processes)
MAX_PER_SCHEME = 20  # identify (spatial): ~12 s per candidate per scheme on octapod8
MAX_PLAN_MRPS = 1000  # plan: the greedy choice of 1000 from 10584 candidates costs < 10 s
MAX_PROCESSES = 64  # plan: worker processes (each loads the package)
MAX_ITERATIONS = 1000  # calibrate: Gauss-Newton steps (a step is one pass over the records)


def _near_home(option: str, n: int, designs: int, what: str = "asks") -> None:
    """Refuse ``option`` ``n`` at once when it asks for more than MAX_NEAR_HOME designs."""
    if designs > MAX_NEAR_HOME:
        raise MrpgenError(f"{option} {n}: {what} for {designs} MRPs designed near home, at "
                          f"most {MAX_NEAR_HOME} per run")


def _plan_bounds(args, robot, pkg) -> None:
    """``plan --mrps N --check C``: refused before any work when the candidates cannot give N
    MRPs (planar: the grid's points times the (scheme, watched) pairs; spatial:
    plan.SPATIAL_MAX_CANDIDATES) or when C asks for more than MAX_NEAR_HOME designs near
    home."""
    from .experiments import design, plan

    pairs = len(plan._pairs(pkg))
    if robot.space == "planar" and not robot.chains:
        grid = args.grid or plan.GRID
        most = grid ** robot.dim * pairs
        if args.mrps > most:
            raise MrpgenError(f"--mrps {args.mrps}: at most {most} feasible candidate MRPs "
                              f"({grid}^{robot.dim} grid points x {pairs} (scheme, watched) "
                              "pairs); plan fewer or raise --grid")
    elif args.mrps > plan.SPATIAL_MAX_CANDIDATES:
        raise MrpgenError(f"--mrps {args.mrps}: a spatial plan chooses from at most "
                          f"{plan.SPATIAL_MAX_CANDIDATES} candidate MRPs designed near home")
    if args.mrps > MAX_PLAN_MRPS:
        raise MrpgenError(f"--mrps {args.mrps}: at most {MAX_PLAN_MRPS} MRPs per plan "
                          "(a bound on the work of one run)")
    _near_home("--check", args.check, design.CHECK_POOL * args.check)


def cmd_fig4(args) -> int:
    import json as _json
    from pathlib import Path

    from .description import load
    from .experiments import fig4

    robot = load(args.robot)
    pkg = _generated(robot, args.generated)
    if robot.name != "fourrpr":
        raise MrpgenError(f"{args.robot}: fig4 reproduces the paper's 4RPR experiment "
                          "(docs/method.md §8); this robot is not the 4RPR")
    out = Path(args.output)
    res = fig4.run(robot, pkg, out, args.iterations)
    if args.json:
        summary = {"fig4": _json.loads((out / "fig4.json").read_text())}
        if args.trials:
            folder = Path(args.generated) if args.generated else Path("generated") / robot.name
            summary["offset_study"] = fig4.offset_study(robot, folder, args.dx, args.trials,
                                                        args.seed)
            (out / "offset_study.json").write_text(_json.dumps(summary["offset_study"],
                                                               indent=2))
            (out / "offset_study.md").write_text(fig4.study_table(summary["offset_study"]))
        print(_json.dumps(summary, indent=1))
        return 0
    print("Fig. 4 (mean |pi_v - pi_true| per iteration v), plant pi0 + (dL, -dL, -dL, -dL, dL)")
    print((out / "fig4.md").read_text(), end="")
    for c in res["curves"].values():
        for f in c["failures"]:
            print(f"  measurement failed: {f}")
    if args.trials:
        folder = Path(args.generated) if args.generated else Path("generated") / robot.name
        st = fig4.offset_study(robot, folder, args.dx, args.trials, args.seed)
        (out / "offset_study.json").write_text(_json.dumps(st, indent=2))
        (out / "offset_study.md").write_text(fig4.study_table(st))
        print()
        print(fig4.study_table(st), end="")
    print(f"wrote {out}/fig4.png, fig4.md, fig4.json" + (", offset_study.md/.json"
                                                         if args.trials else ""))
    return 0


def cmd_verify(args) -> int:
    from .verify import verify

    return verify(args.robot, args.generated, args.samples, args.seed, args.json)


class _Parser(argparse.ArgumentParser):
    """argparse with one-line errors (no usage block): ``mrpgen: error: ...``."""

    def error(self, message: str):
        print(f"mrpgen: error: {self.prog}: {one_line(message)} (see {self.prog} --help)",
              file=sys.stderr)
        raise SystemExit(2)


def _int_in(lo: int, hi: int, bound: str | None = None):
    """An integer option in lo..hi; ``bound``: the option whose upper end bounds the work of
    a run (its message says so)."""
    def parse(text: str) -> int:
        try:
            value = parse_integer(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{text[:40]!r} is not an integer (plain ASCII "
                                             "digits)") from None
        if bound and value > hi:
            raise argparse.ArgumentTypeError(f"{bound} {value}: more than {hi}, the bound "
                                             f"on the work of one run ({lo}..{hi})")
        if not lo <= value <= hi:
            raise argparse.ArgumentTypeError(f"{value} outside {lo}..{hi}")
        return value
    parse.__name__ = "integer"
    return parse


def _finite(minimum: float | None = None, maximum: float | None = None):
    def parse(text: str) -> float:
        try:
            value = parse_number(text)
        except NotFinite:
            value = math.inf  # nan, inf, 1e999: refused as not finite below
        except ValueError:
            raise argparse.ArgumentTypeError(f"{text[:40]!r} is not a number (plain ASCII "
                                             "decimal, e.g. 0.25 or 2.5e-1)") from None
        if not math.isfinite(value) or (minimum is not None and value < minimum):
            bound = "" if minimum is None else f" >= {minimum:g}"
            raise argparse.ArgumentTypeError(f"{text[:40]!r} is not a finite number{bound}")
        if maximum is not None and value > maximum:
            raise argparse.ArgumentTypeError(f"{text[:40]!r} is larger than {maximum:g}")
        return value
    parse.__name__ = "number"
    return parse




def _noise(text: str) -> float:
    value = _finite(0.0, MAX_NOISE)(text)
    if 0.0 < value < MIN_NOISE:
        raise argparse.ArgumentTypeError(f"{text[:40]!r} is neither 0 nor at least "
                                         f"{MIN_NOISE:g}")
    return value


_noise.__name__ = "number"


def _figure(text: str) -> str:
    """``--plot/--map FILE``: a file name whose suffix names a figure format Matplotlib writes
    (it would append .png to any other name, or to a folder's), in a folder that exists;
    checked before the work that draws it."""
    from pathlib import Path

    from matplotlib.backend_bases import FigureCanvasBase

    formats = sorted(FigureCanvasBase.get_supported_filetypes())
    path = Path(text)
    if not text or path.is_dir() or text.endswith(("/", os.sep)):
        raise argparse.ArgumentTypeError(f"{text[:80]!r}: expected a file name, e.g. plot.png")
    if path.suffix.lower().lstrip(".") not in formats:
        raise argparse.ArgumentTypeError(f"{text[:80]!r}: expected a file name ending in a "
                                         f"figure format ({', '.join(formats)})")
    if not path.resolve().parent.is_dir():
        raise argparse.ArgumentTypeError(f"{text[:80]!r}: no folder {str(path.parent)[:80]!r}")
    return text


#: options naming files a command reads, and files it writes (folders are the build's and
#: fig4's own business: build refuses a folder it did not generate)
INPUT_OPTIONS = ("robot", "data", "validate", "design", "points", "closures")
OUTPUT_OPTIONS = ("output", "plot", "map", "save_design")


def _outputs_are_not_inputs(args) -> None:
    """Refuse a command whose output file is one of its input files (``simulate -o
    robot.yaml`` replaced the robot file by a CSV)."""
    if args.command in ("build", "fig4"):
        return
    inputs = {}
    for opt in INPUT_OPTIONS:
        value = getattr(args, opt, None)
        if isinstance(value, str) and value and os.path.isfile(value):
            inputs.setdefault(os.path.realpath(value), (opt, value))
    outputs = [(opt, getattr(args, opt, None)) for opt in OUTPUT_OPTIONS]
    if args.command == "simulate" and args.output:
        outputs.append(("output", f"{args.output}.plant.json"))
    for opt, value in outputs:
        if value is not None and (not value or os.path.isdir(value)):
            raise MrpgenError(f"--{opt.replace('_', '-')} {value!r}: expected a file name "
                              f"({'a folder' if value else 'empty'})")
        if isinstance(value, str) and os.path.realpath(value) in inputs:
            what, name = inputs[os.path.realpath(value)]
            flag = {"robot": "the robot file", "data": "the measurement file"}.get(
                what, f"--{what.replace('_', '-')}")
            raise MrpgenError(f"{value}: is {flag} {name!r} too: writing it would destroy "
                              "an input; choose another output file")
        if isinstance(value, str) and not os.path.isdir(os.path.dirname(value) or "."):
            raise MrpgenError(f"--{opt.replace('_', '-')} {value!r}: no folder "
                              f"{os.path.dirname(value)!r} (checked before the work)")


ROBOT_HELP = "robot description (YAML)"


def parser() -> argparse.ArgumentParser:
    p = _Parser(prog="mrpgen", description="Symbolic code generation for the "
                "self-calibration of redundantly actuated PKM.")
    p.add_argument("--version", action="version", version=f"mrpgen {__version__}")
    sub = p.add_subparsers(dest="command", required=True, parser_class=_Parser)
    b = sub.add_parser("build", help="derive the model and write generated/<robot>/")
    b.add_argument("robot", help="robot description (YAML, or a URDF with --closures)")
    b.add_argument("--closures", metavar="SIDECAR",
                   help="loop-closure sidecar of a URDF robot (docs/robot-format.md §14)")
    b.add_argument("-o", "--output", help="output folder (default generated/<robot name>)")
    b.add_argument("--no-compile", action="store_true", help="do not compile the C library")
    b.add_argument("--json", action="store_true", help="print the summary as JSON")
    b.set_defaults(func=cmd_build)
    s = sub.add_parser("schemes", help="list the actuation schemes and indicators")
    s.add_argument("robot", help=ROBOT_HELP)
    s.add_argument("--json", action="store_true", help="print the schemes as JSON")
    s.set_defaults(func=cmd_schemes)
    m = sub.add_parser("mrp", help="locate the model MRP of a passive actuator")
    m.add_argument("robot", help=ROBOT_HELP)
    m.add_argument("--lock", action="append", metavar="NAME=VALUE", help="a locked actuator "
                   "and its reading (dof-1 of them)")
    m.add_argument("--driver", required=True, help="the driven actuator (its name)")
    m.add_argument("--passive", required=True, help="the watched actuator whose MRP is "
                   "located (its name)")
    m.add_argument("--guess", type=_finite(), nargs="+", help="start pose (default: search along "
                   "the curve through the home pose)")
    m.add_argument("--param", action="append", metavar="NAME=VALUE",
                   help="a parameter value other than nominal")
    m.add_argument("-g", "--generated", help="generated folder (default generated/<robot>)")
    m.add_argument("--json", action="store_true", help="print the MRP as JSON")
    m.set_defaults(func=cmd_mrp)
    c = sub.add_parser("calibrate", help="estimate the parameters from measured MRPs (CSV)")
    c.add_argument("robot", help=ROBOT_HELP)
    c.add_argument("data", help="measurement CSV (docs/data-format.md)")
    c.add_argument("--use-driver", action="store_true", help="the driver reading at the MRP "
                   "as a second residual")
    c.add_argument("--calibrate", metavar="NAME,NAME", help="parameters to estimate (default: "
                   "those the robot file marks)")
    c.add_argument("--engine", choices=("python", "c"), default="python",
                   help="calibration driver: the generated Python module or the compiled C "
                   "(the same estimate; default python)")
    c.add_argument("--max-iter", type=_int_in(0, MAX_ITERATIONS, "--max-iter"),
                   default=MAX_ITER, help=f"Gauss-Newton iterations at most "
                   f"(0..{MAX_ITERATIONS}, default {MAX_ITER}; 0: evaluate at the start "
                   "parameters, no step)")
    c.add_argument("--dx", type=_noise, help="encoder resolution [m]: per-record "
                   "residuals in units of dx (default: metres); without --noise also the "
                   "noise model, sigma = dx/sqrt(12) on every reading")
    c.add_argument("--noise", metavar="SIGMA|KIND=SIGMA,...", help="reading noise [m]: one "
                   "value, or per kind locked=,driver=,passive= (a plain value: the default "
                   "of the others); sigma of the estimate propagated from it, and the outlier "
                   "test")
    c.add_argument("--outlier-threshold", type=_finite(0.0), metavar="T", help="exclude the "
                   "record of the largest |normalised residual| beyond T and re-fit, repeated "
                   "(default 4 with a noise model; without one the residuals are normalised "
                   "by a robust scale and the test runs only when T is given)")
    c.add_argument("--no-outlier-test", action="store_true", help="use every record")
    c.add_argument("--validate", metavar="CSV", help="held-out measurement file: predict "
                   "every record with the estimate, per-record and rms errors")
    c.add_argument("--no-gauge-fix", action="store_true", help="on a rank-deficient set stop "
                   "(no estimate) instead of holding the parameters outside the base set")
    c.add_argument("--plot", metavar="PNG", type=_figure, help="plot of the per-iteration "
                   "parameter changes and the per-record residuals")
    c.add_argument("-g", "--generated", help="generated folder (default generated/<robot>)")
    c.add_argument("--json", action="store_true", help="print the estimate, sigma, rank, "
                   "per-record residuals and flags as JSON")
    c.set_defaults(func=cmd_calibrate)
    i = sub.add_parser("identify", help="identifiability of a set of MRPs: rank, base "
                       "parameter set, named gauge freedoms, observability, predicted sigma")
    i.add_argument("robot", help=ROBOT_HELP)
    i.add_argument("data", nargs="?", help="measurement CSV (default: a dense candidate set "
                   "of design points over all schemes)")
    i.add_argument("--design", metavar="JSON", help="design file of MRPs to analyse "
                   "(docs/identify.md)")
    i.add_argument("--save-design", metavar="JSON", help="write the analysed MRPs as a "
                   "design file")
    i.add_argument("--parameters", metavar="NAME,NAME", help="parameters to identify "
                   "(default: those the robot file marks)")
    noise = i.add_mutually_exclusive_group()
    noise.add_argument("--noise", type=_noise, help="standard deviation of every "
                       "reading [m] (passive and locked)")
    noise.add_argument("--dx", type=_noise, help="quantisation step of every encoder "
                       "[m]: sigma = dx/sqrt(12)")
    i.add_argument("--param", action="append", metavar="NAME=VALUE", help="a parameter "
                   "value other than nominal where J is taken (e.g. the calibrated estimate)")
    i.add_argument("--rank-tol", type=_finite(0.0, 1.0), help="relative singular-value tolerance "
                   "of the rank (default: the calibration driver's, 1e-9)")
    i.add_argument("--per-scheme", type=_int_in(1, MAX_PER_SCHEME, "--per-scheme"),
                   help="candidate MRPs per scheme at most (default: every accepted grid "
                   f"point; spatial robots 4; at most {MAX_PER_SCHEME})")
    i.add_argument("--seed", type=_int_in(0, 2**32 - 1), default=0,
                   help="seed of the spatial candidate sampler")
    i.add_argument("--plot", metavar="PNG", type=_figure, help="plot of the singular values")
    i.add_argument("-g", "--generated", help="generated folder (default generated/<robot>)")
    i.add_argument("--json", action="store_true", help="print the analysis as JSON")
    i.set_defaults(func=cmd_identify)
    sm = sub.add_parser("simulate", help="measure MRPs on the simulated plant (Pinocchio) "
                        "and write a measurement CSV")
    sm.add_argument("robot", help=ROBOT_HELP)
    sm.add_argument("--points", help="design (MRPs designed near home, any robot), check "
                    "(held-out check points for calibrate --validate: the third of the MRPs "
                    "designed near home whose readings' noise moves the prediction least), "
                    "grid, circle (the paper's 4RPR sets) or a CSV file of points x,y[,z] "
                    "(default: grid for the 4RPR with its default schemes and no --mrps, else "
                    "design)")
    sm.add_argument("--scheme", action="append", help="scheme label or index, repeatable "
                    "(default: the paper's two schemes for the 4RPR, every scheme otherwise)")
    sm.add_argument("--watch", action="append", metavar="NAME", help="measure only this "
                    "watched actuator of each scheme, repeatable (default: every watched one, "
                    "one record each)")
    sm.add_argument("--mrps", type=_int_in(1, MAX_NEAR_HOME, "--mrps"),
                    help="--points design/check: MRPs in all (design: round robin over the "
                    "schemes and watched actuators; "
                    f"default 4 each; at most {MAX_NEAR_HOME} designed, check: 3 per MRP)")
    sm.add_argument("--dx", type=_noise, default=0.0,
                    help="encoder resolution [m] (default 0: exact encoders)")
    sm.add_argument("--noise", type=_noise, default=0.0, help="Gaussian encoder noise sigma")
    sm.add_argument("--offset", action="append", metavar="NAME=VALUE",
                    help="encoder zero offset of an actuator")
    sm.add_argument("--random-phase", action="store_true",
                    help="random sub-count encoder phases (seeded)")
    sm.add_argument("--true", action="append", metavar="NAME=VALUE", help="a plant parameter "
                    "(default for the 4RPR: pi0 + (dL, -dL, -dL, -dL, dL), dL = 1 mm; other "
                    "robots: nominal + 1 mm / 1 mrad of seeded sign on every calibrated one)")
    sm.add_argument("--design", metavar="JSON", help="measure the MRPs of a plan file "
                    "(`mrpgen plan`, docs/plan.md) instead of --points/--scheme")
    sm.add_argument("--check", action="store_true", help="--design: measure the plan's "
                    "check points (`mrpgen plan --check N`) instead of its MRPs")
    sm.add_argument("--method", choices=("sweep", "events"), default="sweep",
                    help="dense driver sweep (the default), or its exact limit (faster)")
    sm.add_argument("--seed", type=_int_in(0, 2**32 - 1), default=0, help="seed of the "
                    "plant's signs, the design sampler and the encoder phases")
    sm.add_argument("-o", "--output", required=True, help="measurement CSV (the plant goes "
                    "to OUTPUT.plant.json)")
    sm.add_argument("-g", "--generated", help="generated folder (default generated/<robot>)")
    sm.add_argument("--json", action="store_true", help="print the summary (records, "
                    "rejected points, plant parameters) as JSON")
    sm.set_defaults(func=cmd_simulate)
    pl = sub.add_parser("plan", help="choose schemes and design points that maximise the "
                        "information of a calibration experiment (docs/plan.md)")
    pl.add_argument("robot", help=ROBOT_HELP)
    pl.add_argument("--mrps", type=_int_in(1, 100_000), required=True,
                    help="number of MRPs to plan (at most the candidates: planar robots "
                    "grid^2 x the (scheme, watched) pairs; spatial ones 2500 candidates "
                    f"near home; and at most {MAX_PLAN_MRPS})")
    pl.add_argument("--parameters", metavar="A,B,...", help="parameters to calibrate "
                    "(default: those the robot file marks)")
    pl.add_argument("--dx", type=_noise, default=1e-4, help="encoder resolution [m] "
                    "(default 1e-4; noise dx/sqrt(12) on every reading; the sweeps must fit at "
                    "this dx)")
    pl.add_argument("--criterion", choices=("D", "A", "E"), default="A",
                    help="D: log det, A: trace (the default), E: largest eigenvalue of the "
                    "covariance")
    pl.add_argument("--grid", type=_int_in(2, 50), help="candidate points per axis of the "
                    "passive platform point, planar robots (default 21, 2..50)")
    pl.add_argument("--processes", type=_int_in(1, MAX_PROCESSES, "--processes"),
                    help="worker processes for the planar candidates (default: every core; "
                    f"at most {MAX_PROCESSES}; the plan does not depend on it)")
    pl.add_argument("--no-refine", action="store_true", help="skip the casadi/IPOPT "
                    "refinement of the chosen points")
    pl.add_argument("--seed", type=_int_in(0, 2**32 - 1), default=0,
                    help="seed of the random comparison designs")
    pl.add_argument("--check", type=_int_in(0, 100_000), default=0, metavar="N",
                    help="also write N check points for held-out validation (the quietest "
                    "third of 3N MRPs designed near home, 3N at most "
                    f"{MAX_NEAR_HOME}; `simulate --design PLAN --check`)")
    pl.add_argument("-o", "--output", required=True, help="plan file (JSON)")
    pl.add_argument("-g", "--generated", help="generated folder (default generated/<robot>)")
    pl.add_argument("--json", action="store_true", help="print the summary as JSON")
    pl.add_argument("--map", metavar="PNG", type=_figure, help="write a workspace / MRP map "
                    "of the plan (base, platform at home, the 1-DOF curves, MRPs by scheme)")
    pl.set_defaults(func=cmd_plan)
    f4 = sub.add_parser("fig4", help="the paper's experiment (Fig. 4) and the offset study")
    f4.add_argument("robot", help="the 4RPR description (robots/4rpr.yaml)")
    f4.add_argument("-o", "--output", default="out", help="output folder (default out/)")
    f4.add_argument("--iterations", type=_int_in(1, 100), default=5,
                    help="calibration iterations shown per curve (default 5, at most 100)")
    f4.add_argument("--trials", type=_int_in(0, MAX_TRIALS, "--trials"), default=0,
                    help="random encoder phases for the final-error study (default 0: skip; "
                    f"the docs use 100; at most {MAX_TRIALS}, ~12 min on 2 cores)")
    f4.add_argument("--dx", type=_noise, default=1e-4,
                    help="encoder resolution of the study [m] (default 1e-4)")
    f4.add_argument("--seed", type=_int_in(0, 2**32 - 1), default=0,
                    help="seed of the study's encoder phases")
    f4.add_argument("-g", "--generated", help="generated folder (default generated/<robot>)")
    f4.add_argument("--json", action="store_true", help="print the curves (and the study) "
                    "as JSON")
    f4.set_defaults(func=cmd_fig4)
    v = sub.add_parser("verify", help="check generated C and Python against Pinocchio")
    v.add_argument("robot", help=ROBOT_HELP)
    v.add_argument("-g", "--generated", help="generated folder (default generated/<robot>)")
    v.add_argument("--samples", type=_int_in(1, MAX_SAMPLES, "--samples"), default=100,
                   help="random configurations with perturbed parameters (default 100, at "
                   f"most {MAX_SAMPLES}: ~3 min on octapod8)")
    v.add_argument("--seed", type=_int_in(0, 2**32 - 1), default=0,
                   help="seed of the configurations and perturbations")
    v.add_argument("--json", action="store_true", help="print the errors as JSON")
    v.set_defaults(func=cmd_verify)
    return p


def main(argv: list[str] | None = None) -> int:
    """Run a command; every failure is one line on stderr: exit 2 for bad input or an
    environment problem (files, compiler), 3 for an internal error (a bug: please report)."""
    top = parser()
    args, extra = top.parse_known_args(argv)
    if extra:  # named by the subcommand's parser: its usage is the one to read
        sub = next(a for a in top._actions if isinstance(a, argparse._SubParsersAction))
        sub.choices[args.command].error(f"unrecognized arguments: {' '.join(extra)}")
    try:
        _outputs_are_not_inputs(args)
        return args.func(args)
    except MrpgenError as exc:
        print(f"mrpgen: error: {one_line(exc)}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        return 130
    except BrokenPipeError:
        sys.stderr.close()
        return 0
    except OSError as exc:  # a file-system failure the command did not name itself
        where = "" if exc.filename is None else f"{exc.filename or repr('')}: "
        print(f"mrpgen: error: {where}{exc.strerror or one_line(exc)}", file=sys.stderr)
        return 2
    except MemoryError:
        print("mrpgen: error: out of memory", file=sys.stderr)
        return 2
    except Exception as exc:
        if os.environ.get("MRPGEN_DEBUG"):
            raise
        print(f"mrpgen: internal error: {type(exc).__name__}: {one_line(exc)[:300]} "
              "(a bug; MRPGEN_DEBUG=1 shows the traceback)", file=sys.stderr)
        return 3


if __name__ == "__main__":
    sys.exit(main())
