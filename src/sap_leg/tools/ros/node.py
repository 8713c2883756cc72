"""``sapleg node list`` / ``node info NODE``: the ros2 node commands on rclpy, for any ROS 2 Jazzy graph
on the domain, printed as ros2 prints them (full names; per node its subscribers, publishers, service
servers and clients, action servers and clients, each with its type)."""

from __future__ import annotations

import sys

__all__ = ["info", "list_nodes"]


def _full(namespace: str, name: str) -> str:
    return f"{namespace.rstrip('/')}/{name}"


def list_nodes() -> int:
    """``node list``: every node's full name, sorted, once discovery settled (sap_leg.tools.ros.topic)."""
    from sap_leg.tools.ros.topic import _Session

    session = _Session()
    try:
        session.settle()
        own = session.node.get_fully_qualified_name()
        for name in sorted({_full(ns, n) for n, ns in session.node.get_node_names_and_namespaces()} - {own}):
            print(name)
    finally:
        session.close()
    return 0


def info(full_name: str) -> int:
    """``node info NODE``: its endpoints with their types, as ros2 node info prints them."""
    from rclpy.action import get_action_client_names_and_types_by_node, get_action_server_names_and_types_by_node

    from sap_leg.tools.ros.topic import _Session

    if not full_name.startswith("/"):
        full_name = "/" + full_name
    namespace, _, name = full_name.rpartition("/")
    namespace = namespace or "/"
    session = _Session()
    try:
        session.settle()
        known = {_full(ns, n) for n, ns in session.node.get_node_names_and_namespaces()}
        if full_name not in known:
            print(f"Unable to find node '{full_name}'", file=sys.stderr)
            return 1
        node = session.node
        sections = [
            ("Subscribers", node.get_subscriber_names_and_types_by_node(name, namespace)),
            ("Publishers", node.get_publisher_names_and_types_by_node(name, namespace)),
            ("Service Servers", node.get_service_names_and_types_by_node(name, namespace)),
            ("Service Clients", node.get_client_names_and_types_by_node(name, namespace)),
            ("Action Servers", get_action_server_names_and_types_by_node(node, name, namespace)),
            ("Action Clients", get_action_client_names_and_types_by_node(node, name, namespace)),
        ]
        print(full_name)
        for title, entries in sections:
            print(f"  {title}:")
            for topic, types in sorted(entries):
                print(f"    {topic}: {', '.join(types)}")
    finally:
        session.close()
    return 0
