"""``sapleg bag record``: record topics of a live ROS 2 graph into a rosbag2 directory (MCAP by default,
split into several storage files with ``-d``).

``--duration S`` writes what was received in the S seconds from the moment every topic found is being
recorded (each subscription matched its publishers: discovery's time is not counted; MATCH_WAIT_S at the
most), so each topic's data spans S seconds; on any stop, what the middleware received before it is still
written and what it received after is not.

Messages are taken as serialized bytes (raw subscriptions, drained every DRAIN_PERIOD_S without an
executor) and written straight into a rosbags Writer with the middleware's receive time as log time;
each topic is subscribed with the reliability and durability its publishers offer, and topics that
appear while recording are picked up. SIGINT or SIGTERM closes the bag (metadata.yaml written) and
prints per-topic counts. Data reach the files every FLUSH_PERIOD_S, so a recorder killed outright
leaves all but its last fraction of a second readable (sap_leg.tools.bag.repair, ``sapleg bag reindex``).
"""

from __future__ import annotations

import bisect
import re
import signal
import struct
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

__all__ = ["RecordOptions", "SplitWriter", "bag_qos", "record", "stamp_gaps"]

DISCOVERY_PERIOD_S = 0.05
"""How often the recorder looks for new topics (s)."""
DRAIN_PERIOD_S = 0.01
"""How often the recorder takes what its subscriptions hold (s): ~10 messages of a 1 kHz topic, far
below the readers' depth."""
READER_DEPTH = 5000
"""History depth of the recorder's readers (messages), that of the graph's writers (config/graph.yaml
qos_depth): 5 s of a 1 kHz topic, so that the burst of a writer catching up after a stall (Fast DDS stalls
a process's sends 2 s after a kill -9 of a reader, see config/fastdds.xml) is kept and repaired."""
ORDER_MARGIN_S = 0.002
"""A message received less than this before a drain (s) is written at the next one, so that the bag's
log times never go back (a message is takeable a few microseconds after its receive time)."""
DRAIN_QUIET_S = 0.2
"""On stop, keep writing until no message has arrived for this long (s)... (the default of --stop-quiet: a
recorder stopped while its publishers run; launch_graph.sh stops its recorder once they are gone, when what
they sent has arrived and one drain period is enough)"""
DRAIN_MAX_S = 3.0
"""...or this long has passed (s)."""
MATCH_WAIT_S = 5.0
"""--duration: the longest wait (s) for every subscription to match before the S seconds start anyway."""
TOPICS_SETTLED_S = 1.0
"""--duration: no new topic found for this long (s, 20 discovery passes), and every one matched: the graph
the recorder sees is whole, its S seconds start."""
FLUSH_PERIOD_S = 0.5
"""Wall time (s) after which what was recorded is written to the storage file (MCAP chunk, sqlite3 commit)."""


@dataclass
class RecordOptions:
    """What to record: ``topics`` (exact names), or all (``all_topics``) filtered by regexes."""

    output: Path
    topics: list[str] = field(default_factory=list)
    all_topics: bool = False
    include_regex: str | None = None
    exclude_regex: str | None = None
    storage: str = "mcap"
    duration_s: float | None = None
    split_s: float | None = None
    custom_data: dict[str, str] = field(default_factory=dict)
    stop_quiet_s: float = DRAIN_QUIET_S  # on stop, write until nothing has arrived for this long (s)

    def wants(self, topic: str) -> bool:
        """Is ``topic`` selected?"""
        if self.exclude_regex and re.search(self.exclude_regex, topic):
            return False
        if self.topics and topic in self.topics:
            return True
        if self.include_regex:
            return re.search(self.include_regex, topic) is not None
        return self.all_topics


class SplitWriter:
    """A rosbag2 directory written as one or more storage files (``<name>_<i>.mcap``, a new one every
    ``split_s`` seconds of wall time): each part is a rosbags bag of its own until :meth:`close`
    moves the files in and writes one metadata.yaml that lists them all.

    While open, the directory holds the marker of sap_leg.tools.bag.repair (with the custom data), and
    every FLUSH_PERIOD_S the pending data is written out: rosbags 0.11.9's MCAP writer would otherwise
    keep up to 1 MiB (~1.5 s of the graph) in memory, its sqlite3 writer everything until close."""

    def __init__(
        self,
        output: Path,
        plugin: Any,
        split_s: float | None,
        custom_data: dict[str, str],
        flush_period_s: float = FLUSH_PERIOD_S,
    ) -> None:
        self.output = output
        self.flush_period_s = flush_period_s
        self.plugin = plugin
        self.split_s = split_s
        self.custom_data = custom_data
        output.mkdir(parents=True)
        from sap_leg.tools.bag.repair import MARKER

        self.marker = output / MARKER
        import yaml

        self.marker.write_text(
            yaml.safe_dump(
                {"storage": getattr(plugin, "name", str(plugin)).lower(), "custom_data": custom_data}, sort_keys=False
            ),
            encoding="utf-8",
        )
        self.parts_dir = output / ".parts"
        self.parts: list[Path] = []
        self.topics: list[tuple[str, str, Any, tuple[Any, ...]]] = []
        self.connections: dict[str, Any] = {}
        self._open()

    def _open(self) -> None:
        from rosbags.rosbag2 import Writer

        path = self.parts_dir / f"{self.output.name}_{len(self.parts)}"
        self.parts.append(path)
        self.writer = Writer(path, version=9, storage_plugin=self.plugin)
        self.writer.open()
        for key, value in self.custom_data.items():
            self.writer.set_custom_data(key, value)
        for topic, msgtype, store, qos in self.topics:
            self.connections[topic] = self.writer.add_connection(
                topic, msgtype, typestore=store, offered_qos_profiles=qos
            )
        self.part_started = time.monotonic()
        self.flushed = time.monotonic()

    def flush(self) -> None:
        """Write what is pending to the storage file (rosbags 0.11.9 storage internals)."""
        storage: Any = self.writer.storage  # MCAP or sqlite3 writer; their internals are not in rosbags' types
        if hasattr(storage, "close_chunk"):  # MCAP: a complete chunk (schemas and channels in the first)
            if storage.chunk.bio.tell():
                storage.close_chunk()
            storage.bio.flush()
        elif hasattr(storage, "conn"):  # sqlite3
            storage.conn.commit()
        self.flushed = time.monotonic()

    def add_topic(self, topic: str, msgtype: str, store: Any, offered_qos: tuple[Any, ...] = ()) -> None:
        """Start recording ``topic`` (in this part and the following ones); ``offered_qos``: its
        publishers' QoS (rosbags Qos), stored as metadata offered_qos_profiles (what bag play offers)."""
        self.topics.append((topic, msgtype, store, offered_qos))
        self.connections[topic] = self.writer.add_connection(
            topic, msgtype, typestore=store, offered_qos_profiles=offered_qos
        )

    def write(self, topic: str, timestamp_ns: int, data: bytes) -> None:
        """Write one serialized message, opening the next part when the split time has passed."""
        if self.split_s is not None and time.monotonic() - self.part_started >= self.split_s:
            self.writer.close()
            self._open()
        self.writer.write(self.connections[topic], timestamp_ns, data)
        if time.monotonic() - self.flushed >= self.flush_period_s:
            self.flush()

    def close(self) -> None:
        """Close the last part and assemble the parts into one rosbag2 directory."""
        import shutil

        import yaml

        self.writer.close()
        infos = []
        for part in self.parts:
            info = yaml.safe_load((part / "metadata.yaml").read_text(encoding="utf-8"))["rosbag2_bagfile_information"]
            for name in info["relative_file_paths"]:
                (part / name).rename(self.output / name)
            infos.append(info)
        shutil.rmtree(self.parts_dir)
        combined = dict(infos[0])
        starts = [i["starting_time"]["nanoseconds_since_epoch"] for i in infos if i["message_count"]]
        ends = [
            i["starting_time"]["nanoseconds_since_epoch"] + i["duration"]["nanoseconds"]
            for i in infos
            if i["message_count"]
        ]
        start = min(starts) if starts else infos[0]["starting_time"]["nanoseconds_since_epoch"]
        combined["starting_time"] = {"nanoseconds_since_epoch": start}
        combined["duration"] = {"nanoseconds": (max(ends) - start) if ends else 0}
        combined["message_count"] = sum(i["message_count"] for i in infos)
        combined["relative_file_paths"] = [name for i in infos for name in i["relative_file_paths"]]
        combined["files"] = [f for i in infos for f in i["files"]]
        topics: dict[str, dict[str, Any]] = {}
        for info in infos:
            for entry in info["topics_with_message_count"]:
                name = entry["topic_metadata"]["name"]
                if name in topics:
                    topics[name]["message_count"] += entry["message_count"]
                else:
                    topics[name] = dict(entry)
        combined["topics_with_message_count"] = list(topics.values())
        text = yaml.safe_dump({"rosbag2_bagfile_information": combined}, sort_keys=False)
        (self.output / "metadata.yaml").write_text(text, encoding="utf-8")
        self.marker.unlink()


def record(options: RecordOptions) -> int:
    """Record until SIGINT/SIGTERM or ``duration_s``; returns the exit status.

    No executor and no callback per message: every DRAIN_PERIOD_S the recorder takes what each
    subscription holds (raw, with its message info) and writes it with the middleware's receive time
    (``received_timestamp``) as the bag's log time, in log-time order (a message received within
    ORDER_MARGIN_S of a drain waits for the next one, so a later drain never writes an earlier time)."""
    import rclpy
    from rclpy.signals import SignalHandlerOptions
    from rosbags.rosbag2 import StoragePlugin

    from sap_leg.tools.bag.schemas import typestore
    from sap_leg.tools.ros.topic import matched_qos, message_class

    store = typestore()
    if options.output.exists():
        print(f"sapleg bag record: error: {options.output} exists already; choose a new -o directory", file=sys.stderr)
        return 2
    plugin = StoragePlugin.MCAP if options.storage == "mcap" else StoragePlugin.SQLITE3
    writer = SplitWriter(options.output, plugin, options.split_s, options.custom_data)
    rclpy.init(signal_handler_options=SignalHandlerOptions.NO)
    node = rclpy.create_node(f"sapleg_recorder_{__import__('os').getpid()}", start_parameter_services=False)
    subscriptions: dict[str, Any] = {}
    counts: dict[str, int] = {}
    stamps: dict[str, list[int]] = {}
    stamped: dict[str, bool] = {}
    skipped: set[str] = set()
    held: list[tuple[int, str, bytes]] = []
    stop = {"flag": False}
    first: dict[str, int | None] = {"ns": None}
    """--duration: when its S seconds start (every subscription matched); otherwise the first message's receive
    time (ns)."""

    stop_ns: dict[str, int | None] = {"at": None}

    def on_signal(signum: int, _frame: Any) -> None:
        stop["flag"] = True
        stop_ns["at"] = time.time_ns()  # what was received before the signal is written, nothing after

    signal.signal(signal.SIGINT, on_signal)
    signal.signal(signal.SIGTERM, on_signal)

    def subscribe_new() -> None:
        for topic, types in node.get_topic_names_and_types():
            if topic in subscriptions or topic in skipped or not options.wants(topic):
                continue
            msgtype = types[0]
            if msgtype not in store.fielddefs:
                skipped.add(topic)
                print(f"[record] skipping {topic}: type {msgtype} unknown to the typestore", flush=True)
                continue
            publishers = node.get_publishers_info_by_topic(topic)
            if not publishers:
                continue
            writer.add_topic(topic, msgtype, store, tuple(bag_qos(info.qos_profile) for info in publishers))
            counts[topic], stamps[topic] = 0, []
            stamped[topic] = _starts_with_stamp(store, msgtype)
            subscriptions[topic] = node.create_subscription(
                message_class(msgtype), topic, _ignore, matched_qos(node, topic, READER_DEPTH), raw=True
            )

    def drain(cutoff_ns: int | None) -> int:
        """Take everything pending; write what was received up to ``cutoff_ns`` (all: None), in order."""
        for topic, sub in subscriptions.items():
            handle, msg_type = sub.handle, sub.msg_type
            while (taken := handle.take_message(msg_type, True)) is not None:
                held.append((taken[1]["received_timestamp"], topic, taken[0]))
        held.sort(key=lambda item: item[0])
        if span_ns is not None:  # --duration: what came before its S seconds began is not in them
            start = first["ns"]
            early = len(held) if start is None else bisect.bisect_left(held, start, key=lambda item: item[0])
            if start is None:
                return 0  # held until the S seconds begin (then sorted out against their start)
            del held[:early]
        n = len(held) if cutoff_ns is None else bisect.bisect_right(held, cutoff_ns, key=lambda item: item[0])
        if n and first["ns"] is None:
            first["ns"] = held[0][0]
        for received_ns, topic, data in held[:n]:
            writer.write(topic, received_ns, data)
            counts[topic] += 1
            if stamped[topic] and len(data) >= 12:
                sec, nanosec = struct.unpack_from("<iI" if data[1] == 1 else ">iI", data, 4)
                stamps[topic].append(sec * 1_000_000_000 + nanosec)
        del held[:n]
        return n

    margin_ns = int(ORDER_MARGIN_S * 1e9)
    span_ns = None if options.duration_s is None else int(round(options.duration_s * 1e9))

    def end_ns() -> int | None:
        """--duration: the receive time after which nothing is written (first message + S), or None."""
        return None if span_ns is None or first["ns"] is None else first["ns"] + span_ns

    started = time.monotonic()
    next_discovery = last_new = started
    print(f"[record] recording into {options.output} ({options.storage})", flush=True)
    try:
        while not stop["flag"]:
            now = time.monotonic()
            if now >= next_discovery:
                known = len(subscriptions)
                subscribe_new()
                next_discovery = now + DISCOVERY_PERIOD_S
                if len(subscriptions) > known:
                    last_new = now
            if span_ns is not None and first["ns"] is None and subscriptions:
                matched = [topic for topic, sub in subscriptions.items() if sub.get_publisher_count() > 0]
                settled = len(matched) == len(subscriptions) and now - last_new >= TOPICS_SETTLED_S
                if settled or now - started >= MATCH_WAIT_S:
                    first["ns"] = time.time_ns()
                    print(
                        f"[record] {len(matched)} of {len(subscriptions)} topics matched after {now - started:.2f} s:"
                        f" recording {options.duration_s:g} s from now",
                        flush=True,
                    )
            end = end_ns()
            cutoff = time.time_ns() - margin_ns
            drain(cutoff if end is None else min(cutoff, end))
            if time.monotonic() - writer.flushed >= writer.flush_period_s:
                writer.flush()
            end = end_ns()
            if end is not None and time.time_ns() - margin_ns >= end:
                break
            if span_ns is not None and first["ns"] is None and time.monotonic() - started >= span_ns / 1e9:
                break  # nothing received in S seconds
            time.sleep(DRAIN_PERIOD_S)
        # the stop: --duration's end, or the signal's time; what the middleware received before it is still
        # written (bounded), what it received after is not
        last_ns = end_ns() or stop_ns["at"] or time.time_ns()
        deadline = time.monotonic() + DRAIN_MAX_S
        quiet_since = time.monotonic()
        while time.monotonic() < deadline and time.monotonic() - quiet_since < options.stop_quiet_s:
            if drain(min(time.time_ns() - margin_ns, last_ns)):
                quiet_since = time.monotonic()
            time.sleep(DRAIN_PERIOD_S)
        drain(last_ns)
        after = len(held)
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
        writer.close()
    total = sum(counts.values())
    print(f"[record] closed {options.output}: {total} messages on {len(counts)} topics", flush=True)
    if after:
        print(f"[record] {after} messages received after the stop were not written", flush=True)
    for topic in sorted(counts):
        gaps = stamp_gaps(stamps.get(topic, []))
        note = f" ({gaps} missing by their stamps: lost, or never published)" if gaps else ""
        print(f"[record]   {topic}: {counts[topic]}{note}", flush=True)
    return 0


def bag_qos(profile: Any) -> Any:
    """A publisher's rclpy QoSProfile as the rosbags Qos of metadata.yaml's offered_qos_profiles."""
    from rosbags.interfaces import Qos, QosDurability, QosHistory, QosLiveliness, QosReliability, QosTime

    def time_of(duration: Any) -> QosTime:
        return QosTime(*divmod(int(duration.nanoseconds), 1_000_000_000))

    return Qos(
        history=QosHistory(int(profile.history)),
        depth=int(profile.depth),
        reliability=QosReliability(int(profile.reliability)),
        durability=QosDurability(int(profile.durability)),
        deadline=time_of(profile.deadline),
        lifespan=time_of(profile.lifespan),
        liveliness=QosLiveliness(int(profile.liveliness)),
        liveliness_lease_duration=time_of(profile.liveliness_lease_duration),
        avoid_ros_namespace_conventions=bool(profile.avoid_ros_namespace_conventions),
    )


def _ignore(_: Any) -> None:
    """The callback of a subscription no executor runs (the recorder takes its messages itself)."""


def _starts_with_stamp(store: Any, msgtype: str) -> bool:
    """Does the type begin with a std_msgs/Header or a builtin Time (its stamp at CDR bytes 4..12)?"""
    fields = store.fielddefs[msgtype][1]
    if not fields:
        return False
    name, (kind, sub) = fields[0][0], fields[0][1]
    return (kind.name == "NAME" and sub in ("std_msgs/msg/Header", "builtin_interfaces/msg/Time")) or name == "clock"


def stamp_gaps(stamps: list[int]) -> int:
    """Messages missing from a regular stream, judged by its stamps: the number of periods (the median
    spacing of distinct stamps) skipped in gaps longer than 1.5 periods. 0 for short streams and for
    irregular ones (under 80% of spacings within half a period of the median: several publishers or
    clocks, events), where stamps say nothing about loss."""
    import numpy as np

    unique = np.unique(np.asarray(stamps, dtype=np.int64))
    if unique.size < 10:
        return 0
    spacing = np.diff(unique)
    period = float(np.median(spacing))
    if period <= 0 or np.mean(np.abs(spacing - period) <= 0.5 * period) < 0.8:
        return 0
    long = spacing[spacing > 1.5 * period]
    return int(np.sum(np.round(long / period) - 1))
