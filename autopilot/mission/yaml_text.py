"""YAML text for the mission, fleet and campaign files: read as YAML 1.2, write so that
YAML 1.1 reads the same.

Built on PyYAML (the project's one YAML library), with YAML 1.2's core schema instead of
PyYAML's YAML 1.1 rules: ``1e-3`` is a number, ``yes``/``on`` are strings, ``012`` is 12
(``0o12`` is octal), ``1:30`` is a string; and a duplicate key is an error (YAML says
keys are unique; PyYAML would keep the last).  The reader is PyYAML's pure-Python one,
so errors read the same on every installation.  Every failure of ``read_yaml_file`` is
a :class:`MissionFileError` naming the file (and the line and column).

``dump_yaml`` writes plain dicts and lists as blocks and :class:`FlowMap` /
:class:`FlowSeq` on one line, numbers as :func:`format_number` says (the shortest text
that reads back exactly, whole numbers as integers, a dot in every other float), and
quotes YAML 1.1's boolean words, so YAML 1.1 (plain PyYAML) reads the files as we do.
"""

from __future__ import annotations

import math
import re
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import yaml
import yaml.constructor
import yaml.resolver
from yaml.constructor import ConstructorError
from yaml.nodes import MappingNode

from autopilot.mission.file_error import MissionFileError

_TAG = "tag:yaml.org,2002:"

YAML_1_2_RESOLVERS: tuple[tuple[str, re.Pattern[str], str], ...] = (
    ("bool", re.compile(r"^(?:true|True|TRUE|false|False|FALSE)$"), "tTfF"),
    ("float", re.compile(r"""^(?:
         [-+]?(?:[0-9][0-9_]*)\.[0-9_]*(?:[eE][-+]?[0-9]+)?
        |[-+]?(?:[0-9][0-9_]*)(?:[eE][-+]?[0-9]+)
        |[-+]?\.[0-9_]+(?:[eE][-+][0-9]+)?
        |[-+]?\.(?:inf|Inf|INF)
        |\.(?:nan|NaN|NAN))$""", re.X), "-+0123456789."),
    ("int", re.compile(r"""^(?:[-+]?0b[0-1_]+
        |[-+]?0o?[0-7_]+
        |[-+]?[0-9_]+
        |[-+]?0x[0-9a-fA-F_]+)$""", re.X), "-+0123456789"),
    ("merge", re.compile(r"^(?:<<)$"), "<"),
    ("null", re.compile(r"^(?:~|null|Null|NULL|)$"), "~nN\0"),
    ("timestamp", re.compile(r"""^(?:[0-9][0-9][0-9][0-9]-[0-9][0-9]-[0-9][0-9]
        |[0-9][0-9][0-9][0-9] -[0-9][0-9]? -[0-9][0-9]?
        (?:[Tt]|[ \t]+)[0-9][0-9]?
        :[0-9][0-9] :[0-9][0-9] (?:\.[0-9]*)?
        (?:[ \t]*(?:Z|[-+][0-9][0-9]?(?::[0-9][0-9])?))?)$""", re.X), "0123456789"),
    ("value", re.compile(r"^(?:=)$"), "="),
)
"""YAML 1.2's implicit scalar types (tag suffix, pattern, first characters; ``\\0``
stands for the empty scalar), as the YAML 1.2 core schema resolves them."""


def _first_characters(first: str) -> list[str]:
    return ["" if c == "\0" else c for c in first]


class DuplicateKeyError(ConstructorError):
    """A mapping names one key twice (``problem_mark`` the second one)."""


class Yaml12Loader(yaml.SafeLoader):
    """PyYAML's safe, pure-Python loader with YAML 1.2 scalars and unique keys."""

    yaml_implicit_resolvers: dict = {}

    def scan_to_next_token(self) -> None:
        """Skip spaces, comments and line breaks, and tabs inside ``[]`` / ``{}`` (YAML
        1.2 separates flow entries with either; PyYAML's scanner knows only spaces)."""
        if self.index == 0 and self.peek() == "\ufeff":
            self.forward()
        white = " \t" if self.flow_level else " "
        while True:
            while self.peek() in white:
                self.forward()
            if self.peek() == "#":
                while self.peek() not in "\0\r\n\x85\u2028\u2029":
                    self.forward()
            if self.scan_line_break():
                if not self.flow_level:
                    self.allow_simple_key = True
            else:
                return

    def construct_mapping(self, node: Any, deep: bool = False) -> dict:
        """A mapping; a list key becomes a tuple, a key given twice is an error (unless
        the mapping merges others with ``<<``, whose keys it may override)."""
        if not isinstance(node, MappingNode):
            return super().construct_mapping(node, deep=deep)
        merges = any(key.tag == _TAG + "merge" for key, _value in node.value)
        self.flatten_mapping(node)
        mapping: dict[Any, Any] = {}
        first_line: dict[Any, int] = {}
        for key_node, value_node in node.value:
            key = self.construct_object(key_node, deep=True)
            if isinstance(key, list):
                key = tuple(key)
            try:
                seen = first_line.get(key)
            except TypeError:
                raise ConstructorError("while constructing a mapping", node.start_mark,
                                       "found unhashable key", key_node.start_mark) from None
            if seen is not None and not merges:
                raise DuplicateKeyError(
                    "while constructing a mapping", node.start_mark,
                    f"duplicate key {key_node.value!r} (first at line {seen + 1})",
                    key_node.start_mark)
            first_line.setdefault(key, key_node.start_mark.line)
            mapping[key] = self.construct_object(value_node, deep=deep)
        return mapping

    def resolve(self, kind: Any, value: Any, implicit: Any) -> str:
        """YAML 1.2's types, or YAML 1.1's in a document that says ``%YAML 1.1``."""
        if self.yaml_version == (1, 1):
            return yaml.resolver.Resolver.resolve(_YAML_1_1, kind, value, implicit)
        return super().resolve(kind, value, implicit)

    def construct_yaml_int(self, node: Any) -> int:
        """YAML 1.2 integers: ``0o`` octal, ``0x`` hex, ``0b`` binary, else decimal."""
        if self.yaml_version == (1, 1):
            return yaml.constructor.SafeConstructor.construct_yaml_int(self, node)
        text = str(self.construct_scalar(node)).replace("_", "")
        sign = -1 if text[0] == "-" else 1
        if text[0] in "+-":
            text = text[1:]
        for prefix, base in (("0b", 2), ("0x", 16), ("0o", 8)):
            if text.startswith(prefix):
                return sign * int(text[2:], base)
        return sign * int(text)


_YAML_1_1 = yaml.resolver.Resolver()
"""PyYAML's own resolver: YAML 1.1's types."""


for _suffix, _pattern, _first in YAML_1_2_RESOLVERS:
    Yaml12Loader.add_implicit_resolver(_TAG + _suffix, _pattern, _first_characters(_first))
Yaml12Loader.add_constructor(_TAG + "int", Yaml12Loader.construct_yaml_int)


def read_yaml_file(path: Path, source: str) -> Any:
    """Read and parse a YAML 1.2 file; every failure becomes a MissionFileError."""
    try:
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise MissionFileError(f"{source}: file not found", source=source) from None
    except IsADirectoryError:
        raise MissionFileError(f"{source}: is a directory, not a file", source=source) from None
    except UnicodeDecodeError as exc:
        raise MissionFileError(
            f"{source}: not UTF-8 text (byte {exc.start})", source=source
        ) from None
    except OSError as exc:
        raise MissionFileError(f"{source}: cannot read: {exc.strerror}", source=source) from None
    return parse_yaml_text(text, source)


def parse_yaml_text(text: str, source: str) -> Any:
    """Parse YAML 1.2 text (``source`` names it in errors); raises MissionFileError."""
    try:
        return yaml.load(text, Loader=Yaml12Loader)  # noqa: S506 (a safe loader)
    except yaml.MarkedYAMLError as exc:
        what = exc.problem or exc.context or "syntax error"
        mark = exc.problem_mark or exc.context_mark
        where = f" at line {mark.line + 1}, column {mark.column + 1}" if mark else ""
        raise MissionFileError(f"{source}: invalid YAML{where}: {what}", source=source) \
            from None
    except yaml.YAMLError as exc:  # e.g. a control character (PyYAML's ReaderError)
        at = getattr(exc, "position", None)
        where = "" if at is None else f" at character {at + 1}"
        first = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        raise MissionFileError(f"{source}: invalid YAML{where}: {first}", source=source) \
            from None
    except RecursionError:
        raise MissionFileError(f"{source}: invalid YAML: nested too deeply",
                               source=source) from None


# --------------------------------------------------------------------------- writing


def format_number(value: float) -> str:
    """A number as YAML text that reads back exactly (and as a number in any YAML)."""
    value = float(value)
    if math.isnan(value):
        return ".nan"
    if math.isinf(value):
        return ".inf" if value > 0 else "-.inf"
    if value.is_integer() and abs(value) < 1e15:
        return str(int(value))
    text = repr(value)
    if "e" in text and "." not in text:  # YAML 1.1 needs a dot in a float
        mantissa, exponent = text.split("e")
        text = f"{mantissa}.0e{exponent}"
    return text


class FlowMap:
    """A mapping written on one line, ``{key: value, ...}``, keys in the given order."""

    def __init__(self, pairs: Sequence[tuple[str, Any]]) -> None:
        self.pairs = list(pairs)


class FlowSeq:
    """A list written on one line, ``[a, b, ...]``."""

    def __init__(self, values: Sequence[Any]) -> None:
        self.values = list(values)


_YAML_1_1_WORDS = re.compile(r"^(?:yes|no|on|off)$", re.IGNORECASE)


class MissionDumper(yaml.SafeDumper):
    """PyYAML's writer in the mission files' layout: YAML 1.2 scalars, block lists
    indented under their key, floats as ``format_number`` writes them, and the words YAML
    1.1 reads as booleans (``yes``, ``no``, ``on``, ``off``) quoted."""

    yaml_implicit_resolvers: dict = {}

    def increase_indent(self, flow: bool = False, indentless: bool = False) -> None:
        super().increase_indent(flow, False)

    def ignore_aliases(self, data: Any) -> bool:
        return True

    def choose_scalar_style(self) -> str:
        """PyYAML's choice, but a string with a quote or a line break that would be
        single-quoted is double-quoted (``"it's"``, ``"two\\nlines"``)."""
        if self.analysis is None:
            self.analysis = self.analyze_scalar(self.event.value)
        style = super().choose_scalar_style()
        value = self.event.value
        if (style == "'" and not self.event.style and self.analysis.allow_double_quoted
                and ("'" in value or "\n" in value)):
            return '"'
        return style

    def represent_mission_float(self, value: float) -> yaml.ScalarNode:
        text = format_number(value)
        tag = "int" if re.fullmatch(r"-?[0-9]+", text) else "float"
        return self.represent_scalar(_TAG + tag, text)

    def represent_mission_str(self, value: str) -> yaml.ScalarNode:
        if _YAML_1_1_WORDS.match(value):
            return self.represent_scalar(_TAG + "str", value, style="'")
        return self.represent_str(value)

    def represent_flow_map(self, value: FlowMap) -> yaml.MappingNode:
        return self.represent_mapping(_TAG + "map", value.pairs, flow_style=True)

    def represent_flow_seq(self, value: FlowSeq) -> yaml.SequenceNode:
        return self.represent_sequence(_TAG + "seq", value.values, flow_style=True)


for _suffix, _pattern, _first in YAML_1_2_RESOLVERS:
    MissionDumper.add_implicit_resolver(_TAG + _suffix, _pattern, _first_characters(_first))
MissionDumper.add_representer(float, MissionDumper.represent_mission_float)
MissionDumper.add_representer(str, MissionDumper.represent_mission_str)
MissionDumper.add_representer(FlowMap, MissionDumper.represent_flow_map)
MissionDumper.add_representer(FlowSeq, MissionDumper.represent_flow_seq)


def dump_yaml(document: dict[str, Any]) -> str:
    """``document`` as YAML text in the mission files' layout (see module doc)."""
    return yaml.dump(document, Dumper=MissionDumper, sort_keys=False,
                     default_flow_style=False, allow_unicode=True, width=4096)
