"""Strict parsing of YAML mappings into dataclasses.

Configs are data: a mapping is checked against a dataclass schema (unknown keys, missing keys,
wrong types, non-finite numbers, values outside a field's declared range) and every error names the
source file and the dotted key, e.g. ``envs/box_push/task.yaml: start.qpos: expected a list of numbers,
got 'abc'``. Ranges are declared on the field (``gamma: float = bounded(0.98, gt=0, lt=1)``) and checked
whenever the dataclass is built, so a config made in Python is held to the same ranges as a parsed one.
"""

from __future__ import annotations

import dataclasses
import functools
import math
import re
import types
import typing
from dataclasses import dataclass
from pathlib import Path
from typing import Any, TypeVar

import yaml

T = TypeVar("T")
_BOUNDS = "bounds"


class ConfigError(ValueError):
    """A configuration file or value that does not match its schema."""

    def __init__(self, source: str, key: str, message: str):
        self.source = source
        self.key = key
        where = f"{source}: {key}: " if key else f"{source}: "
        super().__init__(where + message)


class FieldError(ValueError):
    """A field of a dataclass holds a value outside its range; ``parse`` adds the source and the key path."""

    def __init__(self, key: str, message: str):
        self.key = key
        self.message = message
        super().__init__(f"{key}: {message}")


@dataclass(frozen=True)
class Bounds:
    """The interval a number (or every number of a list) must lie in; ``None`` leaves that side open-ended."""

    low: float | None = None
    high: float | None = None
    low_inclusive: bool = True
    high_inclusive: bool = True

    def contains(self, value: float) -> bool:
        if isinstance(value, float) and not math.isfinite(value):
            return False
        if self.low is not None and (value < self.low or (value == self.low and not self.low_inclusive)):
            return False
        return not (self.high is not None and (value > self.high or (value == self.high and not self.high_inclusive)))

    def describe(self) -> str:
        low, high = _number(self.low), _number(self.high)
        if self.low is not None and self.high is not None:
            left, right = "[" if self.low_inclusive else "(", "]" if self.high_inclusive else ")"
            return f"in {left}{low}, {high}{right}"
        if self.low is not None:
            return f"{'>=' if self.low_inclusive else '>'} {low}"
        if self.high is not None:
            return f"{'<=' if self.high_inclusive else '<'} {high}"
        return "finite"


def _number(value: float | None) -> str:
    """``value`` for a message: an integer in full (a seed limit of 2**63), a float in ``:g`` form."""
    return str(value) if isinstance(value, int | None) else f"{value:g}"


def bounded(
    default: Any = dataclasses.MISSING,
    *,
    gt: float | None = None,
    ge: float | None = None,
    lt: float | None = None,
    le: float | None = None,
    default_factory: Any = dataclasses.MISSING,
) -> Any:
    """A dataclass field whose value (each element, for a list) must be finite and within the given bounds
    (``gt``/``ge`` below, ``lt``/``le`` above); ``None`` values are not checked. The dataclass must call
    ``check_bounds`` in ``__post_init__`` (``Validated`` does)."""
    bounds = Bounds(
        low=gt if gt is not None else ge,
        high=lt if lt is not None else le,
        low_inclusive=gt is None,
        high_inclusive=lt is None,
    )
    return dataclasses.field(default=default, default_factory=default_factory, metadata={_BOUNDS: bounds})


def field_bounds(cls: Any, name: str) -> Bounds | None:
    """The declared ``Bounds`` of field ``name`` of dataclass ``cls`` (None if it has none)."""
    return next((f.metadata.get(_BOUNDS) for f in dataclasses.fields(cls) if f.name == name), None)


@functools.cache
def _literal_fields(cls: type) -> dict[str, tuple[Any, ...]]:
    """Field name -> allowed values, for each ``Literal[...]`` field of dataclass ``cls``."""
    hints = typing.get_type_hints(cls)
    return {
        f.name: typing.get_args(hints[f.name])
        for f in dataclasses.fields(cls)
        if typing.get_origin(hints[f.name]) is typing.Literal
    }


def check_bounds(obj: Any) -> None:
    """Raise ``FieldError`` for the first field of dataclass ``obj`` outside its declared ``Bounds``, or a
    ``Literal`` field holding none of its values (``parse`` refuses those first; this holds a config built in
    Python, e.g. by ``dataclasses.replace``, to the same values)."""
    for name, options in _literal_fields(type(obj)).items():
        value = getattr(obj, name)
        if value not in options:
            raise FieldError(name, f"expected one of {list(options)}, got {value!r}")
    for f in dataclasses.fields(obj):
        bounds = f.metadata.get(_BOUNDS)
        value = getattr(obj, f.name)
        if bounds is None or value is None:
            continue
        values = value if isinstance(value, list | tuple) else [value]
        for i, v in enumerate(values):
            if isinstance(v, bool) or not isinstance(v, int | float):
                continue  # a wrong type is the parser's error, not a range error
            if not bounds.contains(v):
                key = f"{f.name}[{i}]" if isinstance(value, list | tuple) else f.name
                raise FieldError(key, f"must be {bounds.describe()}, got {v!r}")


class Validated:
    """Mixin for config dataclasses: the declared field bounds are checked when an instance is built.
    A subclass with its own ``__post_init__`` (cross-field checks, raising ``FieldError``) calls this one first."""

    def __post_init__(self) -> None:
        check_bounds(self)


class _Loader(yaml.SafeLoader):
    """YAML's safe loader, reading ``1e-4`` and ``1.0e30`` as numbers (YAML 1.1 wants ``1.0e-4``, so PyYAML
    returned the string '1e-4' and a learning rate typed that way was refused as "not a number"), and
    refusing a key given twice in one mapping (PyYAML keeps the last silently) and an integer too long to read
    (Python's ValueError, not a YAML error, from PyYAML)."""

    def construct_mapping(self, node: yaml.MappingNode, deep: bool = False) -> dict:
        self.flatten_mapping(node)
        seen = set()
        for key_node, _ in node.value:
            key = self.construct_object(key_node, deep=deep)
            if isinstance(key, str | int | float | bool) and key in seen:
                raise yaml.constructor.ConstructorError(
                    "while reading a mapping", node.start_mark, f"key {key!r} is given twice", key_node.start_mark
                )
            seen.add(key)
        return super().construct_mapping(node, deep=deep)

    def construct_yaml_int(self, node: yaml.ScalarNode) -> int:
        """An integer; one too long for Python to read (over 4300 digits) is a YAML error at its position."""
        try:
            return super().construct_yaml_int(node)
        except ValueError as err:
            problem = f"integer of {len(node.value)} characters is too long to read"
            raise yaml.constructor.ConstructorError(None, None, problem, node.start_mark) from err


_Loader.add_constructor("tag:yaml.org,2002:int", _Loader.construct_yaml_int)
_Loader.add_implicit_resolver(
    "tag:yaml.org,2002:float",
    re.compile(r"^[-+]?(?:[0-9][0-9_]*(?:\.[0-9_]*)?|\.[0-9_]+)[eE][-+]?[0-9]+$"),
    list("-+0123456789."),
)


def load_yaml(text: str) -> Any:
    """One YAML document, safely (no tags that build objects), scientific notation read as numbers."""
    return yaml.load(text, Loader=_Loader)  # a SafeLoader subclass: builds no objects


def read_yaml_mapping(path: Path) -> dict[str, Any]:
    """Read a YAML file whose top level is a mapping; malformed YAML, or a file that is not UTF-8 text, is a
    ConfigError naming the file."""
    try:
        text = path.read_bytes().decode("utf-8")
    except OSError as err:
        raise ConfigError(str(path), "", f"cannot read file ({err.strerror})") from err
    except UnicodeDecodeError as err:  # a ValueError that named neither the file nor where
        line = err.object[: err.start].count(b"\n") + 1
        raise ConfigError(str(path), "", f"not UTF-8 text: byte 0x{err.object[err.start]:02x} on line {line}") from err
    try:
        data = load_yaml(text)
    except yaml.YAMLError as err:
        mark = getattr(err, "problem_mark", None)
        where = f" at line {mark.line + 1}, column {mark.column + 1}" if mark is not None else ""
        problem = getattr(err, "problem", None) or str(err).splitlines()[0]
        raise ConfigError(str(path), "", f"malformed YAML{where}: {problem}") from err
    if data is None:
        return {}
    if not isinstance(data, dict):
        raise ConfigError(str(path), "", f"top level must be a mapping, got {type(data).__name__}")
    return data


def parse(cls: type[T], data: Any, source: str, key: str = "") -> T:
    """Build dataclass ``cls`` from a mapping, validating keys, value types and ranges recursively."""
    return _parse_value(cls, data, source, key)


def parse_value(tp: Any, value: Any, source: str, key: str) -> Any:
    """One value checked against type ``tp`` (``bool``, ``int``, ``str | None``, ...), as ``parse`` checks a field."""
    return _parse_value(tp, value, source, key)


def _join(key: str, sub: str | int) -> str:
    if isinstance(sub, int):
        return f"{key}[{sub}]"
    return f"{key}.{sub}" if key else sub


def _parse_dataclass(cls: type, data: Any, source: str, key: str) -> Any:
    if not isinstance(data, dict):
        raise ConfigError(source, key or "<root>", f"expected a mapping, got {type(data).__name__}")
    hints = typing.get_type_hints(cls)
    fields = {f.name: f for f in dataclasses.fields(cls) if f.init}
    # YAML keys need not be strings (``1: x``, ``null: x``): name them as written, sorted as text (sorting an int
    # among strings was a TypeError, and an int key was shown as a list index)
    unknown = sorted((k if isinstance(k, str) else repr(k) for k in data if k not in fields), key=str)
    if unknown:
        raise ConfigError(source, _join(key, unknown[0]), f"unknown key (allowed: {', '.join(sorted(fields))})")
    kwargs = {}
    for name, field in fields.items():
        if name in data:
            kwargs[name] = _parse_value(hints[name], data[name], source, _join(key, name))
        elif field.default is dataclasses.MISSING and field.default_factory is dataclasses.MISSING:
            raise ConfigError(source, _join(key, name), "missing required key")
    try:
        return cls(**kwargs)
    except FieldError as err:
        raise ConfigError(source, _join(key, err.key), err.message) from err
    except (ValueError, TypeError) as err:
        raise ConfigError(source, key or "<root>", str(err)) from err


def _parse_value(tp: Any, value: Any, source: str, key: str) -> Any:
    origin = typing.get_origin(tp)
    if dataclasses.is_dataclass(tp):
        return _parse_dataclass(tp, value, source, key)
    if origin in (typing.Union, types.UnionType):
        args = typing.get_args(tp)
        if value is None and type(None) in args:
            return None
        (inner,) = [a for a in args if a is not type(None)]
        return _parse_value(inner, value, source, key)
    if origin is list:
        (inner,) = typing.get_args(tp)
        if not isinstance(value, list):
            raise ConfigError(source, key, f"expected a list, got {value!r}")
        return [_parse_value(inner, v, source, _join(key, i)) for i, v in enumerate(value)]
    if origin is typing.Literal:
        options = typing.get_args(tp)
        if value not in options:
            raise ConfigError(source, key, f"expected one of {list(options)}, got {value!r}")
        return value
    if tp is float:
        if isinstance(value, bool) or not isinstance(value, int | float):
            raise ConfigError(source, key, f"expected a number, got {value!r}")
        try:
            number = float(value)
        except OverflowError:  # an integer literal beyond float64
            number = math.inf
        if not math.isfinite(number):
            shown = value if isinstance(value, float) else f"an integer of about 1e{int(math.log10(abs(value)))}"
            raise ConfigError(source, key, f"expected a finite number, got {shown}")
        return number
    if tp is int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise ConfigError(source, key, f"expected an integer, got {value!r}")
        return value
    if tp is bool:
        if not isinstance(value, bool):
            raise ConfigError(source, key, f"expected true or false, got {value!r}")
        return value
    if tp is str:
        if not isinstance(value, str):
            raise ConfigError(source, key, f"expected a string, got {value!r}")
        return value
    raise TypeError(f"unsupported schema type {tp!r} at {key}")
