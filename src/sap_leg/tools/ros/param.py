"""``sapleg param get|set|describe NODE NAME [VALUE]``, ``param list NODE``, ``param dump NODE [-o FILE]``
and ``param load NODE FILE``: the ros2 param commands, over the nodes' parameter services (rclpy's
AsyncParameterClient), with ros2's wording. A value is read as YAML, as ``ros2 param set`` does (``2.0`` a
double, ``2`` an integer, ``[1.0, 2.0]`` a double array). A dump is ros2 param dump's YAML
(``/ns/node: ros__parameters: {name: value}``): ``param load`` reads it back, and
``scripts/launch_graph.sh --params-file FILE`` starts a run with it."""

from __future__ import annotations

import sys
from pathlib import Path
from typing import Any

__all__ = ["describe", "dump", "get", "list_", "load", "parameter_msg", "set_"]

SERVICE_WAIT_S = 10.0


def _client(node_name: str):  # -> (rclpy node, parameter client, executor)
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.parameter_client import AsyncParameterClient

    rclpy.init()
    node = rclpy.create_node("sapleg_param_client")
    client = AsyncParameterClient(node, node_name)
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    return node, client, executor


def _call(executor, future, node_name: str):
    """The service's answer, or None after saying that ``node_name`` gave none."""
    executor.spin_until_future_complete(future, timeout_sec=SERVICE_WAIT_S)
    if future.done():
        return future.result()
    print(f"sapleg param: error: no answer from '{node_name}'", file=sys.stderr)
    return None


def _run(node_name: str, action) -> int:
    import rclpy

    node, client, executor = _client(node_name)
    try:
        if not client.wait_for_services(timeout_sec=SERVICE_WAIT_S):
            print(
                f"sapleg param: error: node '{node_name}' not found (no parameter services within "
                f"{SERVICE_WAIT_S:g} s)",
                file=sys.stderr,
            )
            return 1
        return action(client, executor)
    finally:
        node.destroy_node()
        rclpy.try_shutdown()


def get(node_name: str, name: str) -> int:
    """Print a parameter's value as ``ros2 param get`` does."""
    from rcl_interfaces.msg import ParameterType
    from rclpy.parameter import parameter_value_to_python

    words = {
        ParameterType.PARAMETER_BOOL: "Boolean value",
        ParameterType.PARAMETER_INTEGER: "Integer value",
        ParameterType.PARAMETER_DOUBLE: "Double value",
        ParameterType.PARAMETER_STRING: "String value",
        ParameterType.PARAMETER_DOUBLE_ARRAY: "Double values",
    }

    def action(client, executor) -> int:
        response = _call(executor, client.get_parameters([name]), node_name)
        if response is None:
            return 1
        value = response.values[0]
        if value.type == ParameterType.PARAMETER_NOT_SET:
            print(f"Parameter not set: {name}")
            return 1
        shown = parameter_value_to_python(value)
        print(
            f"{words.get(value.type, 'Value')} {'are' if isinstance(shown, list) else 'is'}: "
            f"{list(shown) if not isinstance(shown, (bool, int, float, str)) else shown}"
        )
        return 0

    return _run(node_name, action)


def set_(node_name: str, name: str, text: str) -> int:
    """Set a parameter as ``ros2 param set`` does; exit 1 with the node's reason when it refuses."""
    from rcl_interfaces.msg import Parameter as ParameterMsg
    from rclpy.parameter import get_parameter_value

    def action(client, executor) -> int:
        response = _call(
            executor, client.set_parameters([ParameterMsg(name=name, value=get_parameter_value(text))]), node_name
        )
        if response is None:
            return 1
        result = response.results[0]
        if result.successful:
            print("Set parameter successful")
            return 0
        print(f"Setting parameter failed: {result.reason}")
        return 1

    return _run(node_name, action)


def describe(node_name: str, name: str) -> int:
    """Print a parameter's descriptor as ``ros2 param describe`` does."""
    from rcl_interfaces.msg import ParameterType

    types = {
        ParameterType.PARAMETER_BOOL: "boolean",
        ParameterType.PARAMETER_INTEGER: "integer",
        ParameterType.PARAMETER_DOUBLE: "double",
        ParameterType.PARAMETER_STRING: "string",
        ParameterType.PARAMETER_DOUBLE_ARRAY: "double array",
    }

    def action(client, executor) -> int:
        response = _call(executor, client.describe_parameters([name]), node_name)
        if response is None:
            return 1
        d = response.descriptors[0]
        if d.type == ParameterType.PARAMETER_NOT_SET:
            print(f"Parameter not set: {name}")
            return 1
        print(f"Parameter name: {d.name}")
        print(f"  Type: {types.get(d.type, 'unknown')}")
        if d.description:
            print(f"  Description: {d.description}")
        if d.read_only or d.additional_constraints or d.floating_point_range or d.integer_range:
            print("  Constraints:")
            if d.read_only:
                print("    Read only: true")
            if d.additional_constraints:
                print(f"    Additional constraints: {d.additional_constraints}")
            for r in (*d.floating_point_range, *d.integer_range):
                print(f"    Min value: {r.from_value}")
                print(f"    Max value: {r.to_value}")
        return 0

    return _run(node_name, action)


def _names(client, executor, node_name: str) -> list[str] | None:  # noqa: ANN001 - rclpy objects
    response = _call(executor, client.list_parameters([], 0), node_name)
    return None if response is None else sorted(response.result.names)


def list_(node_name: str) -> int:
    """Print the node's parameter names as ``ros2 param list NODE`` does (indented, sorted)."""

    def action(client, executor) -> int:
        names = _names(client, executor, node_name)
        if names is None:
            return 1
        for name in names:
            print(f"  {name}")
        return 0

    return _run(node_name, action)


def dump(node_name: str, output: str | None) -> int:
    """Write every parameter of the node as ``ros2 param dump`` does (to stdout, or ``output``)."""
    from rclpy.parameter import parameter_value_to_python

    def action(client, executor) -> int:
        names = _names(client, executor, node_name)
        if names is None:
            return 1
        response = _call(executor, client.get_parameters(names), node_name)
        if response is None:
            return 1
        values = {}
        for name, value in zip(names, response.values):
            v = parameter_value_to_python(value)
            values[name] = v.tolist() if hasattr(v, "tolist") else (list(v) if isinstance(v, tuple) else v)
        import yaml

        text = yaml.safe_dump({node_name: {"ros__parameters": values}}, sort_keys=False, default_flow_style=None)
        if output is None:
            print(text, end="")
        else:
            Path(output).write_text(text, encoding="utf-8")
            print(f"Saved parameters of {node_name} to {output}")
        return 0

    return _run(node_name, action)


def load(node_name: str, path: str) -> int:
    """Set the node's parameters from a ``param dump`` file (its section ``node_name`` or ``/**``), each
    as ``ros2 param load`` does, one line per parameter; a read-only one (its descriptor says so) is
    skipped and said (it takes a restart: ``launch_graph.sh --params-file``). Exit 1 when a set was
    refused."""
    from sap_leg.core.config import ConfigError
    from sap_leg.core.config import params_entry

    try:
        _, section = params_entry(Path(path), node_name)
    except ConfigError as exc:  # unreadable, or no section for the node
        print(f"sapleg param load: error: {exc}", file=sys.stderr)
        return 2

    def action(client, executor) -> int:
        failed = 0
        described = _call(executor, client.describe_parameters(list(section)), node_name)
        if described is None:
            return 1
        read_only = {d.name for d in described.descriptors if d.read_only}
        for name, value in section.items():
            if name in read_only:
                print(f"Set parameter {name} skipped: read-only (a new run takes it: launch_graph.sh --params-file)")
                continue
            response = _call(executor, client.set_parameters([parameter_msg(name, value)]), node_name)
            if response is None:
                return 1
            result = response.results[0]
            if result.successful:
                print(f"Set parameter {name} successful")
            else:
                failed += 1
                print(f"Set parameter {name} failed: {result.reason}")
        return 1 if failed else 0

    return _run(node_name, action)


def parameter_msg(name: str, value: Any) -> Any:
    """An rcl_interfaces/Parameter of a Python value (its ROS type from the value, as rclpy infers it: a
    float a double, a list of floats a double array): what ``param load`` and ``replay`` send."""
    from rclpy.parameter import Parameter

    return Parameter(name, value=value).to_parameter_msg()
