"""The schema of the parameter blocks: each field's unit, range and meaning (:func:`spec`), its kind
from the dataclass's type hints, and the validation that turns a mapping into a block with one-line
errors naming the file, the key, the value and what is allowed."""

from __future__ import annotations

import dataclasses
import math
import typing
from collections.abc import Mapping
from dataclasses import field
from typing import Any

__all__ = [
    "ConfigError",
    "block_from_mapping",
    "describe_allowed",
    "field_kinds",
    "kind_word",
    "live_fields",
    "spec",
]

_KINDS = {bool: "bool", int: "int", float: "float", str: "str"}


def field_kinds(cls: type[Any]) -> dict[str, str]:
    """Field name -> ``bool``, ``int``, ``float``, ``str`` or ``tuple`` (of floats), from ``cls``'s type hints.

    Raises:
        TypeError: a field of another type (a block may only hold these).
    """
    kinds = {}
    for name, hint in typing.get_type_hints(cls).items():
        if typing.get_origin(hint) is tuple:
            kinds[name] = "tuple"
        elif hint in _KINDS:
            kinds[name] = _KINDS[hint]
        elif typing.get_origin(hint) is not typing.ClassVar:
            raise TypeError(
                f"{cls.__name__}.{name}: a parameter must be bool, int, float, str or a tuple of floats, not {hint}"
            )
    return kinds


def live_fields(cls: type[Any]) -> tuple[str, ...]:
    """The fields of block ``cls`` a user may change on the running node (``spec(live=True)``)."""
    return tuple(f.name for f in dataclasses.fields(cls) if f.metadata.get("live", False))


class ConfigError(Exception):
    """A configuration file or value that cannot be used; the message is one line for the user."""


def spec(
    *,
    unit: str,
    doc: str,
    low: float | None = None,
    high: float | None = None,
    low_open: bool = False,
    length: int | None = None,
    choices: tuple[Any, ...] | None = None,
    live: bool = False,
) -> Any:
    """A block's field: its unit, meaning and allowed values; ``live``: a gain a user may change on the
    running node (a ROS parameter set, applied at the node's next run: sap_leg.nodes.params)."""
    return field(
        metadata={
            "live": live,
            "unit": unit,
            "doc": doc,
            "low": low,
            "high": high,
            "low_open": low_open,
            "length": length,
            "choices": choices,
        }
    )


def describe_allowed(meta: Mapping[str, Any], kind: str) -> str:
    if meta["choices"] is not None:
        return "one of " + ", ".join(repr(c) for c in meta["choices"])
    what = kind
    if meta["length"] is not None:
        what = f"a list of {meta['length']} numbers"
    low, high = meta["low"], meta["high"]
    if low is not None and high is not None:
        lb = "(" if meta["low_open"] else "["
        what += f" in {lb}{low:g}, {high:g}]"
    elif low is not None:
        what += f" {'>' if meta['low_open'] else '>='} {low:g}"
    elif high is not None:
        what += f" <= {high:g}"
    unit = meta["unit"]
    return what + (f" ({unit})" if unit and unit != "-" else "")


def _check_number(value: Any, meta: Mapping[str, Any]) -> bool:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        return False
    v = float(value)
    if not math.isfinite(v):
        return False
    low, high = meta["low"], meta["high"]
    if low is not None and (v <= low if meta["low_open"] else v < low):
        return False
    return not (high is not None and v > high)


def _coerce(name: str, value: Any, f: dataclasses.Field[Any], kind: str, where: str) -> Any:
    meta = f.metadata

    def fail(extra: str = "") -> ConfigError:
        shown = repr(value)
        hint = ""
        if isinstance(value, str) and _looks_like_float(value):
            hint = " (YAML reads an exponent without a dot and a sign as text: write e.g. 2.0e+5 or 200000.0)"
        return ConfigError(
            f"{where}: key '{name}': value {shown} is not allowed; expected "
            f"{describe_allowed(meta, kind_word(kind))}{hint}{extra}"
        )

    if meta["choices"] is not None:
        if value not in meta["choices"] or isinstance(value, bool) != isinstance(meta["choices"][0], bool):
            raise fail()
        return value
    if kind == "bool":
        if not isinstance(value, bool):
            raise fail()
        return value
    if kind == "int":
        if isinstance(value, bool) or not isinstance(value, int) or not _check_number(value, meta):
            raise fail()
        return int(value)
    if kind == "float":
        if not _check_number(value, meta):
            raise fail()
        return float(value)
    if kind == "tuple":
        if not isinstance(value, (list, tuple)) or len(value) != meta["length"]:
            raise fail()
        if not all(_check_number(v, meta) for v in value):
            raise fail()
        return tuple(float(v) for v in value)
    raise AssertionError(f"unsupported field type {kind} for {name}")


def kind_word(kind: str) -> str:
    """How an error names a value of ``kind`` (field_kinds)."""
    return {"bool": "true or false", "int": "an integer", "float": "a number"}.get(kind, "a value")


def _looks_like_float(text: str) -> bool:
    try:
        float(text)
    except ValueError:
        return False
    return True


def block_from_mapping(cls: type[Any], values: dict[str, Any], where: str) -> Any:
    """Build the dataclass ``cls`` from a complete mapping, validating every key.

    Args:
        cls: one of the parameter dataclasses.
        values: key -> value, every field present, no other key.
        where: the file (and section) the values came from, for error messages.

    Raises:
        ConfigError: unknown key, missing key, wrong type, value out of range, or a cross-field check.
    """
    fields = {f.name: f for f in dataclasses.fields(cls)}
    kinds = field_kinds(cls)
    for key in values:
        if key not in fields:
            raise ConfigError(f"{where}: unknown key '{key}'; allowed keys: {', '.join(sorted(fields))}")
    missing = [name for name in fields if name not in values]
    if missing:
        raise ConfigError(
            f"{where}: missing key '{missing[0]}'; expected "
            f"{describe_allowed(fields[missing[0]].metadata, kind_word(kinds[missing[0]]))}"
        )
    kwargs = {name: _coerce(name, values[name], f, kinds[name], where) for name, f in fields.items()}
    obj = cls(**kwargs)
    problem = obj.check()
    if problem is not None:
        key, value, allowed = problem
        raise ConfigError(f"{where}: key '{key}': value {value!r} is not allowed; expected {allowed}")
    return obj
