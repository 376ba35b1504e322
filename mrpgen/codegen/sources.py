"""Where the templates and the runtime sources are (no heavy imports: the run-time commands
compute the fingerprint from these without loading sympy or jinja2)."""

from __future__ import annotations

from pathlib import Path


def template_dir() -> Path:
    """``templates/`` beside the package (source checkout) or installed inside it."""
    here = Path(__file__).resolve().parent.parent
    for cand in (here.parent / "templates", here / "templates"):
        if cand.is_dir():
            return cand
    raise FileNotFoundError("mrpgen templates directory not found")


def runtime_dir() -> Path:
    """The hand-written runtime sources (``mrpgen/runtime/<language>/``)."""
    return Path(__file__).resolve().parent.parent / "runtime"


#: Runtime sources copied verbatim into every generated package.
RUNTIME_FILES = ("c/mrp_runtime.h", "c/mrp_runtime.c", "c/mrp_csv.c", "c/mrp_calibrate_main.c",
                 "python/mrp_runtime.py")


def runtime_files() -> dict[str, str]:
    return {Path(rel).name: (runtime_dir() / rel).read_text(encoding="utf-8")
            for rel in RUNTIME_FILES}
