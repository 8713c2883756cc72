"""ROS parameters of a node, declared from the config dataclasses (unit, range, meaning) and validated
by the dataclasses' own checks, so a params file gets the same one-line errors as a scenario file.
"""

from __future__ import annotations

import dataclasses
import sys
from typing import Any

from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor, ParameterType
from rclpy.node import Node
from rclpy.parameter import Parameter

from sap_leg.core.config import ConfigError, block_from_mapping, describe_allowed, field_kinds, kind_word

READ_ONLY_WHY = {
    "ScheduleParams": "read only: it shapes the graph (ticks, periods, lags); a new run takes a new value",
    "GraphParams": "read only: it shapes the graph (mode, topics, QoS, timeouts); a new run takes a new value",
    "SafetyParams": "read only: the nodes' input bounds and watchdogs; a new run takes a new value",
    "RealtimeParams": "read only: the bounds the run's realtime verdict is judged by; a new run takes a new value",
}
"""Why a block's parameters cannot change on the running node (their descriptors say it)."""
READ_ONLY_BLOCK_WHY = (
    "read only: a belief or the structure of the block, read at start; a new run takes a new value "
    "(launch_graph.sh --params-file)"
)
LIVE_WHY = "live: a change applies from the node's next run (the tick stamped on /parameter_events)"

__all__ = ["changed_block", "declare_blocks", "params_source", "plain_value"]

_TYPES = {
    "bool": (Parameter.Type.BOOL, ParameterType.PARAMETER_BOOL),
    "int": (Parameter.Type.INTEGER, ParameterType.PARAMETER_INTEGER),
    "float": (Parameter.Type.DOUBLE, ParameterType.PARAMETER_DOUBLE),
    "str": (Parameter.Type.STRING, ParameterType.PARAMETER_STRING),
}


def params_source(argv: list[str] | None = None) -> str:
    """The params file(s) named on the command line, for error messages."""
    argv = sys.argv if argv is None else argv
    files = [argv[i + 1] for i, a in enumerate(argv[:-1]) if a == "--params-file"]
    return ", ".join(files) if files else "the node's parameters"


def _param_types(kind: str) -> tuple[Parameter.Type, int]:
    """ROS parameter type of a field of ``kind`` (sap_leg.core.config.field_kinds)."""
    if kind == "tuple":
        return Parameter.Type.DOUBLE_ARRAY, ParameterType.PARAMETER_DOUBLE_ARRAY
    return _TYPES[kind]


def _descriptor(f: dataclasses.Field[Any], kind: str, block: str) -> ParameterDescriptor:
    meta = f.metadata
    _, type_id = _param_types(kind)
    live = bool(meta.get("live", False))
    why = LIVE_WHY if live else READ_ONLY_WHY.get(block, READ_ONLY_BLOCK_WHY)
    descriptor = ParameterDescriptor(
        name=f.name,
        type=type_id,
        description=f"{meta['doc']} [{meta['unit']}]; {why}",
        additional_constraints=describe_allowed(meta, kind_word(kind)),
        read_only=not live,  # rclpy refuses a set of a read-only one ("Trying to set a read-only parameter")
    )
    low, high = meta["low"], meta["high"]
    # a live parameter is range-checked by the block's own validator (the same one-line reason as at
    # start); rclpy's range check would answer first, in its own words
    if low is not None and high is not None and meta["choices"] is None and not live:
        if type_id == ParameterType.PARAMETER_DOUBLE:
            descriptor.floating_point_range = [
                FloatingPointRange(from_value=float(low), to_value=float(high), step=0.0)
            ]
        elif type_id == ParameterType.PARAMETER_INTEGER:
            descriptor.integer_range = [IntegerRange(from_value=int(low), to_value=int(high), step=1)]
    return descriptor


def plain_value(value: Any) -> Any:
    """A ROS parameter's value as a block field takes it (an array as a list)."""
    return list(value) if isinstance(value, (list, tuple)) or hasattr(value, "tolist") else value


def changed_block(block: Any, changes: dict[str, Any], where: str) -> Any:
    """``block`` with ``changes`` (field -> ROS parameter value), validated as at start (range, length,
    cross-field and stability checks: sap_leg.core.config.block_from_mapping).

    Raises:
        ConfigError: a value the block refuses (one line).
    """
    values = dataclasses.asdict(block)
    values.update({name: plain_value(value) for name, value in changes.items()})
    return block_from_mapping(type(block), values, where)


def _override_values(
    node: Node, classes: list[type[Any]], where: str, prefixes: dict[type[Any], str]
) -> list[dict[str, Any]]:
    # rclpy keeps the --params-file / -p values in Node._parameter_overrides; read them before declaring
    # so that a bad value is reported by our validator (file, key, value, what is allowed)
    overrides = getattr(node, "_parameter_overrides", {})
    known = {prefixes.get(cls, "") + f.name for cls in classes for f in dataclasses.fields(cls)} | {"use_sim_time"}
    unknown = sorted(set(overrides) - known)
    if unknown:
        raise ConfigError(
            f"{where}: unknown parameter '{unknown[0]}' for {node.get_name()}; `sapleg params` writes every key "
            "it takes"
        )
    out = []
    for cls in classes:
        prefix = prefixes.get(cls, "")
        values: dict[str, Any] = {}
        for f in dataclasses.fields(cls):
            if prefix + f.name not in overrides:
                continue
            value = overrides[prefix + f.name].value
            if field_kinds(cls)[f.name] == "float" and isinstance(value, int) and not isinstance(value, bool):
                raise ConfigError(
                    f"{where}: key '{prefix}{f.name}': value {value!r} is not allowed; expected "
                    f"{describe_allowed(f.metadata, 'a number')} "
                    "written with a dot (ROS reads it as an integer)"
                )
            values[f.name] = plain_value(value)
        out.append(values)
    return out


def declare_blocks(
    node: Node, classes: list[type[Any]], argv: list[str] | None = None, prefixes: dict[type[Any], str] | None = None
) -> list[Any]:
    """Declare every field of ``classes`` as a parameter and build the validated dataclasses
    (``argv``: the node's own arguments when it has them, for error messages; else the process's).
    ``prefixes``: a block's parameters under a name of their own (``body.``: ``body.trunk_mass_kg``, a
    nested ``body:`` mapping in a params file), for a node that holds blocks whose keys would clash.

    The gains marked live (sap_leg.core.config.schema.spec) are writable: the node validates and applies
    a change itself (sap_leg.nodes.base.LegNode). Every other parameter is read-only (its descriptor says
    why): rclpy refuses a set at run time ("Trying to set a read-only parameter").

    Raises:
        ConfigError: a missing, unknown-typed or out-of-range value (one line: file, key, value, allowed).
    """
    where = params_source(argv)
    prefixes = prefixes or {}
    mappings = _override_values(node, classes, where, prefixes)
    blocks = [
        block_from_mapping(cls, values, f"{where} ({prefixes[cls].rstrip('.')})" if cls in prefixes else where)
        for cls, values in zip(classes, mappings)
    ]
    for cls in classes:
        prefix = prefixes.get(cls, "")
        for f in dataclasses.fields(cls):
            kind = field_kinds(cls)[f.name]
            descriptor = _descriptor(f, kind, cls.__name__)
            descriptor.name = prefix + f.name
            node.declare_parameter(prefix + f.name, _param_types(kind)[0], descriptor)
    return blocks
