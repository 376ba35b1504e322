"""Command line: a thin layer over description, model, codegen and reference."""

from __future__ import annotations

import argparse
import json
import sys

from .errors import MrpgenError


def cmd_build(args) -> int:
    from .codegen.build import build

    res = build(args.robot, args.output, compile=not args.no_compile)
    r = res.robot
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


def cmd_verify(args) -> int:
    from .verify import verify

    return verify(args.robot, args.generated, args.samples, args.seed)


def parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="mrpgen", description="Symbolic code generation for the "
                                "self-calibration of redundantly actuated PKM.")
    sub = p.add_subparsers(dest="command", required=True)
    b = sub.add_parser("build", help="derive the model and write generated/<robot>/")
    b.add_argument("robot", help="robot description (YAML)")
    b.add_argument("-o", "--output", help="output folder (default generated/<robot name>)")
    b.add_argument("--no-compile", action="store_true", help="do not compile the C library")
    b.set_defaults(func=cmd_build)
    s = sub.add_parser("schemes", help="list the actuation schemes and indicators")
    s.add_argument("robot")
    s.add_argument("--json", action="store_true")
    s.set_defaults(func=cmd_schemes)
    v = sub.add_parser("verify", help="check generated C and Python against Pinocchio")
    v.add_argument("robot")
    v.add_argument("-g", "--generated", help="generated folder (default generated/<robot>)")
    v.add_argument("--samples", type=int, default=100)
    v.add_argument("--seed", type=int, default=0)
    v.set_defaults(func=cmd_verify)
    return p


def main(argv: list[str] | None = None) -> int:
    args = parser().parse_args(argv)
    try:
        return args.func(args)
    except MrpgenError as exc:
        print(f"mrpgen: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        return 130
    except BrokenPipeError:
        sys.stderr.close()
        return 0


if __name__ == "__main__":
    sys.exit(main())
