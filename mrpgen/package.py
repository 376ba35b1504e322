"""Import a generated robot package from its folder (``generated/<robot>/``) by path."""

from __future__ import annotations

import hashlib
import importlib.util
import re
import sys
from pathlib import Path
from types import ModuleType


def _ident(name: str) -> str:
    return re.sub(r"\W", "_", name)


def _folder_key(folder: Path) -> str:
    return hashlib.sha256(str(folder).encode()).hexdigest()[:12]


def load_package(folder: str | Path) -> ModuleType:
    """Import ``folder/__init__.py`` as a package named after the folder's robot."""
    folder = Path(folder).resolve()
    init = folder / "__init__.py"
    if not init.exists():
        from .errors import MrpgenError

        raise MrpgenError(f"{folder}: no generated package here (run `mrpgen build` first)")
    # keyed on the folder and the package's model hash: a rebuild in this process is seen
    head = init.read_bytes()[:4096]
    found = re.search(rb'^MODEL_HASH = "([0-9a-f]{16})"', head, re.M)
    tag = found.group(1).decode() if found else hashlib.sha256(head).hexdigest()[:16]
    key = _folder_key(folder)
    # an identifier: the package imports its submodules relatively (from . import mrp_runtime),
    # which a dot in the name (a staging folder ".pkg.new-...") would break
    name = f"_mrpgen_generated_{_ident(folder.name)}_{key}_{tag}"
    if name in sys.modules:
        return sys.modules[name]
    spec = importlib.util.spec_from_file_location(name, init,
                                                  submodule_search_locations=[str(folder)])
    module = importlib.util.module_from_spec(spec)
    sys.modules[name] = module
    try:
        spec.loader.exec_module(module)
    except Exception as exc:  # a damaged or foreign package: never half-imported
        from .errors import MrpgenError

        for sub in [n for n in sys.modules if n == name or n.startswith(name + ".")]:
            del sys.modules[sub]
        raise MrpgenError(f"{folder}: the generated package cannot be imported "
                          f"({type(exc).__name__}: {exc}): rebuild it with `mrpgen build`"
                          ) from None
    return module


def load_generated(robot, folder: str | Path | None = None) -> ModuleType:
    """The generated package of ``robot`` (default ``generated/<name>``), refusing one built
    from a different robot file (model hash)."""
    from .codegen.fingerprint import model_hash
    from .errors import MrpgenError

    folder = Path(folder) if folder else Path("generated") / robot.name
    pkg = load_package(folder)
    if pkg.MODEL_HASH != model_hash(robot):
        raise MrpgenError(f"{folder} is stale: generated from another robot description or "
                          f"by another mrpgen version, templates or runtime (model hash "
                          f"{pkg.MODEL_HASH}, expected {model_hash(robot)}): rebuild it with "
                          f"`mrpgen build {robot.path}`")
    return pkg


def c_library(pkg: ModuleType):
    """``pkg.c_library()``, its failures (no compiler, compile error, unwritable cache) as a
    one-line :class:`MrpgenError`."""
    from .errors import MrpgenError

    try:
        return pkg.c_library()
    except RuntimeError as exc:  # the binding's CLibraryError / CompilerNotFound
        raise MrpgenError(f"C library of {pkg.NAME} not available: {exc}") from None


def unload(folder: str | Path) -> None:
    """Forget the in-process import of the package in ``folder`` (and its submodules); not
    those of another folder with the same name (generated/fourrpr when building tmp/fourrpr),
    whose modules still import their submodules by name."""
    folder = Path(folder).resolve()
    prefix = f"_mrpgen_generated_{_ident(folder.name)}_{_folder_key(folder)}_"
    for name in [n for n in sys.modules if n.startswith(prefix)]:
        del sys.modules[name]
