"""The graph's topics on rclpy: the QoS of the data topics, and the message class of a topic of the
wiring table (sap_leg.core.wiring, the one table of names, types, publishers, subscribers, watchdogs)."""

from __future__ import annotations

import importlib
from typing import Any

from sap_leg.core.wiring import LEG_GRAPH, TOPICS, Graph

__all__ = ["TOPICS", "latched_qos", "message_class", "qos_for", "type_class"]


def type_class(type_name: str) -> Any:
    """The rclpy message class of ``type_name`` (``sensor_msgs/msg/JointState``), imported."""
    package, _, type_ = type_name.split("/")
    return getattr(importlib.import_module(f"{package}.msg"), type_)


def message_class(name: str, table: Graph = LEG_GRAPH) -> Any:
    """The rclpy message class of topic ``name`` of ``table`` (its type in the wiring table, imported)."""
    return type_class(table.topic(name).type_name)


def qos_for(mode: str, depth: int, *, reader: bool = False):  # noqa: ANN201 - rclpy type, imported lazily
    """QoS of the graph's data topics.

    Writers are reliable (a tool that asks for it, like the recorder, gets every message), transient-local
    in lockstep so a reader matched late still receives the first ticks (the plant waits for it, so
    nothing is published past the depth). The nodes' own readers are reliable in lockstep (every message
    is needed) and best effort in realtime: a sample re-sent late is of no use there, and Fast DDS makes
    a reliable writer whose history is full wait (up to 100 ms a sample, then drop it) for the
    acknowledgement of every reliable reader, also of one whose process died, until that participant's
    lease expires (5 s, config/fastdds.xml): with best-effort readers a killed node cannot stall the
    others' writers that way.
    """
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

    lockstep = mode == "lockstep"
    return QoSProfile(
        history=HistoryPolicy.KEEP_LAST,
        depth=depth,
        reliability=ReliabilityPolicy.RELIABLE if lockstep or not reader else ReliabilityPolicy.BEST_EFFORT,
        durability=DurabilityPolicy.TRANSIENT_LOCAL if lockstep else DurabilityPolicy.VOLATILE,
    )


def latched_qos():  # noqa: ANN201 - rclpy type, imported lazily
    """QoS of a ``latched`` topic of the table (/robot_description): reliable, transient-local, depth 1 in
    both modes, so a viewer or recorder that joins late still gets the one message."""
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

    return QoSProfile(
        history=HistoryPolicy.KEEP_LAST,
        depth=1,
        reliability=ReliabilityPolicy.RELIABLE,
        durability=DurabilityPolicy.TRANSIENT_LOCAL,
    )
