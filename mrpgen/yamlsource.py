"""Strict YAML reading: plain values plus the line of every place; duplicate keys rejected."""

from __future__ import annotations

import hashlib
import re
from dataclasses import dataclass, field
from pathlib import Path

import yaml

from .errors import RobotFileError
from .limits import NUMBER

#: Limits on the converted document (a robot file is small): nesting depth, and number of values
#: after alias expansion (guards against recursive aliases and "billion laughs" files).
MAX_DEPTH = 50
MAX_NODES = 100_000
#: A robot file is small text; longer files or scalars are refused before parsing.
MAX_FILE_BYTES = 1_000_000
MAX_SCALAR = 1000
#: plain scalars YAML 1.1 reads as numbers: only plain decimal ones (limits.NUMBER) are taken,
#: and .inf/.nan (refused as not finite where a number is read); underscores, 0x/0o/0b and
#: sexagesimal (1:30 = 90) forms are refused
_NUMBER_TAGS = ("tag:yaml.org,2002:int", "tag:yaml.org,2002:float")
_OCTAL = re.compile(r"[-+]?0[0-9]+")  # YAML 1.1: octal
_YAML_SPECIAL = re.compile(r"[-+]?\.(?:inf|Inf|INF)|\.(?:nan|NaN|NAN)")


@dataclass
class Source:
    """A parsed YAML document and the line numbers of its places (``legs[2].joints``)."""

    path: str
    data: object
    lines: dict[str, int] = field(default_factory=dict)
    digest: str = ""  # sha256 of the bytes read (the description's identity, not its file name)

    def error(self, place: str, problem: str) -> RobotFileError:
        line = self.lines.get(place)
        probe = place
        while line is None and probe:
            probe = probe.rpartition(".")[0] if "." in probe else probe.rpartition("[")[0]
            line = self.lines.get(probe)
        return RobotFileError(self.path, place, problem, line)


def read_text(path: str, limit: int, what: str) -> tuple[bytes, str]:
    """The bytes and UTF-8 text of a file of at most ``limit`` bytes (robot file, URDF)."""
    try:
        with open(path, "rb") as f:
            raw = f.read(limit + 1)
    except OSError as exc:
        raise RobotFileError(path, "", f"cannot read file: {exc.strerror}") from None
    if len(raw) > limit:
        raise RobotFileError(path, "", f"file larger than {limit} bytes: not {what}")
    try:
        return raw, raw.decode("utf-8")
    except UnicodeDecodeError:
        raise RobotFileError(path, "", f"not a text file (not UTF-8): expected {what}"
                             ) from None


def read(path: str | Path) -> Source:
    """Read ``path`` as one YAML document; any problem is a :class:`RobotFileError`."""
    path = str(path)
    raw, text = read_text(path, MAX_FILE_BYTES, "a YAML robot description")
    if not text.strip():
        raise RobotFileError(path, "", "empty file: expected a YAML robot description")
    try:
        node = yaml.compose(text, Loader=yaml.SafeLoader)
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        line = mark.line + 1 if mark else None
        problem = getattr(exc, "problem", None) or str(exc).splitlines()[0]
        context = getattr(exc, "context", None)
        if context:
            problem = f"{context}, {problem}"
        raise RobotFileError(path, "", f"YAML syntax error: {problem}", line) from None
    except RecursionError:
        raise RobotFileError(path, "", "YAML nested too deeply") from None
    if node is None:
        raise RobotFileError(path, "", "empty document: expected a YAML robot description")
    src = Source(path, None, digest=hashlib.sha256(raw).hexdigest())
    constructor = yaml.SafeLoader("")
    src.data = _convert(node, "", src, constructor)
    return src


def _convert(node: yaml.Node, place: str, src: Source, constructor: yaml.SafeLoader,
             active: tuple[int, ...] = (), count: list[int] | None = None) -> object:
    """Plain Python value of ``node``; ``active`` holds the ids of the enclosing nodes."""
    count = [0] if count is None else count
    count[0] += 1
    line = node.start_mark.line + 1
    if id(node) in active:
        raise RobotFileError(src.path, place, "recursive alias (a value contains itself)", line)
    if len(active) > MAX_DEPTH:
        raise RobotFileError(src.path, place[:60] + "...", f"nested more than {MAX_DEPTH} "
                             "levels deep", line)
    if count[0] > MAX_NODES:
        raise RobotFileError(src.path, place, f"more than {MAX_NODES} values after expanding "
                             "aliases", line)
    src.lines.setdefault(place, line)
    active = (*active, id(node))
    plain = {yaml.MappingNode: "tag:yaml.org,2002:map", yaml.SequenceNode: "tag:yaml.org,2002:seq"}
    if type(node) in plain and node.tag != plain[type(node)]:
        raise RobotFileError(src.path, place or "top level", f"bad value: tag {node.tag!r} is "
                             "not allowed", line)
    if isinstance(node, yaml.MappingNode):
        out: dict[str, object] = {}
        key_lines: dict[str, int] = {}
        for key_node, value_node in node.value:
            if not isinstance(key_node, yaml.ScalarNode):
                raise RobotFileError(src.path, place or "top level", "mapping keys must be "
                                     "plain names", key_node.start_mark.line + 1)
            key = _key(key_node, place or "top level", src)
            sub = f"{place}.{key}" if place else key
            if not key.isprintable():
                raise RobotFileError(src.path, place or "top level", f"mapping key {key!r} "
                                     "is not a plain name", key_node.start_mark.line + 1)
            if key in out:
                raise RobotFileError(src.path, sub, f"duplicate key {key!r} (first given on "
                                     f"line {key_lines[key]})", key_node.start_mark.line + 1)
            key_lines[key] = key_node.start_mark.line + 1
            out[key] = _convert(value_node, sub, src, constructor, active, count)
        return out
    if isinstance(node, yaml.SequenceNode):
        return [_convert(item, f"{place}[{i + 1}]", src, constructor, active, count)
                for i, item in enumerate(node.value)]
    return _scalar(node, place, src, constructor)


def _scalar(node: yaml.Node, place: str, src: Source, constructor: yaml.SafeLoader) -> object:
    if len(node.value) > MAX_SCALAR:
        raise RobotFileError(src.path, place, f"value longer than {MAX_SCALAR} characters",
                             node.start_mark.line + 1)
    if node.style is None and node.tag in _NUMBER_TAGS and not _YAML_SPECIAL.fullmatch(
            node.value) and (not NUMBER.fullmatch(node.value) or _OCTAL.fullmatch(node.value)):
        raise RobotFileError(src.path, place, f"number {node.value[:40]!r}: written in a form "
                             "mrpgen does not read (YAML 1.1 reads 1_5 as 15, 0x10 as 16, 1:30 "
                             "as 90, 015 as 13): write it in plain decimal, e.g. 0.15",
                             node.start_mark.line + 1)
    try:
        return constructor.construct_object(node)
    except yaml.YAMLError as exc:
        problem = getattr(exc, "problem", None) or str(exc).splitlines()[0]
        raise RobotFileError(src.path, place, f"bad value: {problem}",
                             node.start_mark.line + 1) from None
    except (ValueError, OverflowError):  # e.g. an integer of more digits than Python converts
        raise RobotFileError(src.path, place, f"bad value {node.value[:40]!r}...: not a "
                             "number this reader can convert", node.start_mark.line + 1) from None


def _key(node: yaml.ScalarNode, place: str, src: Source) -> str:
    """A mapping key as the user wrote it: its scalar text, not the value YAML makes of it
    (``NULL:``, ``true:``, ``~:``, ``on:``, ``1.0:`` were named 'None', 'True', '1.0' in
    errors, and ``1:`` / ``"1":`` were one key); a key with an explicit tag is refused."""
    line = node.start_mark.line + 1
    if len(node.value) > MAX_SCALAR:
        raise RobotFileError(src.path, place, f"mapping key longer than {MAX_SCALAR} "
                             "characters", line)
    explicit = node.tag if node.tag.startswith("!") else None
    if explicit is None and not node.tag.startswith("tag:yaml.org,2002:"):
        explicit = node.tag
    if explicit is None and node.style is None:  # plain: a tag only when written
        implicit = yaml.SafeLoader("").resolve(yaml.ScalarNode, node.value, (True, False))
        if node.tag != implicit:
            explicit = node.tag
    if explicit is not None:
        raise RobotFileError(src.path, place, f"mapping key {node.value[:40]!r}: tag "
                             f"{explicit!r} is not allowed (keys are plain names)", line)
    return node.value
