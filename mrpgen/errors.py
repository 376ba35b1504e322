"""One exception type for every user-facing failure: printed as one line, never a traceback."""

from __future__ import annotations


class MrpgenError(Exception):
    """A failure the user can act on. ``str()`` is the whole one-line message."""


class RobotFileError(MrpgenError):
    """A robot description is invalid: names the file, the place in it, and the problem."""

    def __init__(self, path: str, place: str, problem: str, line: int | None = None):
        self.path, self.place, self.problem, self.line = path, place, problem, line
        where = f"{path}:{line}" if line else path
        super().__init__(f"{where}: {place}: {problem}" if place else f"{where}: {problem}")


class NumericalFailure(MrpgenError):
    """A solver did not converge or met a singularity; carries the status name."""

    def __init__(self, status: str, detail: str = ""):
        self.status = status
        super().__init__(f"{status}: {detail}" if detail else status)


def one_line(text) -> str:
    """``text`` (any object, by ``str``) on one line for ``mrpgen: error: ...``: its line
    breaks replaced by spaces, the ends stripped."""
    return " ".join(str(text).split("\n")).strip()
