"""``sapleg foxglove``: the live graph (or a bag as it plays) on the Foxglove WebSocket protocol, served
by the foxglove-sdk package (its server speaks the subprotocol foxglove.sdk.v1), for Foxglove or
Lichtblick.

Live: every topic of the graph (or under ``--namespace``, with its /clock and /diagnostics) is
advertised as a channel with its ros2msg schema (the concatenated .msg definitions, our own types
included; sap_leg.tools.bag.schemas) and CDR encoding. A topic is subscribed in ROS (raw) only while some
client subscribes to its channel, as foxglove_bridge does (topics_to_take): a bridge that took every topic
of the realtime leg at once was sent all its 6.7 messages a tick (bench floor's count), and the graph's nodes
waited for a CPU 0.39-0.51 s/s together beside it against 0.21-0.32 with this (three alternating pairs, a
client on joint_states, /tf and /robot_description for 10 s); the reader's discovery cost that client
0.04-0.06 s of joint_states (9944-9965 frames in 10 s against 9991-10002). Messages are forwarded as the
CDR bytes received, with their receive time as log time. Nothing is decoded but /clock, whose time is the
server time (Capability.Time; without /clock, realtime graphs: the wall clock). Bag: the recorded bytes at
their recorded receive times scaled by ``--rate``, from the first client's subscription on (once, or again
and again with ``--loop``), with the bag's time as server time; the server stays up until Ctrl-C.
"""

from __future__ import annotations

import signal
import sys
import threading
import time
from collections.abc import Set
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

__all__ = ["FoxgloveError", "serve_bag", "serve_live", "topics_to_take"]

BACKLOG_MESSAGES = 16384
"""Messages the server holds for a client that falls behind before it drops the oldest (the SDK's default,
1024, is half a second of a leg's joint_states and /tf: a client on a machine in a slow phase lost 12% of
joint_states, and once every /tf, in 5 s). 16384 is ~8 s of the two, ~16 MB at the most a client."""
DISCOVERY_PERIOD_S = 0.5
"""How often the graph is looked at for new topics (s)."""
DRAIN_PERIOD_S = 0.01
"""How often the subscriptions are emptied into the channels (s): ~10 messages of a 1 kHz topic."""
TIME_PERIOD_S = 0.05
"""How often the server time is sent to the clients (s)."""
READER_DEPTH = 1000
"""History depth of the bridge's readers (messages): 1 s of a 1 kHz topic."""
SUBSCRIBED_ALWAYS = ("/clock",)
"""Topics taken whether or not a client wants them: /clock is the server time. So is every topic whose
publishers are all transient-local (its last message is held for a client that subscribes later)."""


class FoxgloveError(Exception):
    """Bad input or a server that cannot start (one line)."""


@dataclass
class _Wanted:
    """Channels the clients subscribe to (topic -> number of subscriptions), set by the server's thread."""

    counts: dict[str, int] = field(default_factory=dict)
    lock: threading.Lock = field(default_factory=threading.Lock)
    first: threading.Event = field(default_factory=threading.Event)

    def on_subscribe(self, _client: Any, channel: Any) -> None:
        with self.lock:
            self.counts[channel.topic] = self.counts.get(channel.topic, 0) + 1
        self.first.set()

    def on_unsubscribe(self, _client: Any, channel: Any) -> None:
        with self.lock:
            self.counts[channel.topic] = max(0, self.counts.get(channel.topic, 0) - 1)

    def topics(self) -> set[str]:
        with self.lock:
            return {t for t, n in self.counts.items() if n > 0}


def topics_to_take(wanted: Set[str], latched: Set[str], advertised: Set[str]) -> set[str]:
    """The topics the bridge subscribes to in ROS: those some client wants, the latched ones (their last
    message held for a later client) and SUBSCRIBED_ALWAYS, of the advertised ones."""
    return (set(wanted) | set(latched) | set(SUBSCRIBED_ALWAYS)) & set(advertised)


def _latched(node: Any, topic: str) -> bool:
    """Does every publisher of ``topic`` keep its messages for late readers (transient-local)? (Discovery
    does not tell a writer's depth: the last message is what a client that subscribes late is sent.)"""
    from rclpy.qos import DurabilityPolicy

    infos = node.get_publishers_info_by_topic(topic)
    return bool(infos) and all(i.qos_profile.durability == DurabilityPolicy.TRANSIENT_LOCAL for i in infos)


def _schema(msgtype: str, store: Any, recorded: str = "") -> Any:
    """The foxglove Schema (ros2msg) of ``msgtype``: the recorded definition, else the typestore's."""
    import foxglove

    text = recorded or store.generate_msgdef(msgtype, ros_version=2)[0]
    return foxglove.Schema(name=msgtype, encoding="ros2msg", data=text.encode("utf-8"))


def _start(host: str, port: int, listener: Any, name: str) -> Any:
    import foxglove
    from foxglove.websocket import Capability

    try:
        return foxglove.start_server(
            name=name,
            host=host,
            port=port,
            capabilities=[Capability.Time],
            server_listener=listener,
            message_backlog_size=BACKLOG_MESSAGES,
        )
    except Exception as exc:  # the SDK raises a RuntimeError naming the OS error (address in use, ...)
        raise FoxgloveError(
            f"cannot serve on {host}:{port}: {str(exc).splitlines()[0] if str(exc) else type(exc).__name__}"
        ) from None


def _stop_on_signals() -> dict[str, bool]:
    stop = {"flag": False}

    def on_signal(_signum: int, _frame: Any) -> None:
        stop["flag"] = True

    signal.signal(signal.SIGINT, on_signal)
    signal.signal(signal.SIGTERM, on_signal)
    return stop


def _in_namespace(topic: str, namespace: str | None) -> bool:
    if namespace is None:
        return True
    ns = namespace.rstrip("/")
    from sap_leg.core.wiring import LEG_NAMESPACE, ROBOT_NAMESPACE, viewer_topics

    # the single leg's and the quadruped's graphs keep /clock, /tf, /robot_description, /diagnostics global
    return topic.startswith(ns + "/") or (ns in (LEG_NAMESPACE, ROBOT_NAMESPACE) and topic in viewer_topics())


def serve_live(host: str, port: int, namespace: str | None, out: Any = sys.stdout) -> int:
    """Serve the live graph until SIGINT/SIGTERM; returns the exit status."""
    import foxglove
    import rclpy
    from rclpy.signals import SignalHandlerOptions

    from sap_leg.tools.bag.schemas import typestore
    from sap_leg.tools.ros.topic import matched_qos, message_class

    store = typestore()
    wanted = _Wanted()
    server = _start(host, port, wanted, "sap_leg live graph")
    stop = _stop_on_signals()
    rclpy.init(signal_handler_options=SignalHandlerOptions.NO)
    node = rclpy.create_node(f"sapleg_foxglove_{__import__('os').getpid()}", start_parameter_services=False)
    channels: dict[str, Any] = {}
    types: dict[str, str] = {}
    subscriptions: dict[str, Any] = {}
    skipped: set[str] = set()
    latched: dict[str, tuple[bytes, int] | None] = {}
    """Topics whose publishers are all transient-local (/robot_description; every data topic of a lockstep
    graph) -> their last message, sent to each client that subscribes later, as a late ROS reader gets it."""
    was_live: set[str] = set()
    forwarded = 0
    print(
        f"[foxglove] serving ws://{host}:{server.port} (foxglove.sdk.v1); open it in Foxglove or Lichtblick: "
        f"Open connection -> Foxglove WebSocket; layout: config/foxglove/sap_leg.json (the quadruped, "
        "--namespace /sap: sap_quadruped.json)",
        file=out,
        flush=True,
    )
    next_discovery = next_time = time.monotonic()
    try:
        while not stop["flag"]:
            now = time.monotonic()
            if now >= next_discovery:
                next_discovery = now + DISCOVERY_PERIOD_S
                for topic, names in node.get_topic_names_and_types():
                    if topic in channels or topic in skipped or not _in_namespace(topic, namespace):
                        continue
                    msgtype = names[0]
                    if msgtype not in store.fielddefs:
                        skipped.add(topic)
                        print(
                            f"[foxglove] skipping {topic}: type {msgtype} unknown to the schema", file=out, flush=True
                        )
                        continue
                    channels[topic] = foxglove.Channel(topic, message_encoding="cdr", schema=_schema(msgtype, store))
                    types[topic] = msgtype
                    print(f"[foxglove] advertised {topic} [{msgtype}]", file=out, flush=True)
                    if _latched(node, topic):
                        latched[topic] = None
            clock_ns = None
            live = wanted.topics()
            for topic in live - was_live:  # a client subscribed since: the latched message it would have had
                held = latched.get(topic)
                if held is not None:
                    channels[topic].log(held[0], log_time=held[1])
                    forwarded += 1
            was_live = live
            taken_topics = topics_to_take(live, latched.keys(), channels.keys())
            for topic in sorted(taken_topics - subscriptions.keys()):
                subscriptions[topic] = node.create_subscription(
                    message_class(types[topic]), topic, _ignore, matched_qos(node, topic, READER_DEPTH), raw=True
                )
            for topic in sorted(subscriptions.keys() - taken_topics):  # no client wants it any more
                node.destroy_subscription(subscriptions.pop(topic))
            for topic, sub in subscriptions.items():
                channel, handle, msg_type, forward = channels[topic], sub.handle, sub.msg_type, topic in live
                while (taken := handle.take_message(msg_type, True)) is not None:
                    data, info = taken
                    if topic in latched:
                        latched[topic] = (data, info["received_timestamp"])
                    if forward:
                        channel.log(data, log_time=info["received_timestamp"])
                        forwarded += 1
                    if topic == "/clock" and len(data) >= 12:
                        clock_ns = int.from_bytes(data[4:8], "little", signed=True) * 1_000_000_000 + int.from_bytes(
                            data[8:12], "little"
                        )
            if clock_ns is not None:
                server.broadcast_time(clock_ns)
            elif "/clock" not in channels and now >= next_time:
                server.broadcast_time(time.time_ns())
                next_time = now + TIME_PERIOD_S
            time.sleep(DRAIN_PERIOD_S)
    finally:
        server.stop()
        node.destroy_node()
        rclpy.try_shutdown()
    print(f"[foxglove] stopped: {len(channels)} channels, {forwarded} messages forwarded", file=out, flush=True)
    return 0


def serve_bag(bag: Path, host: str, port: int, rate: float, loop: bool, out: Any = sys.stdout) -> int:
    """Serve ``bag`` as it plays (from the first client's subscription on; with ``loop`` again and
    again), until SIGINT/SIGTERM; returns the exit status."""
    import foxglove

    from sap_leg.tools.bag.trace import open_bag
    from sap_leg.tools.bag.schemas import typestore

    store = typestore()
    reader = open_bag(bag, FoxgloveError)
    try:
        channels: dict[int, Any] = {}
        for connection in reader.connections:
            recorded = connection.msgdef.data if connection.msgdef.format.name.lower() == "msg" else ""
            if not recorded and connection.msgtype not in store.fielddefs:
                print(
                    f"[foxglove] skipping {connection.topic}: no definition of {connection.msgtype}",
                    file=out,
                    flush=True,
                )
                continue
            channels[connection.id] = foxglove.Channel(
                connection.topic, message_encoding="cdr", schema=_schema(connection.msgtype, store, recorded)
            )
        if not channels:
            raise FoxgloveError(f"{bag}: no topic with a message definition to serve")
        wanted = _Wanted()
        server = _start(host, port, wanted, f"sap_leg bag {bag.name}")
        stop = _stop_on_signals()
        print(
            f"[foxglove] serving {bag} on ws://{host}:{server.port} (foxglove.sdk.v1); it plays once a client "
            "subscribes",
            file=out,
            flush=True,
        )
        sent = 0
        try:
            while not stop["flag"] and not wanted.first.wait(0.1):
                pass
            connections = [c for c in reader.connections if c.id in channels]
            while not stop["flag"]:
                origin_wall, origin_ns, next_time = time.monotonic(), reader.start_time, 0.0
                for connection, log_ns, raw in reader.messages(connections=connections):
                    while (
                        not stop["flag"]
                        and (wait := origin_wall + (log_ns - origin_ns) / 1e9 / rate - time.monotonic()) > 0
                    ):
                        time.sleep(min(wait, 0.05))
                    if stop["flag"]:
                        break
                    channels[connection.id].log(raw, log_time=log_ns)
                    sent += 1
                    if time.monotonic() >= next_time:
                        server.broadcast_time(log_ns)
                        next_time = time.monotonic() + TIME_PERIOD_S
                if not loop:
                    break
            if not stop["flag"]:
                print(
                    f"[foxglove] the bag played to its end ({sent} messages); serving on until Ctrl-C",
                    file=out,
                    flush=True,
                )
            while not stop["flag"]:  # the clients keep what they received, and their connection
                time.sleep(0.1)
        finally:
            server.stop()
        print(f"[foxglove] stopped: {len(channels)} channels, {sent} messages served", file=out, flush=True)
        return 0
    finally:
        reader.close()


def _ignore(_: Any) -> None:
    """The callback of a subscription no executor runs (the bridge takes its messages itself)."""
