"""``sapleg topic list/info/echo/hz``: the ros2 topic commands on rclpy, for any ROS 2 Jazzy graph on
the domain (ROS_DOMAIN_ID), not only ours. Output as ros2 prints it; QoS adapts to the publishers."""

from __future__ import annotations

import signal
import sys
import time
from collections import deque
from typing import Any

import numpy as np

__all__ = ["echo", "hz", "info", "list_topics", "matched_qos", "message_class"]

DISCOVERY_MIN_S = 3.5
"""There is no daemon: a command listens at least this long for the graph's endpoints (s). Measured
here: a new participant usually sees the whole graph within 0.3-0.9 s, but now and then one peer only
shows up with Fast DDS's periodic announcement, ~3 s later..."""
DISCOVERY_SETTLE_S = 0.5
"""...then until nothing new has appeared for this long (s)..."""
DISCOVERY_MAX_S = 8.0
"""...and at most this long (s)."""
HZ_DRAIN_PERIOD_S = 0.01
"""How often ``topic hz`` takes what its subscription holds (s): ~10 messages of a 1 kHz topic."""
HZ_DEPTH = 1000
"""History depth of ``topic hz``'s reader (messages): 1 s of a 1 kHz topic, 100 drain periods."""
TEARDOWN_MAX_S = 10.0
"""A command's teardown (executor, node, context, the interpreter's exit) that has not ended after this
long (s; it takes a few ms here) prints every thread's traceback on stderr and exits 1 (faulthandler): once
in a fresh clone's suite, ``topic echo --count 3`` printed its three messages and then did not exit for 57 s
(its graph on the leaked shared-memory environment of the tests; not reproduced in ~360 runs since, on
either transport); a stuck teardown says where it stuck instead of hanging its caller."""


def message_class(msgtype: str) -> Any:
    """The generated Python class of ``pkg/msg/Name`` (rosidl_runtime_py has no wheel here)."""
    import importlib

    package, kind, name = msgtype.split("/")
    return getattr(importlib.import_module(f"{package}.{kind}"), name)


def matched_qos(node: Any, topic: str, depth: int, reliability: str | None = None) -> Any:
    """A subscription QoS compatible with every publisher of ``topic``: reliable and transient-local
    only when all publishers offer it (``reliability`` forces one)."""
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

    infos = node.get_publishers_info_by_topic(topic)
    reliable = bool(infos) and all(i.qos_profile.reliability == ReliabilityPolicy.RELIABLE for i in infos)
    if reliability is not None:
        reliable = reliability == "reliable"
    transient = bool(infos) and all(i.qos_profile.durability == DurabilityPolicy.TRANSIENT_LOCAL for i in infos)
    return QoSProfile(
        history=HistoryPolicy.KEEP_LAST,
        depth=depth,
        reliability=ReliabilityPolicy.RELIABLE if reliable else ReliabilityPolicy.BEST_EFFORT,
        durability=DurabilityPolicy.TRANSIENT_LOCAL if transient else DurabilityPolicy.VOLATILE,
    )


class _Session:
    """An rclpy context, a node and an EventsExecutor for one command."""

    def __init__(self) -> None:
        import os

        import rclpy
        from rclpy.experimental import EventsExecutor
        from rclpy.signals import SignalHandlerOptions

        # no rclpy signal handlers: on SIGTERM they shut the context down under a call in flight (an
        # RCLError for the invalid context, a traceback). Nor a KeyboardInterrupt raised from our own: one
        # that surfaced inside the EventsExecutor's spin left it to abort the process when destroyed (seen
        # here under load, "Fatal Python error: Aborted"). Ctrl-C and SIGTERM set ``stopped``; the
        # command's loops end on it and close node and context in order (as sapleg bag record does).
        rclpy.init(signal_handler_options=SignalHandlerOptions.NO)
        self.stopped = False
        signal.signal(signal.SIGINT, self._stop)
        signal.signal(signal.SIGTERM, self._stop)
        self.rclpy = rclpy
        self.node = rclpy.create_node(f"sapleg_cli_{os.getpid()}")
        self.executor = EventsExecutor()
        self.executor.add_node(self.node)

    def _stop(self, _signum: int, _frame: Any) -> None:
        self.stopped = True

    def running(self) -> bool:
        """Should the command go on? (Not after Ctrl-C or SIGTERM.)"""
        return not self.stopped and self.rclpy.ok()

    def spin_for(self, seconds: float) -> None:
        end = time.monotonic() + seconds
        while self.running() and (left := end - time.monotonic()) > 0:
            self.executor.spin_once(timeout_sec=min(0.05, left))

    def settle(self) -> list[tuple[str, list[str]]]:
        """Topics once discovery has stopped finding new nodes, topics or endpoints (or after DISCOVERY_MAX_S)."""
        start, last, seen = time.monotonic(), time.monotonic(), None
        topics: list[Any] = []
        while time.monotonic() - start < DISCOVERY_MAX_S and self.running():
            self.spin_for(0.05)
            topics = sorted(
                (n, tuple(t), self.node.count_publishers(n), self.node.count_subscribers(n))
                for n, t in self.node.get_topic_names_and_types()
            )
            now = (topics, sorted(self.node.get_node_names_and_namespaces()))
            if now != seen:
                seen, last = now, time.monotonic()
            elif time.monotonic() - last >= DISCOVERY_SETTLE_S and time.monotonic() - start >= DISCOVERY_MIN_S:
                break
        return [(n, list(t)) for n, t, _, _ in topics]

    def wait_for_publisher(self, topic: str, timeout_s: float, who: str = "sapleg topic") -> str | None:
        """The topic's type once it has a publisher, or None after ``timeout_s`` (or a stop); says on
        stderr that it waits when the first look finds none (as ros2's "does not appear to be published yet")."""
        end = time.monotonic() + timeout_s
        said = False
        while time.monotonic() < end and self.running():
            for name, types in self.node.get_topic_names_and_types():
                if name == topic and self.node.count_publishers(topic) > 0:
                    return types[0]
            if not said:
                print(f"{who}: waiting for a publisher of {topic}", file=sys.stderr, flush=True)
                said = True
            self.spin_for(0.05)
        return None

    def close(self) -> None:
        """The command's end (one session a process): executor, node, context, in that order (rclpy's: the
        executor let go of the node's entities before they are destroyed), within TEARDOWN_MAX_S."""
        import faulthandler

        faulthandler.dump_traceback_later(TEARDOWN_MAX_S, exit=True)
        self.executor.shutdown(timeout_sec=1.0)
        self.node.destroy_node()
        self.rclpy.try_shutdown()


def list_topics(show_types: bool) -> int:
    """``topic list [-t]``."""
    session = _Session()
    try:
        for name, types in session.settle():
            print(f"{name} [{', '.join(types)}]" if show_types else name)
    finally:
        session.close()
    return 0


def info(topic: str, timeout_s: float = DISCOVERY_MAX_S) -> int:
    """``topic info TOPIC``: type, publisher and subscription counts."""
    session = _Session()
    try:
        session.settle()
        types = dict(session.node.get_topic_names_and_types())
        if topic not in types:
            print(f"Unknown topic '{topic}'", file=sys.stderr)
            return 1
        print(f"Type: {types[topic][0]}")
        print(f"Publisher count: {session.node.count_publishers(topic)}")
        print(f"Subscription count: {session.node.count_subscribers(topic)}")
    finally:
        session.close()
    return 0


def echo(
    topic: str,
    *,
    once: bool,
    field: str | None,
    csv: bool,
    timeout_s: float | None,
    reliability: str | None,
    count: int | None = None,
) -> int:
    """``topic echo TOPIC``: messages as YAML separated by ``---``, or one field / CSV row per line.

    Returns 1 when ``timeout_s`` passes with nothing received, 2 for a bad --field.
    """
    from sap_leg.tools.ros.msg_yaml import field_value, flat_values, one_line, to_yaml

    session = _Session()
    try:
        msgtype = session.wait_for_publisher(topic, timeout_s if timeout_s is not None else 3600.0, "sapleg topic echo")
        if session.stopped:
            return 0
        if msgtype is None:
            print(f"sapleg topic echo: no publisher on {topic} within {timeout_s:g} s", file=sys.stderr)
            return 1
        received: dict[str, Any] = {"n": 0, "error": None}
        limit = 1 if once else count

        def on_message(msg: Any) -> None:
            if received["error"] is not None or (limit is not None and received["n"] >= limit):
                return
            try:
                value = field_value(msg, field) if field else msg
            except ValueError as exc:
                received["error"] = str(exc)
                return
            if csv:
                print(",".join(flat_values(value)), flush=True)
            elif field:
                print(one_line(value), flush=True)
            else:
                print(to_yaml(msg) + "\n---", flush=True)
            received["n"] += 1

        session.node.create_subscription(
            message_class(msgtype), topic, on_message, matched_qos(session.node, topic, 10, reliability)
        )
        start = time.monotonic()
        while session.running():
            session.spin_for(0.05)
            if received["error"] is not None:
                print(f"sapleg topic echo: error: {received['error']}", file=sys.stderr)
                return 2
            if limit is not None and received["n"] >= limit:
                return 0
            if timeout_s is not None and received["n"] == 0 and time.monotonic() - start > timeout_s:
                print(f"sapleg topic echo: no message on {topic} within {timeout_s:g} s", file=sys.stderr)
                return 1
    finally:
        session.close()
    return 0


def hz(topic: str, *, window: int, duration_s: float | None, timeout_s: float = 10.0) -> int:
    """``topic hz TOPIC``: receive rate over the last ``window`` messages, printed every second.

    The times are the middleware's receive times (``received_timestamp``), taken as the recorder takes
    them: every HZ_DRAIN_PERIOD_S, what the raw subscription holds, with no executor and no callback per
    message. So the figure is the rate at which the topic arrived here, not the rate at which this
    process got round to it (a callback's clock counted the command's own lateness under load)."""
    session = _Session()
    try:
        msgtype = session.wait_for_publisher(topic, timeout_s, "sapleg topic hz")
        if session.stopped:
            return 0
        if msgtype is None:
            print(f"sapleg topic hz: no publisher on {topic} within {timeout_s:g} s", file=sys.stderr)
            return 1
        session.executor.remove_node(session.node)  # the subscription is drained below, never spun
        times: deque[int] = deque(maxlen=window + 1)
        subscription = session.node.create_subscription(
            message_class(msgtype), topic, lambda _raw: None, matched_qos(session.node, topic, HZ_DEPTH), raw=True
        )
        handle, msg_class = subscription.handle, subscription.msg_type
        start = time.monotonic()
        next_print = start + 1.0
        while session.running():
            while (taken := handle.take_message(msg_class, True)) is not None:
                times.append(taken[1]["received_timestamp"])
            if time.monotonic() < next_print:
                time.sleep(min(HZ_DRAIN_PERIOD_S, max(0.0, next_print - time.monotonic())))
                continue
            next_print += 1.0
            if len(times) >= 2:
                periods = np.diff(np.array(times, dtype=np.int64)) * 1e-9
                print(f"average rate: {1.0 / periods.mean():.3f}")
                print(
                    f"\tmin: {periods.min():.3f}s max: {periods.max():.3f}s std dev: {periods.std():.5f}s "
                    f"window: {len(periods)}",
                    flush=True,
                )
            else:
                print("no new messages", flush=True)
            if duration_s is not None and time.monotonic() - start >= duration_s:
                break
    finally:
        session.close()
    return 0
