"""``mrpgen simulate`` for any robot: which schemes and watched actuators, which points, which
plant (docs/experiment-design.md, "mrpgen simulate").

Defaults:

* schemes: the paper's two for the 4RPR, every scheme of any other robot; ``--scheme`` takes a
  label or an index (repeatable);
* watched actuators: every watched actuator of each scheme (rho >= 2: one record each), or
  those named by ``--watch``;
* points: the paper's grid for the 4RPR with its default schemes, else ``design``: MRPs
  designed near home (:func:`mrpgen.experiments.design.designs_near_home`), ``--mrps N`` of
  them in all (default 4 per scheme and watched actuator), spread round robin; ``check``:
  points for held-out validation (``calibrate --validate``), the quietest third of three
  times as many MRPs designed near home from another random stream
  (:func:`mrpgen.experiments.design.check_designs`);
* plant: the paper's for the 4RPR (pi0 + (dL, -dL, -dL, -dL, dL), dL = 1 mm), for any other
  robot :func:`mrpgen.experiments.plant.perturbed_params` (1 mm / 1 mrad of seeded sign on
  every parameter the robot file marks ``calibrate: true``); ``--true NAME=VALUE`` overrides
  single parameters (for the 4RPR: of the nominal robot, as before). The plant is written to a
  side file ``<output>.plant.json``.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path
from types import ModuleType

import numpy as np

from mrpgen import description as d
from mrpgen.errors import MrpgenError
from mrpgen.experiments import design
from mrpgen.experiments.plant import (
    Encoder,
    MrpRecord,
    paper_plant_params,
    perturbed_params,
    write_csv,
)
from mrpgen.limits import INTEGER

PAPER_ROBOT = "fourrpr"
PLANT_SCALE = 1e-3  # 1 mm / 1 mrad
MRPS_PER_PAIR = 4  # default MRPs per scheme and watched actuator (points 'design')


@dataclass
class Plant:
    """The simulated machine's true parameters and how they were chosen."""

    params: np.ndarray
    kind: str  # 'paper', 'perturbed' or 'nominal'
    seed: int | None
    overrides: dict[str, float]

    def describe(self) -> str:
        if self.kind == "paper":
            what = "the paper's plant pi0 + (1, -1, -1, -1, 1) mm"
        elif self.kind == "perturbed":
            what = f"nominal + 1 mm / 1 mrad on every calibrated parameter, seed {self.seed}"
        else:
            what = "nominal"
        return what + (f", {len(self.overrides)} set by --true" if self.overrides else "")


@dataclass
class Result:
    records: list[MrpRecord]
    rejected: list[str] = field(default_factory=list)
    notes: list[str] = field(default_factory=list)


def plant(robot: d.RobotDescription, pkg: ModuleType, true: dict[str, float],
          seed: int) -> Plant:
    """The default plant of the module docstring, with ``true`` overriding parameters."""
    if robot.name == PAPER_ROBOT:
        if true:
            kind, params = "nominal", np.array(pkg.NOMINAL, dtype=float)
        else:
            kind, params = "paper", paper_plant_params(robot)
    else:
        kind, params = "perturbed", perturbed_params(robot, PLANT_SCALE, seed)
    for name, value in true.items():
        params[robot.parameter_names.index(name)] = value
    return Plant(params, kind, seed if kind == "perturbed" else None, dict(true))


def write_plant(robot: d.RobotDescription, pkg: ModuleType, pl: Plant, path: str | Path) -> None:
    """Side file of the plant: names, true and nominal values, how they were chosen."""
    Path(path).write_text(json.dumps({
        "robot": robot.name, "plant": pl.kind, "seed": pl.seed, "description": pl.describe(),
        "parameters": dict(zip(robot.parameter_names, map(float, pl.params))),
        "nominal": dict(zip(robot.parameter_names, map(float, pkg.NOMINAL))),
        "calibrated": [p.name for p in robot.parameters if p.calibrate]}, indent=1) + "\n")


def scheme_of(pkg: ModuleType, text: str) -> int:
    """A scheme by index (``0``) or label, as a one-line MrpgenError when there is none."""
    try:
        return design.scheme_index(pkg, int(text) if INTEGER.fullmatch(text.strip(" \t"))
                                   and len(text) < 20 else text)
    except (ValueError, IndexError) as exc:
        raise MrpgenError(f"--scheme {text!r}: {exc} (see `mrpgen schemes`)") from None


def pairs(robot: d.RobotDescription, pkg: ModuleType, schemes: list[str] | None,
          watch: list[str] | None) -> list[tuple[int, int]]:
    """(scheme index, k) of every measured watched actuator: the schemes given (default: the
    paper's for the 4RPR, all for other robots), each with every watched actuator or those in
    ``watch``."""
    names = list(robot.actuator_names)
    if schemes:
        idx = [scheme_of(pkg, s) for s in schemes]
    elif robot.name == PAPER_ROBOT:
        idx = [scheme_of(pkg, s) for s in design.PAPER_SCHEMES.values()]
    else:
        idx = list(range(len(pkg.SCHEMES)))
    for w in watch or []:
        if w not in names:
            raise MrpgenError(f"--watch {w!r}: not an actuator (actuators: {', '.join(names)})")
    out = []
    for s in dict.fromkeys(idx):
        sc = pkg.SCHEMES[s]
        ks = [k for k, i in enumerate(sc.passive) if not watch or names[i] in watch]
        if not ks and schemes:
            raise MrpgenError(f"--watch {', '.join(watch)}: scheme {s} ({sc.label}) watches "
                              f"{', '.join(names[i] for i in sc.passive)}")
        out += [(s, k) for k in ks]
    if not out:
        raise MrpgenError(f"--watch {', '.join(watch or [])}: no scheme watches it")
    return out


def default_points(robot: d.RobotDescription, schemes: list[str] | None,
                   mrps: int | None) -> str:
    """'grid' (the paper experiment) for the 4RPR with its default schemes, else 'design'."""
    return "grid" if robot.name == PAPER_ROBOT and not schemes and mrps is None else "design"


def run(robot: d.RobotDescription, pkg: ModuleType, params: np.ndarray, points: str,
        todo: list[tuple[int, int]], enc: Encoder, *, mrps: int | None, seed: int,
        method: str) -> Result:
    """Design (or read) the points of every pair and measure them on the plant."""
    names = list(robot.actuator_names)
    res = Result([])
    if points in ("grid", "circle"):
        if robot.name != PAPER_ROBOT:
            raise MrpgenError(f"--points {points}: the paper's 4RPR point sets; for "
                              f"{robot.name} use --points design (the default) or a CSV file")
        for s, k in todo:
            passive = names[pkg.SCHEMES[s].passive[k]]
            if passive not in design.PAPER_CENTER:
                raise MrpgenError(f"--points {points}: the paper's sets are for the schemes "
                                  f"watching theta2 or theta3; scheme {s} watches {passive} "
                                  "(use --points design)")
            _add(res, *design.simulate_dataset(robot, pkg, params,
                                               design.paper_points(points, passive), s, enc,
                                               method=method, k=k))
        return res
    if points in ("design", "check"):
        n = mrps if mrps is not None else MRPS_PER_PAIR * len(todo)
        near = design.designs_near_home if points == "design" else design.check_designs
        designs, res.notes = near(pkg, robot, todo, n, seed, dx=enc.dx)
        _add(res, *design.measure_designs(robot, pkg, params, designs, enc, method=method))
        return res
    pts = design.read_points(points, robot.dim)  # one-line MrpgenError on bad files
    if len(pts) * len(todo) > design.MAX_POINTS:
        raise MrpgenError(f"--points {points}: {len(pts)} points x {len(todo)} (scheme, "
                          f"watched) pairs = {len(pts) * len(todo)} MRPs, at most "
                          f"{design.MAX_POINTS} in one run (give fewer points or --scheme)")
    for s, k in todo:
        _add(res, *design.simulate_dataset(robot, pkg, params, pts, s, enc, method=method,
                                           k=k))
    return res


def _add(res: Result, records, rejected) -> None:
    res.records += records
    res.rejected += [r.reason for r in rejected]


__all__ = ["Plant", "Result", "default_points", "pairs", "plant", "run", "scheme_of",
           "write_csv", "write_plant"]
