"""``mrpgen build``: robot file -> description -> model -> specs -> CSE -> files -> compiled C."""

from __future__ import annotations

import hashlib
import time
from dataclasses import dataclass, field
from pathlib import Path

from ..description import RobotDescription, load
from ..errors import MrpgenError
from ..model import SymbolicModel, derive
from ..package import load_package
from .functions import function_specs
from .render import render
from .spec import Lowered, lower

#: Bump when generated code changes for the same robot file (part of the model hash).
GENERATOR_REVISION = 1


@dataclass
class BuildResult:
    robot: RobotDescription
    model: SymbolicModel
    lowered: list[Lowered]
    files: dict[str, str]
    out_dir: Path
    timings: dict[str, float] = field(default_factory=dict)

    @property
    def ops(self) -> int:
        return sum(f.ops for f in self.lowered)


def model_hash(robot: RobotDescription) -> str:
    """Hash of the robot file content and the generator revision (no versions of tools)."""
    text = Path(robot.path).read_bytes()
    return hashlib.sha256(text + f"mrpgen-gen-{GENERATOR_REVISION}".encode()).hexdigest()[:16]


def generate(path: str | Path) -> BuildResult:
    """Derive and render, in memory."""
    t = [time.perf_counter()]
    robot = load(path)
    t.append(time.perf_counter())
    model = derive(robot)
    t.append(time.perf_counter())
    lowered = [lower(spec, model.program) for spec in function_specs(model)]
    t.append(time.perf_counter())
    files = render(model, lowered, model_hash(robot))
    t.append(time.perf_counter())
    timings = dict(zip(("load", "derive", "cse", "print"), (b - a for a, b in zip(t, t[1:]))))
    return BuildResult(robot, model, lowered, files, Path(), timings)


def default_out_dir(robot: RobotDescription) -> Path:
    return Path("generated") / robot.name


def write(result: BuildResult, out_dir: Path) -> None:
    out_dir.mkdir(parents=True, exist_ok=True)
    for name, text in result.files.items():
        target = out_dir / name
        if not target.exists() or target.read_text() != text:
            target.write_text(text)
    result.out_dir = out_dir


def compile_c(out_dir: Path):
    """Compile and load the generated C through the generated binding."""
    try:
        return load_package(out_dir).c_library()
    except RuntimeError as exc:  # CompilerNotFound or a compiler failure
        raise MrpgenError(f"{out_dir}: C library not built: {exc}") from None


def build(path: str | Path, out_dir: str | Path | None = None, compile: bool = True
          ) -> BuildResult:
    result = generate(path)
    target = Path(out_dir) if out_dir else default_out_dir(result.robot)
    write(result, target)
    if compile:
        t = time.perf_counter()
        compile_c(target)
        result.timings["compile"] = time.perf_counter() - t
    return result
