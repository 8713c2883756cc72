"""The composed graph recording itself: ``sapleg-graph-recorded --record DIR ... --params-dir P``
(scripts/launch_graph.sh ``--composed --record DIR``), as rosbag2 ships its recorder as a composable node
so that a high-rate graph records intra-process.

Every message a node of the process sends through its senders (sap_leg.nodes.base.LegNode.sender: the
whole data path, /clock and /tf included) is copied into the bag as it goes out, with the send time as its
log time: no delivery over DDS, no second process taking each message (the separate recorder's deliveries
were most of a composed graph's cost). What the nodes publish through rclpy (/diagnostics,
/robot_description, /parameter_events) and what other processes publish on the recorded topics but the
graph's own ones (a user's ``sapleg param set``'s events, say) come through DDS subscriptions of this
process. A thread of its own writes all of it every :data:`WRITE_PERIOD_S` (the data thread only appends
what it sends to a list), the storage file flushed every FLUSH_PERIOD_S: nothing the graph sends is lost. (A
foreign publisher on one of the graph's own data topics is not recorded here: the intruder tests use the
one-process-per-node layout and its separate recorder.)

The bag is the separate recorder's: rosbag2 MCAP, metadata.yaml with the custom data and each topic's
offered QoS, the same per-topic counts printed at the end.
"""

from __future__ import annotations

import argparse
import bisect
import re
import sys
import threading
import time
from collections import deque
from pathlib import Path
from typing import Any

from sap_leg.tools.bag.record import ORDER_MARGIN_S, SplitWriter, bag_qos

__all__ = ["InProcessRecorder", "WRITE_PERIOD_S", "main"]

WRITE_PERIOD_S = 0.01
"""How often the recorder's thread writes what the nodes sent and what its subscriptions hold (s)."""
DISCOVER_EVERY_TICKS = 100
"""How often it looks for topics to subscribe to (ticks)."""


class InProcessRecorder:
    """A bag written by the graph's own process: the nodes' sends tapped, the rest subscribed.

    Args:
        output: the rosbag2 directory to create.
        node: an rclpy node of this process for the subscriptions.
        include_regex: the topics to record (launch_graph.sh's).
        custom_data: metadata.yaml's custom_data.
    """

    def __init__(self, output: Path, node: Any, include_regex: str, custom_data: dict[str, str]) -> None:
        from rosbags.rosbag2 import StoragePlugin

        from sap_leg.tools.bag.schemas import typestore

        self.node = node
        self.store = typestore()
        self.include = re.compile(include_regex)
        self.writer = SplitWriter(output, StoragePlugin.MCAP, None, custom_data)
        self.output = output
        self.tapped: set[str] = set()
        self.subscribed: dict[str, Any] = {}
        self.held: list[tuple[int, str, bytes]] = []
        self.sent: deque[tuple[int, str, bytes]] = deque()
        """What the nodes sent since the writer last took it (appended by the data thread, taken by the
        writer's: a deque's append and popleft are atomic, no lock between them)."""
        self.counts: dict[str, int] = {}
        self._lock = threading.Lock()
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        for topic, msgtype, qos in _PUBLISHED_BY_RCLPY:
            if self.include.search(node.resolve_topic_name(topic)):
                self._subscribe(node.resolve_topic_name(topic), msgtype, qos())

    # --- what goes in -------------------------------------------------------------------------------
    def attach(self, nodes: list[Any]) -> None:
        """Tap every publisher of ``nodes`` that sends through its senders and is recorded."""
        for graph_node in nodes:
            for publisher in graph_node.publishers:
                topic = publisher.topic_name
                if not self.include.search(topic) or topic in self.tapped:
                    continue
                msgtype = _type_name(publisher.msg_type)
                if topic not in self.subscribed:
                    self.writer.add_topic(topic, msgtype, self.store, (bag_qos(publisher.qos_profile),))
                    self.counts[topic] = 0
                    self.tapped.add(topic)
            graph_node.tap = self.tap
        self.discover()

    def _subscribe(self, topic: str, msgtype: str, qos: Any, offered: tuple[Any, ...] = ()) -> None:
        from sap_leg.tools.ros.topic import message_class

        self.writer.add_topic(topic, msgtype, self.store, offered or (bag_qos(qos),))
        self.counts[topic] = 0
        self.subscribed[topic] = self.node.create_subscription(message_class(msgtype), topic, _ignore, qos, raw=True)

    def tap(self, topic: str, data: bytes) -> None:
        """A message a node sent (``topic``: its full name), at the send time (the data thread: one append)."""
        if topic in self.tapped:
            self.sent.append((time.time_ns(), topic, data))

    def discover(self) -> None:
        """Subscribe (raw) to every recorded topic the graph lists that is not tapped."""
        from sap_leg.tools.ros.topic import matched_qos

        for topic, types in self.node.get_topic_names_and_types():
            if topic in self.tapped or topic in self.subscribed or not self.include.search(topic):
                continue
            publishers = self.node.get_publishers_info_by_topic(topic)
            if not publishers or types[0] not in self.store.fielddefs:
                continue
            offered = tuple(bag_qos(info.qos_profile) for info in publishers)
            self._subscribe(topic, types[0], matched_qos(self.node, topic, 1000), offered)

    # --- writing --------------------------------------------------------------------------------------
    def after_tick(self, tick: int) -> None:
        """The composed graph's hook after each tick: look for topics every DISCOVER_EVERY_TICKS (the writing
        is the writer thread's: a storage file's flush takes milliseconds, which the data thread has not)."""
        if tick % DISCOVER_EVERY_TICKS == 0:
            self.discover()
        if self._thread is None:
            self._thread = threading.Thread(target=self._write_every, name="recorder", daemon=True)
            self._thread.start()

    def _write_every(self) -> None:
        while not self._stop.wait(WRITE_PERIOD_S):
            self.write(time.time_ns() - int(ORDER_MARGIN_S * 1e9))

    def write(self, cutoff_ns: int | None) -> None:
        """Take the subscriptions, write what was sent or received up to ``cutoff_ns`` (all: None), in order."""
        with self._lock:
            self._write(cutoff_ns)

    def _write(self, cutoff_ns: int | None) -> None:
        sent = self.sent
        for _ in range(len(sent)):
            self.held.append(sent.popleft())
        for topic, subscription in self.subscribed.items():
            handle, msg_type = subscription.handle, subscription.msg_type
            while (taken := handle.take_message(msg_type, True)) is not None:
                self.held.append((taken[1]["received_timestamp"], topic, taken[0]))
        self.held.sort(key=_time)
        n = len(self.held) if cutoff_ns is None else bisect.bisect_right(self.held, cutoff_ns, key=_time)
        for log_ns, topic, data in self.held[:n]:
            self.writer.write(topic, log_ns, data)
            self.counts[topic] += 1
        del self.held[:n]
        if time.monotonic() - self.writer.flushed >= self.writer.flush_period_s:
            self.writer.flush()

    def close(self) -> None:
        """Write everything held and close the bag (metadata.yaml); print the counts as the recorder does."""
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout=5.0)
        self.write(None)
        self.writer.close()
        total = sum(self.counts.values())
        print(f"[record] closed {self.output}: {total} messages on {len(self.counts)} topics", flush=True)
        for topic in sorted(self.counts):
            print(f"[record]   {topic}: {self.counts[topic]}", flush=True)


def _parameter_events_qos() -> Any:
    from rclpy.qos import qos_profile_parameter_events

    return qos_profile_parameter_events


def _diagnostics_qos() -> Any:
    from rclpy.qos import QoSProfile

    return QoSProfile(depth=100)


def _latched_qos() -> Any:
    from sap_leg.nodes.topics import latched_qos

    return latched_qos()


_PUBLISHED_BY_RCLPY = (
    ("/parameter_events", "rcl_interfaces/msg/ParameterEvent", _parameter_events_qos),
    ("/diagnostics", "diagnostic_msgs/msg/DiagnosticArray", _diagnostics_qos),
    ("/robot_description", "std_msgs/msg/String", _latched_qos),
)
"""What the nodes publish through rclpy, not their senders (their parameters' events from their start on,
their diagnostics, the latched URDF): subscribed before the nodes are built, so that none is missed."""


def _time(item: tuple[int, str, bytes]) -> int:
    return item[0]


def _type_name(msg_class: Any) -> str:
    """``pkg/msg/Name`` of a generated message class."""
    return f"{msg_class.__module__.split('.')[0]}/msg/{msg_class.__name__}"


def _ignore(_: Any) -> None:
    """The callback of a subscription no executor runs (the recorder takes its messages itself)."""


def main(argv: list[str] | None = None) -> int:
    """Console entry point ``sapleg-graph-recorded``: ``sapleg-graph`` (sap_leg.nodes.composed) whose process
    records the graph into ``--record DIR``; the other arguments are sapleg-graph's."""
    from sap_leg.nodes import composed

    args = list(sys.argv if argv is None else argv)
    parser = argparse.ArgumentParser(prog="sapleg-graph-recorded", add_help=False)
    parser.add_argument("--record", required=True, type=Path)
    parser.add_argument("--regex", required=True)
    parser.add_argument("--custom", action="append", default=[], metavar="KEY=VALUE")
    own, rest = parser.parse_known_args(args[1:])
    if own.record.exists():
        print(f"sapleg-graph-recorded: error: {own.record} exists already", file=sys.stderr)
        return 2
    custom = dict(item.split("=", 1) for item in own.custom if "=" in item)

    def recording() -> Any:
        import rclpy

        node = rclpy.create_node(f"sapleg_recorder_{__import__('os').getpid()}", start_parameter_services=False)
        recorder = InProcessRecorder(own.record, node, own.regex, custom)
        print(f"[record] recording into {own.record} (mcap) from this process", flush=True)

        def attach(nodes: list[Any]) -> tuple[Any, Any]:
            recorder.attach(nodes)

            def close() -> None:
                recorder.close()
                node.destroy_node()

            return recorder.after_tick, close

        return attach

    return composed.main([args[0], *rest], recording=recording)
