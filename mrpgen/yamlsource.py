"""Strict YAML reading: plain Python values plus the line of every place, duplicate keys rejected."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import yaml

from .errors import RobotFileError


@dataclass
class Source:
    """A parsed YAML document and the line numbers of its places (``legs[2].joints``)."""

    path: str
    data: object
    lines: dict[str, int] = field(default_factory=dict)

    def error(self, place: str, problem: str) -> RobotFileError:
        line = self.lines.get(place)
        probe = place
        while line is None and probe:
            probe = probe.rpartition(".")[0] if "." in probe else probe.rpartition("[")[0]
            line = self.lines.get(probe)
        return RobotFileError(self.path, place, problem, line)


def read(path: str | Path) -> Source:
    """Read ``path`` as one YAML document; any problem is a :class:`RobotFileError`."""
    path = str(path)
    try:
        raw = Path(path).read_bytes()
    except OSError as exc:
        raise RobotFileError(path, "", f"cannot read file: {exc.strerror}") from None
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError:
        raise RobotFileError(path, "", "not a text file (not UTF-8): expected a YAML robot "
                             "description") from None
    if not text.strip():
        raise RobotFileError(path, "", "empty file: expected a YAML robot description")
    try:
        node = yaml.compose(text, Loader=yaml.SafeLoader)
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        line = mark.line + 1 if mark else None
        problem = getattr(exc, "problem", None) or str(exc).splitlines()[0]
        raise RobotFileError(path, "", f"YAML syntax error: {problem}", line) from None
    if node is None:
        raise RobotFileError(path, "", "empty document: expected a YAML robot description")
    src = Source(path, None)
    constructor = yaml.SafeLoader("")
    src.data = _convert(node, "", src, constructor)
    return src


def _convert(node: yaml.Node, place: str, src: Source, constructor: yaml.SafeLoader) -> object:
    src.lines.setdefault(place, node.start_mark.line + 1)
    if isinstance(node, yaml.MappingNode):
        out: dict[str, object] = {}
        for key_node, value_node in node.value:
            if not isinstance(key_node, yaml.ScalarNode):
                raise RobotFileError(src.path, place or "top level", "mapping keys must be "
                                     "plain names", key_node.start_mark.line + 1)
            key = str(constructor.construct_object(key_node))
            sub = f"{place}.{key}" if place else key
            if key in out:
                raise RobotFileError(src.path, sub, "duplicate key",
                                     key_node.start_mark.line + 1)
            out[key] = _convert(value_node, sub, src, constructor)
        return out
    if isinstance(node, yaml.SequenceNode):
        return [_convert(item, f"{place}[{i + 1}]", src, constructor)
                for i, item in enumerate(node.value)]
    try:
        return constructor.construct_object(node)
    except yaml.YAMLError as exc:
        raise RobotFileError(src.path, place, f"bad value: {exc}",
                             node.start_mark.line + 1) from None
