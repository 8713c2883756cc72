"""``sapleg bag play``: play a rosbag2 recording (MCAP or sqlite3, ours or any other) back into ROS 2,
with ``ros2 bag play``'s options and their meanings.

Every message goes out as the bytes recorded (no decode, rclpy's raw publish), at its recorded receive
time (the bag's log time) scaled by ``--rate``, in recorded order, each topic with the QoS its recorded
publishers offered (metadata.yaml ``offered_qos_profiles``; ``--qos-profile-overrides-path`` replaces
it per topic). ``--clock HZ`` publishes /clock with the bag's time at HZ, unless the bag holds /clock:
then the recorded clock plays and none is made (never both). Pause, resume and step: the space bar and
``s`` on a terminal, or the player node's std_srvs/Trigger services ``~/pause``, ``~/resume``,
``~/toggle_paused``, ``~/play_next`` (``/sapleg_player/...``). Ctrl-C stops cleanly (exit 130).

Before its first message the player waits (bounded: ``--wait-for-matching-timeout``, default 2 s) until
each played topic's publisher has matched every subscription the graph lists on it, so that a listener
started first gets every message (rosbag2 publishes at once and loses the first ~70 ms to it here;
``--no-wait-for-matching`` does that). The graph it waits for is the one discovered DISCOVERY_S after the
player's node was created (or the bound, if shorter): a participant of the graph announces itself every
second (the profiles' leaseAnnouncement); this machine's discovery of a listener took 0-1.01 s (24 joins).
"""

from __future__ import annotations

import itertools
import re
import select
import signal
import sys
import threading
import time
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

__all__ = ["PlayError", "PlayOptions", "play", "qos_overrides", "remaps"]

PROGRESS_PERIOD_S = 0.5
"""How often the progress line is redrawn on a terminal (s); elsewhere one line every 4 periods."""
IDLE_SLICE_S = 0.05
"""Longest single sleep while waiting for a message's time or while paused (s): keys and services are
looked at this often."""
CLOCK_DEFAULT_HZ = 40.0
"""``--clock`` without a rate: ros2 bag play's default (Hz)."""
DEFAULT_DEPTH = 1000
"""History depth of each played topic (messages; more if a recorded publisher offered more): 1 s of a 1 kHz
topic, so that a reliable reader that falls behind for a moment loses nothing. DDS discovery reports no
depth for a remote writer (0), so the recorded offers rarely carry one."""
NODE_NAME = "sapleg_player"
DISCOVERY_S = 1.5
"""How long after the player's node was created its view of the graph counts as complete (s): a
participant already there makes itself known at its next announcement, every leaseAnnouncement (1 s in
config/fastdds*.xml; measured here: 0-1.01 s in 24 joins), and the endpoints' exchange follows. A
participant on Fast DDS's default profile announces every 3 s: give it --wait-for-matching-timeout 4."""
MATCHING_SETTLE_S = 0.1
"""...and no subscription appeared or matched in the last this long (s)."""
MATCHING_POLL_S = 0.01
"""How often the player looks at the matches while it waits (s)."""


class PlayError(Exception):
    """Bad input to bag play (one line)."""


@dataclass
class PlayOptions:
    """What to play and how (ros2 bag play's options)."""

    bag: Path
    topics: list[str] = field(default_factory=list)
    exclude_regex: str | None = None
    rate: float = 1.0
    clock_hz: float | None = None
    loop: bool = False
    start_offset_s: float = 0.0
    duration_s: float | None = None
    remap: dict[str, str] = field(default_factory=dict)
    qos_overrides_path: Path | None = None
    wait_for_subscribers: bool = False
    wait_for_matching_s: float = 2.0
    """Longest wait for the matching of the graph's subscriptions before the first message (s; 0: none)."""
    delay_s: float = 0.0
    start_paused: bool = False
    progress: bool = True


def remaps(items: list[str]) -> dict[str, str]:
    """``OLD:=NEW`` pairs (topic names) as a dict; PlayError for a malformed one."""
    out: dict[str, str] = {}
    for item in items:
        old, sep, new = item.partition(":=")
        if not sep or not old.startswith("/") or not new.startswith("/"):
            raise PlayError(f"--remap {item!r}: expected OLD:=NEW with absolute topic names, e.g. /chatter:=/talk")
        out[old] = new
    return out


_QOS_KEYS = {"history", "depth", "reliability", "durability"}


def qos_overrides(path: Path) -> dict[str, Any]:
    """The QoS overrides file of ros2 bag play (``TOPIC: {history, depth, reliability, durability}``)
    as topic -> rclpy QoSProfile; PlayError naming the file, topic and key for anything else."""
    import yaml
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

    try:
        data = yaml.safe_load(path.read_text(encoding="utf-8"))
    except OSError as exc:
        raise PlayError(f"{path}: cannot read the QoS overrides file: {exc.strerror}") from None
    except yaml.YAMLError as exc:
        raise PlayError(f"{path}: not a YAML file: {getattr(exc, 'problem', exc)}") from None
    if not isinstance(data, dict):
        raise PlayError(f"{path}: expected a mapping of topic names to QoS settings")
    choices: dict[str, dict[str, Any]] = {
        "history": {
            "keep_last": HistoryPolicy.KEEP_LAST,
            "keep_all": HistoryPolicy.KEEP_ALL,
            "system_default": HistoryPolicy.SYSTEM_DEFAULT,
        },
        "reliability": {
            "reliable": ReliabilityPolicy.RELIABLE,
            "best_effort": ReliabilityPolicy.BEST_EFFORT,
            "system_default": ReliabilityPolicy.SYSTEM_DEFAULT,
        },
        "durability": {
            "volatile": DurabilityPolicy.VOLATILE,
            "transient_local": DurabilityPolicy.TRANSIENT_LOCAL,
            "system_default": DurabilityPolicy.SYSTEM_DEFAULT,
        },
    }
    out = {}
    for topic, settings in data.items():
        if not isinstance(topic, str) or not topic.startswith("/"):
            raise PlayError(f"{path}: {topic!r} is not an absolute topic name")
        if not isinstance(settings, dict):
            raise PlayError(f"{path}: {topic}: expected a mapping of QoS settings")
        unknown = sorted(set(settings) - _QOS_KEYS)
        if unknown:
            raise PlayError(
                f"{path}: {topic}: unsupported QoS setting {unknown[0]!r}; allowed: {', '.join(sorted(_QOS_KEYS))}"
            )
        profile = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=DEFAULT_DEPTH)
        for key, value in settings.items():
            if key == "depth":
                if not isinstance(value, int) or isinstance(value, bool) or value < 1:
                    raise PlayError(f"{path}: {topic}: depth {value!r} is not an integer >= 1")
                profile.depth = value
                continue
            allowed = choices[key]
            if str(value).lower() not in allowed:
                raise PlayError(f"{path}: {topic}: {key} {value!r} is not one of {', '.join(allowed)}")
            setattr(profile, key, allowed[str(value).lower()])
        out[topic] = profile
    return out


def recorded_qos(offered: list[Any]) -> Any:
    """The QoS to publish a topic with, from its recorded publishers' offers (rosbags Qos): their
    reliability and durability when all agree (else reliable, volatile, as ros2 bag play does), the
    largest depth offered (at least DEFAULT_DEPTH)."""
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

    profile = QoSProfile(
        history=HistoryPolicy.KEEP_LAST,
        depth=DEFAULT_DEPTH,
        reliability=ReliabilityPolicy.RELIABLE,
        durability=DurabilityPolicy.VOLATILE,
    )
    if not offered:
        return profile
    reliabilities = {q.reliability.value for q in offered}
    durabilities = {q.durability.value for q in offered}
    if len(reliabilities) == 1 and reliabilities.pop() in (1, 2):
        profile.reliability = (
            ReliabilityPolicy.RELIABLE if offered[0].reliability.value == 1 else ReliabilityPolicy.BEST_EFFORT
        )
    if len(durabilities) == 1 and durabilities.pop() in (1, 2):
        profile.durability = (
            DurabilityPolicy.TRANSIENT_LOCAL if offered[0].durability.value == 1 else DurabilityPolicy.VOLATILE
        )
    profile.depth = max([DEFAULT_DEPTH, *(int(q.depth) for q in offered)])
    return profile


@dataclass
class _Controls:
    """Pause/resume/step, shared by the keyboard, the services and the playing loop."""

    paused: bool = False
    steps: int = 0
    stop: bool = False
    lock: threading.Lock = field(default_factory=threading.Lock)

    def toggle(self) -> None:
        with self.lock:
            self.paused = not self.paused

    def set_paused(self, paused: bool) -> None:
        with self.lock:
            self.paused = paused

    def step(self) -> bool:
        with self.lock:
            if not self.paused:
                return False
            self.steps += 1
            return True


class _Keyboard:
    """Space: pause/resume; s: one message while paused (a terminal on stdin only)."""

    def __init__(self, controls: _Controls) -> None:
        self.controls = controls
        self.saved: Any = None
        if sys.stdin.isatty():
            import termios
            import tty

            self.saved = termios.tcgetattr(sys.stdin.fileno())
            tty.setcbreak(sys.stdin.fileno())

    def poll(self) -> None:
        if self.saved is None:
            return
        while select.select([sys.stdin], [], [], 0)[0]:
            key = sys.stdin.read(1)
            if key == " ":
                self.controls.toggle()
            elif key in ("s", "S"):
                self.controls.step()

    def close(self) -> None:
        if self.saved is not None:
            import termios

            termios.tcsetattr(sys.stdin.fileno(), termios.TCSADRAIN, self.saved)


@dataclass
class PlayResult:
    """What was played: messages per topic, the wall time, and how late each message went out (s)."""

    counts: dict[str, int]
    wall_s: float
    bag_span_s: float
    lateness_s: list[float]
    interrupted: bool = False
    first_sent_s: float | None = None
    """When the first message went out (s after the player's process started: the interpreter and its
    imports, the ROS start, the matching wait, the bag read; None: none went out)."""


def _process_age_s() -> float:
    """How long ago this process started (s; the kernel's start time, 10 ms resolution; 0 off Linux)."""
    import os

    try:
        with open("/proc/self/stat", encoding="ascii") as stat:
            start_ticks = int(stat.read().rsplit(")", 1)[1].split()[19])
        with open("/proc/uptime", encoding="ascii") as uptime:
            up_s = float(uptime.read().split()[0])
    except (OSError, ValueError, IndexError):
        return 0.0
    return max(0.0, up_s - start_ticks / os.sysconf("SC_CLK_TCK"))


def _selected(reader: Any, options: PlayOptions) -> list[Any]:
    """The bag's connections to play (``--topics``, ``-x``)."""
    present = sorted({c.topic for c in reader.connections})
    if options.topics:
        unknown = [t for t in options.topics if t not in present]
        if unknown:
            raise PlayError(f"{options.bag}: the bag has no topic {unknown[0]}; it has {', '.join(present) or 'none'}")
    if options.exclude_regex:
        try:
            re.compile(options.exclude_regex)
        except re.error as exc:
            raise PlayError(f"-x {options.exclude_regex!r} is not a regular expression: {exc}") from None
    out = []
    for connection in reader.connections:
        if options.topics and connection.topic not in options.topics:
            continue
        if options.exclude_regex and re.search(options.exclude_regex, connection.topic):
            continue
        out.append(connection)
    if not out:
        raise PlayError(
            f"{options.bag}: no topic left to play (--topics / -x selected none of {', '.join(present) or 'none'})"
        )
    return out


def play(options: PlayOptions, out: Any = sys.stderr) -> PlayResult:
    """Play the bag; raises PlayError for bad input (before anything is published)."""
    from sap_leg.tools.bag.trace import open_bag
    from sap_leg.tools.ros.topic import message_class

    began = time.monotonic() - _process_age_s()
    bag = options.bag
    reader = open_bag(bag, PlayError)
    try:
        overrides = qos_overrides(options.qos_overrides_path) if options.qos_overrides_path else {}
        connections = _selected(reader, options)
        classes: dict[str, Any] = {}
        for connection in connections:
            try:
                classes[connection.topic] = message_class(connection.msgtype)
            except (ImportError, AttributeError, ValueError):
                print(
                    f"[play] skipping {connection.topic}: type {connection.msgtype} is not installed here",
                    file=out,
                    flush=True,
                )
        connections = [c for c in connections if c.topic in classes]
        if not connections:
            raise PlayError(f"{bag}: none of the selected topics has a message type installed here")
        start_ns = reader.start_time + int(round(options.start_offset_s * 1e9))
        if start_ns >= reader.end_time + 1 and options.start_offset_s > 0:
            raise PlayError(
                f"--start-offset {options.start_offset_s:g} s is past the bag's end "
                f"({(reader.end_time - reader.start_time) / 1e9:.3f} s)"
            )
        stop_ns = None if options.duration_s is None else start_ns + int(round(options.duration_s * 1e9))
        bag_has_clock = any(c.topic == "/clock" for c in connections)
        result = _play(options, reader, connections, classes, overrides, start_ns, stop_ns, bag_has_clock, out)
        return result if result.first_sent_s is None else replace(result, first_sent_s=result.first_sent_s - began)
    finally:
        reader.close()


def _play(
    options: PlayOptions,
    reader: Any,
    connections: list[Any],
    classes: dict[str, Any],
    overrides: dict[str, Any],
    start_ns: int,
    stop_ns: int | None,
    bag_has_clock: bool,
    out: Any,
) -> PlayResult:
    """Publish the selected messages (see :func:`play`)."""
    import rclpy
    from rclpy.duration import Duration
    from rclpy.executors import ExternalShutdownException
    from rclpy.experimental import EventsExecutor
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from rclpy.signals import SignalHandlerOptions
    from rosgraph_msgs.msg import Clock
    from std_srvs.srv import Trigger

    rclpy.init(signal_handler_options=SignalHandlerOptions.NO)
    controls = _Controls(paused=options.start_paused)
    interrupted = {"flag": False}

    def on_signal(_signum: int, _frame: Any) -> None:
        interrupted["flag"] = True
        controls.stop = True

    signal.signal(signal.SIGINT, on_signal)
    signal.signal(signal.SIGTERM, on_signal)
    node = rclpy.create_node(NODE_NAME, start_parameter_services=False)
    created = time.monotonic()
    publishers: dict[str, Any] = {}
    for connection in connections:
        name = options.remap.get(connection.topic, connection.topic)
        if name in publishers:
            continue
        qos = overrides.get(connection.topic) or recorded_qos(list(connection.ext.offered_qos_profiles or []))
        publishers[name] = node.create_publisher(classes[connection.topic], name, qos)
    clock_pub = None
    if options.clock_hz is not None and not bag_has_clock:
        clock_pub = node.create_publisher(
            Clock, "/clock", QoSProfile(depth=1, reliability=ReliabilityPolicy.BEST_EFFORT)
        )
    elif options.clock_hz is not None:
        print("[play] the bag holds /clock: playing its recorded clock (no /clock of our own)", file=out, flush=True)

    def service(action: Any) -> Any:
        def handle(_request: Any, response: Any) -> Any:
            response.success = bool(action())
            response.message = "paused" if controls.paused else "playing"
            return response

        return handle

    def pause() -> bool:
        controls.set_paused(True)
        return True

    def resume() -> bool:
        controls.set_paused(False)
        return True

    def toggle() -> bool:
        controls.toggle()
        return True

    node.create_service(Trigger, "~/pause", service(pause))
    node.create_service(Trigger, "~/resume", service(resume))
    node.create_service(Trigger, "~/toggle_paused", service(toggle))
    node.create_service(Trigger, "~/play_next", service(controls.step))
    executor = EventsExecutor()
    executor.add_node(node)

    def spin() -> None:
        try:
            while not controls.stop and rclpy.ok():
                executor.spin_once(timeout_sec=0.1)
        except (ExternalShutdownException, KeyboardInterrupt):
            controls.stop = True

    spinner = threading.Thread(target=spin, name="services", daemon=True)
    spinner.start()
    keyboard = _Keyboard(controls)
    counts = {name: 0 for name in publishers}
    lateness: list[float] = []
    first_sent: float | None = None
    span_ns = min(reader.end_time, stop_ns or reader.end_time) - start_ns
    total_s = max(0.0, span_ns / 1e9)
    started = time.monotonic()
    try:
        if options.wait_for_matching_s > 0:
            unmatched = _wait_for_matching(node, publishers, created, options.wait_for_matching_s, controls)
            if unmatched:
                print(
                    f"[play] after {options.wait_for_matching_s:g} s still unmatched (matched of the graph's "
                    "subscriptions): " + ", ".join(f"{name} ({m} of {n})" for name, (m, n) in unmatched.items()),
                    file=out,
                    flush=True,
                )
        if options.wait_for_subscribers:
            print(f"[play] waiting for a subscriber on each of {len(publishers)} topics", file=out, flush=True)
            while not controls.stop and not all(p.get_subscription_count() > 0 for p in publishers.values()):
                time.sleep(IDLE_SLICE_S)
        if options.delay_s > 0:
            _sleep_until(time.monotonic() + options.delay_s, controls)
        state = _Clocked(
            rate=options.rate, clock_pub=clock_pub, clock_hz=options.clock_hz or CLOCK_DEFAULT_HZ, clock_class=Clock
        )
        progress = _Progress(out, total_s, options.progress)
        while not controls.stop:
            # the clock starts once the first message is read: opening the bag and decoding its first chunk
            # take tens of milliseconds, which would otherwise be late on the first deadlines and go out
            # as a burst (a listener then measured the rate 1-3% high)
            messages = reader.messages(connections=connections, start=start_ns, stop=stop_ns)
            first = next(messages, None)
            state.restart(time.monotonic(), start_ns)
            for connection, log_ns, raw in itertools.chain([] if first is None else [first], messages):
                if not _wait_for(log_ns, state, controls, keyboard, progress):
                    break
                name = options.remap.get(connection.topic, connection.topic)
                publishers[name].publish(raw)
                now = time.monotonic()
                if first_sent is None:
                    first_sent = now
                if not state.stepping:
                    lateness.append(now - state.wall_of(log_ns))
                state.stepping = False
                state.position_ns = log_ns
                counts[name] += 1
                progress.show(now, (log_ns - start_ns) / 1e9, sum(counts.values()), controls.paused)
            if not options.loop or controls.stop:
                break
        progress.done((state.position_ns - start_ns) / 1e9, sum(counts.values()))
    finally:
        keyboard.close()
        controls.stop = True
        spinner.join(timeout=1.0)
        for pub in publishers.values():
            if rclpy.ok():
                pub.wait_for_all_acked(Duration(seconds=1))
        node.destroy_node()
        rclpy.try_shutdown()
    return PlayResult(
        counts=counts,
        wall_s=time.monotonic() - started,
        bag_span_s=total_s,
        lateness_s=lateness,
        interrupted=interrupted["flag"],
        first_sent_s=first_sent,  # monotonic here; play() makes it relative to its start
    )


def _wait_for_matching(
    node: Any, publishers: dict[str, Any], created: float, timeout_s: float, controls: _Controls
) -> dict[str, tuple[int, int]]:
    """Wait until each publisher matched every subscription the graph lists on its topic (the graph as
    discovered DISCOVERY_S after ``created``, unchanged for MATCHING_SETTLE_S), at most ``timeout_s``
    after ``created``; returns the topics still unmatched: name -> (matched, listed)."""
    deadline = created + timeout_s
    last: dict[str, tuple[int, int]] = {}
    changed = created
    while True:
        now = time.monotonic()
        state = {
            name: (pub.get_subscription_count(), len(node.get_subscriptions_info_by_topic(name)))
            for name, pub in publishers.items()
        }
        if state != last:
            last, changed = state, now
        unmatched = {name: (m, n) for name, (m, n) in state.items() if m < n}
        settled = now - created >= DISCOVERY_S and now - changed >= MATCHING_SETTLE_S
        if (settled and not unmatched) or now >= deadline or controls.stop:
            return unmatched
        time.sleep(min(MATCHING_POLL_S, max(0.0, deadline - now)))


@dataclass
class _Clocked:
    """Bag time <-> wall time of the playback (rate, pauses), and the /clock it makes."""

    rate: float
    clock_pub: Any
    clock_hz: float
    clock_class: Any
    origin_wall: float = 0.0
    origin_ns: int = 0
    start_ns: int = 0
    position_ns: int = 0
    next_clock: float = 0.0
    stepping: bool = False

    def restart(self, wall: float, bag_ns: int) -> None:
        self.origin_wall, self.origin_ns, self.position_ns, self.start_ns = wall, bag_ns, bag_ns, bag_ns
        self.next_clock = wall

    def wall_of(self, bag_ns: int) -> float:
        return self.origin_wall + (bag_ns - self.origin_ns) / 1e9 / self.rate

    def bag_ns_at(self, wall: float) -> int:
        return self.origin_ns + int((wall - self.origin_wall) * self.rate * 1e9)

    def hold(self, wall: float, paused_s: float) -> None:
        """A pause of ``paused_s``: the bag's time stood still."""
        self.origin_wall += paused_s
        self.next_clock = max(self.next_clock, wall)

    def tick_clock(self, now: float, paused: bool) -> float:
        """Publish /clock if due; the wall time of the next one (inf without a clock)."""
        if self.clock_pub is None:
            return float("inf")
        if now >= self.next_clock:
            ns = self.position_ns if paused else self.bag_ns_at(now)
            msg = self.clock_class()
            msg.clock.sec, msg.clock.nanosec = divmod(ns, 1_000_000_000)
            self.clock_pub.publish(msg)
            self.next_clock = max(self.next_clock + 1.0 / self.clock_hz, now)
        return self.next_clock


def _wait_for(log_ns: int, state: _Clocked, controls: _Controls, keyboard: _Keyboard, progress: _Progress) -> bool:
    """Wait until the wall time of bag time ``log_ns`` (pauses move it later), publishing /clock
    meanwhile; False on stop. While paused, a step lets one message out at once."""
    paused_at: float | None = None
    while True:
        if controls.stop:
            return False
        keyboard.poll()
        now = time.monotonic()
        if controls.paused:
            if paused_at is None:
                paused_at = now
            with controls.lock:
                if controls.steps:
                    controls.steps -= 1
                    state.stepping = True
                    state.hold(now, now - paused_at)
                    return True
            state.tick_clock(now, paused=True)
            progress.show(now, (state.position_ns - state.start_ns) / 1e9, None, True)
            time.sleep(IDLE_SLICE_S / 5)
            continue
        if paused_at is not None:
            state.hold(now, now - paused_at)
            paused_at = None
        next_clock = state.tick_clock(now, paused=False)
        target = state.wall_of(log_ns)
        if now >= target:
            return True
        time.sleep(min(min(target, next_clock) - now, IDLE_SLICE_S))


def _sleep_until(wall: float, controls: _Controls) -> None:
    while not controls.stop and (left := wall - time.monotonic()) > 0:
        time.sleep(min(left, IDLE_SLICE_S))


class _Progress:
    """The progress line: bag time played / total, messages, paused."""

    def __init__(self, out: Any, total_s: float, enabled: bool) -> None:
        self.out, self.total_s, self.enabled = out, total_s, enabled
        self.tty = hasattr(out, "isatty") and out.isatty()
        self.next = 0.0
        self.messages = 0

    def show(self, now: float, played_s: float, messages: int | None, paused: bool) -> None:
        if messages is not None:
            self.messages = messages
        if not self.enabled or now < self.next:
            return
        self.next = now + PROGRESS_PERIOD_S * (1 if self.tty else 4)
        line = f"[play] {played_s:8.3f} / {self.total_s:.3f} s  {self.messages} messages{'  PAUSED' if paused else ''}"
        print(("\r" + line) if self.tty else line, end="" if self.tty else "\n", file=self.out, flush=True)

    def done(self, played_s: float, messages: int) -> None:
        if self.enabled and self.tty:
            print(file=self.out)
