"""Messages as text the way ``ros2 topic echo`` prints them (block YAML), a field by dotted path,
and flat CSV rows. Works on rclpy messages and on rosbags' decoded dataclasses alike."""

from __future__ import annotations

import array
from typing import Any

import numpy as np

__all__ = ["field_value", "flat_values", "one_line", "to_yaml"]


def _fields(msg: Any) -> list[str]:
    if hasattr(msg, "get_fields_and_field_types"):
        return list(msg.get_fields_and_field_types())
    if hasattr(msg, "__dataclass_fields__"):
        return [f for f in msg.__dataclass_fields__ if f != "__msgtype__"]
    return []


def _is_message(value: Any) -> bool:
    return bool(_fields(value))


def _is_sequence(value: Any) -> bool:
    return isinstance(value, (list, tuple, np.ndarray, array.array))


def _scalar(value: Any) -> str:
    if isinstance(value, (bool, np.bool_)):
        return "true" if value else "false"
    if isinstance(value, str):
        return "''" if value == "" else value if value.replace("_", "").replace("/", "").isalnum() else repr(value)
    if isinstance(value, (float, np.floating)):
        return repr(float(value))
    if isinstance(value, (int, np.integer)):
        return str(int(value))
    return str(value)


def to_yaml(msg: Any, indent: int = 0) -> str:
    """Block YAML of a message, as ros2 topic echo prints it (without the trailing ``---``)."""
    pad = "  " * indent
    lines = []
    for name in _fields(msg):
        value = getattr(msg, name)
        if _is_message(value):
            lines.append(f"{pad}{name}:")
            lines.append(to_yaml(value, indent + 1))
        elif _is_sequence(value):
            items = list(value)
            if not items:
                lines.append(f"{pad}{name}: []")
                continue
            lines.append(f"{pad}{name}:")
            for item in items:
                if _is_message(item):
                    body = to_yaml(item, indent + 1).lstrip()
                    lines.append(f"{pad}- {body}")
                else:
                    lines.append(f"{pad}- {_scalar(item)}")
        else:
            lines.append(f"{pad}{name}: {_scalar(value)}")
    return "\n".join(lines)


def field_value(msg: Any, path: str) -> Any:
    """The value at a dotted path (``header.stamp.sec``, ``position``, ``wrench.force.y``).

    Raises:
        ValueError: a part of the path is not a field.
    """
    value = msg
    for part in path.split("."):
        if part not in _fields(value):
            raise ValueError(f"'{path}': no field '{part}' (fields: {', '.join(_fields(value)) or 'none'})")
        value = getattr(value, part)
    return value


def flat_values(value: Any) -> list[str]:
    """Leaf values of a message or field, depth first: a CSV row."""
    if _is_message(value):
        return [v for name in _fields(value) for v in flat_values(getattr(value, name))]
    if _is_sequence(value):
        return [v for item in value for v in flat_values(item)]
    return [_scalar(value) if not isinstance(value, str) else value]


def one_line(value: Any) -> str:
    """A field's value on one line: scalars as themselves, arrays as [a, b], messages as CSV."""
    if _is_message(value):
        return ",".join(flat_values(value))
    if _is_sequence(value):
        return "[" + ", ".join(flat_values(value)) + "]"
    return _scalar(value)
