"""The schema parser: numbers must be finite, declared field bounds hold for parsed and constructed configs."""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Literal

import pytest

from jacta_warp.config import (
    Bounds,
    ConfigError,
    FieldError,
    Validated,
    bounded,
    load_yaml,
    parse,
    parse_value,
    read_yaml_mapping,
)


@dataclass(frozen=True, kw_only=True)
class Inner(Validated):
    weights: list[float] = bounded(default_factory=lambda: [1.0], ge=0)


@dataclass(frozen=True, kw_only=True)
class Outer(Validated):
    rate: float = bounded(0.5, gt=0, le=1)
    count: int = bounded(1, ge=1)
    limit: int | None = bounded(None, ge=0)
    mode: Literal["ramp", "retarget"] = "ramp"
    inner: Inner = Inner()


def test_bounds_describe_and_contain() -> None:
    unit = Bounds(low=0, high=1, low_inclusive=False)
    assert unit.describe() == "in (0, 1]" and unit.contains(1.0) and not unit.contains(0.0)
    assert not Bounds(low=0).contains(float("nan")) and Bounds(low=0).describe() == ">= 0"


@pytest.mark.parametrize(
    ("data", "match"),
    [
        ({"rate": 0.0}, r"src: rate: must be in \(0, 1\], got 0.0"),
        ({"rate": float("nan")}, r"src: rate: expected a finite number, got nan"),
        ({"count": 0}, r"src: count: must be >= 1, got 0"),
        ({"limit": -1}, r"src: limit: must be >= 0, got -1"),
        ({"inner": {"weights": [1.0, -2.0]}}, r"src: inner\.weights\[1\]: must be >= 0, got -2.0"),
        ({"inner": {"weights": [float("inf")]}}, r"src: inner\.weights\[0\]: expected a finite number"),
        (
            {"rate": int("1" + "0" * 400)},
            r"src: rate: expected a finite number, got an integer of about 1e400",
        ),  # beyond float64
        ({"mode": "Retarget"}, r"src: mode: expected one of \['ramp', 'retarget'\], got 'Retarget'"),
        ({"mode": 3}, r"src: mode: expected one of \['ramp', 'retarget'\], got 3"),
    ],
)
def test_parse_names_source_and_key_of_an_out_of_range_value(data: dict, match: str) -> None:
    with pytest.raises(ConfigError, match=match):
        parse(Outer, data, "src")


def test_bounds_hold_for_a_config_built_in_python_too() -> None:
    with pytest.raises(FieldError, match=r"rate: must be in \(0, 1\], got 2"):
        Outer(rate=2)
    assert Outer(limit=None).limit is None and Outer(limit=0).limit == 0
    with pytest.raises(FieldError, match=r"mode: expected one of \['ramp', 'retarget'\], got 'Retarget'"):
        dataclasses.replace(Outer(), mode="Retarget")  # was accepted, and a consumer read it as 'ramp'
    assert Bounds(low=0, high=2**63, high_inclusive=False).describe() == "in [0, 9223372036854775808)"


def test_parse_value_accepts_only_true_or_false_for_a_flag() -> None:
    assert parse_value(bool, False, "command line", "quiet") is False
    for bad in ("fals", 0, 2, None):
        with pytest.raises(ConfigError, match="command line: quiet: expected true or false"):
            parse_value(bool, bad, "command line", "quiet")


def test_yaml_reads_scientific_notation_as_numbers_and_refuses_repeated_keys(tmp_path) -> None:
    assert load_yaml("[1e-4, 1.0e30, -2E3, .5e2, 1e, e5]") == [1e-4, 1e30, -2000.0, 50.0, "1e", "e5"]
    (tmp_path / "a.yaml").write_text("horizon: 75\nmodel: scene.xml\nhorizon: 80\n")
    with pytest.raises(ConfigError, match=r"a\.yaml: malformed YAML at line 3, column 1: key 'horizon' is given twice"):
        read_yaml_mapping(tmp_path / "a.yaml")
    (tmp_path / "b.yaml").write_text("seed: 1" + "0" * 5000 + "\n")  # was a raw ValueError from inside PyYAML
    with pytest.raises(ConfigError, match=r"b\.yaml: malformed YAML at line 1, column 7: integer of 5001 characters"):
        read_yaml_mapping(tmp_path / "b.yaml")


def test_a_yaml_file_that_is_not_utf8_is_named(tmp_path) -> None:
    """Was a bare UnicodeDecodeError ("'utf-8' codec can't decode byte 0xff in position 9") naming no file."""
    (tmp_path / "task.yaml").write_bytes(b"horizon: 5\n# caf\xe9\n")  # Latin-1, as an editor may save it
    with pytest.raises(ConfigError, match=r"task\.yaml: not UTF-8 text: byte 0xe9 on line 2"):
        read_yaml_mapping(tmp_path / "task.yaml")


def test_unknown_keys_that_are_not_strings_are_named() -> None:
    """``1: x`` beside ``foo: y`` was a TypeError from sorting an int among strings; ``1`` alone read as "[1]"."""
    with pytest.raises(ConfigError, match=r"src: 1: unknown key \(allowed: count, inner, limit, mode, rate\)"):
        parse(Outer, {1: "x", "foo": "y"}, "src")
    with pytest.raises(ConfigError, match=r"src: inner\.None: unknown key"):
        parse(Outer, {"inner": {None: 1}}, "src")
