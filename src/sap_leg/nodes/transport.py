"""The 1 kHz path's subscriptions: taken as bytes by the node's own thread, outside any executor.

An executor wakes a Python callback for every message; the graph's blocks need far fewer wake-ups (the
controller runs on every third sample, the valve loop needs two messages of each tick at once). So each
node's data subscriptions are rcl subscriptions of the node that no executor sees (they are made with
``_rclpy.Subscription``, as ``rclpy.wait_for_message`` does, and never enter ``Node.subscriptions``):
the node's thread waits on the ones that can complete its next tick (an rcl wait set, which releases the
GIL) and takes every pending message of every subscription in one go (``take_message`` raw: the CDR
bytes and the message info). The node's parameter services and /diagnostics timer stay on an executor
in a second thread.
"""

from __future__ import annotations

import time
from collections.abc import Iterable
from typing import Any

from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy
from rclpy.node import Node
from rclpy.qos import QoSProfile
from rclpy.signals import SignalHandlerGuardCondition
from rclpy.type_support import check_is_valid_msg_type

__all__ = ["TakeSubscriptions", "raw_sender"]


class TakeSubscriptions:
    """Raw subscriptions of ``node`` to ``topics`` (relative name -> message class), taken by hand.

    ``wait(topics, timeout_s)`` blocks until one of ``topics`` has a message, SIGINT/SIGTERM arrives or
    the timeout passes; ``drain()`` takes every pending message of every topic.
    """

    def __init__(self, node: Node, topics: dict[str, Any], qos: QoSProfile) -> None:
        self.node = node
        self.types = dict(topics)
        self.handles: dict[str, Any] = {}
        for topic, msg_type in topics.items():
            check_is_valid_msg_type(msg_type)  # imports the type support
            with node.handle:
                self.handles[topic] = _rclpy.Subscription(node.handle, msg_type, topic, qos.get_c_qos_profile())
        self._signals = SignalHandlerGuardCondition(context=node.context)
        self._wait_set = _rclpy.WaitSet(len(self.handles), 1, 0, 0, 0, 0, node.context.handle)
        self.taken = 0

    def wait(self, topics: Iterable[str], timeout_s: float) -> None:
        """Block until a message of one of ``topics`` is there, a signal came, or ``timeout_s`` passed."""
        ws = self._wait_set
        ws.clear_entities()
        for topic in topics:
            ws.add_subscription(self.handles[topic])
        ws.add_guard_condition(self._signals.handle)
        ws.wait(max(0, int(timeout_s * 1e9)))

    def drain(self) -> list[tuple[str, bytes, float]]:
        """Every pending message: (topic, CDR bytes, arrival time on this process's monotonic clock, s).

        The arrival time is the middleware's receive time (``received_timestamp``, system clock), so a
        message taken late still counts from when it came."""
        out = []
        offset_ns = time.time_ns() - time.monotonic_ns()
        for topic, handle in self.handles.items():
            msg_type = self.types[topic]
            while True:
                taken = handle.take_message(msg_type, True)
                if taken is None:
                    break
                data, info = taken
                out.append((topic, data, (info["received_timestamp"] - offset_ns) * 1e-9))
        self.taken += len(out)
        return out

    def destroy(self) -> None:
        """Release the subscriptions and the wait set (before the node is destroyed)."""
        for handle in self.handles.values():
            handle.destroy_when_not_in_use()
        self.handles.clear()
        self._wait_set.destroy_when_not_in_use()
        self._signals.destroy()


def raw_sender(publisher: Any) -> Any:
    """``publisher.publish`` for serialized messages, without rclpy's per-call type dispatch and handle
    guard (the data thread sends bytes only, and destroys its publishers only after it has stopped)."""
    return publisher.handle.publish_raw
