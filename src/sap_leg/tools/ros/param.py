"""``sapleg param get|set|describe NODE NAME [VALUE]``: the ros2 param commands, over the nodes' parameter
services (rclpy's AsyncParameterClient), with ros2's wording. A value is read as YAML, as ``ros2 param
set`` does (``2.0`` a double, ``2`` an integer, ``[1.0, 2.0]`` a double array)."""

from __future__ import annotations

import sys

__all__ = ["describe", "get", "set_"]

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
