"""The messaging floor of a graph: its processes, topics, message sizes, QoS and wake-up pattern with no
work in them. ``sapleg bench floor [--robot leg|quadruped] [--layout L] [--seconds S] [--domain N]`` runs
the graph of the wiring table (sap_leg.core.wiring: the single leg's or the quadruped's) in each process
layout, beside a recorder, and prints the steady CPU of each process from /proc
(sap_leg.tools.bench.graph prints the single leg's figure beside the graph's). ``--role`` is the helper
process's entry (one process of a layout).

Every node of the table publishes what the table says it publishes and subscribes to what it consumes
(realtime QoS, the picture's /tf included, /clock and the latched /robot_description left out):

- plant: sleeps to absolute 1 kHz deadlines, takes what its valve_currents hold, publishes its topics, each
  at its own rate (pre-serialized bytes of the graph's own sizes, only the stamp rewritten);
- every other node: waits on the last input of its next tick (the last of that tick the schedule has its
  block consume: the valve loop's actuator_state, the controller's reference, the coordinator's leg_state,
  the robot's gait coordinator's odometry), takes every pending message as bytes, reads only the
  trigger's stamp, and publishes its outputs stamped with the tick on its own ticks (1 kHz, or every
  control period);
- recorder: takes every message of every topic every 10 ms, nothing written.

Layouts, as scripts/launch_graph.sh starts the graph: ``nodes`` (one process per node), ``composed-legs``
(the quadruped: its plant, its coordinator, and one process per leg with that leg's controller and valve
loop, each on a thread of its own), ``composed`` (every node in one process, one thread: after each tick's
publishing the plant's thread runs the other nodes in the table's order, as sap_leg.nodes.composed does,
each taking what Fast DDS delivered to it before ``publish`` returned). The recorder is its own process
in each.

No decoding, no checks, no maths, no statistics: what the layout costs on this machine before the first
line of the graph's own code runs.
"""

from __future__ import annotations

import argparse
import struct
import subprocess
import sys
import threading
import time
from dataclasses import dataclass
from typing import Any

__all__ = [
    "LAYOUTS",
    "SCENARIOS",
    "Role",
    "layout_processes",
    "main",
    "measure",
    "measure_layout",
    "roles_of",
    "schedule_of",
]

RECORDER = "recorder"
LAYOUTS = {"leg": ("nodes", "composed"), "quadruped": ("nodes", "composed-legs", "composed")}
"""The process layouts of each robot's graph (scripts/launch_graph.sh: default, --composed-legs, --composed)."""
_STAMP = struct.Struct("<iI")


@dataclass(frozen=True)
class Role:
    """One node of the table as the floor runs it: its rclpy name and namespace, the topics it takes and
    publishes (names relative to its namespace, with their types), the input it waits on and its period."""

    node: str
    name: str
    namespace: str
    inputs: tuple[tuple[str, str], ...]
    outputs: tuple[tuple[str, str, int], ...]
    """(topic, type, ticks between two messages of it)."""
    trigger: str | None
    every: int


SCENARIOS = {"leg": "stage12", "quadruped": "quadruped_trot"}
"""The scenario whose schedule (tick, control period) each robot's floor runs at."""


def _scenario(robot: str) -> Any:
    from sap_leg.core.config import load_scenario
    from sap_leg.core.config.robot import load_robot_scenario

    return load_scenario(SCENARIOS[robot]) if robot == "leg" else load_robot_scenario(SCENARIOS[robot]).leg


def schedule_of(robot: str) -> Any:
    """The schedule (sap_leg.core.schedule.Schedule) of ``robot``'s scenario in :data:`SCENARIOS`."""
    from sap_leg.core.schedule import Schedule

    return Schedule.from_params(_scenario(robot).schedule)


def viewer_period_ticks(robot: str) -> int:
    """Ticks between two /tf messages in ``robot``'s scenario (graph.tf_period_s, as the plant rounds it)."""
    from sap_leg.core.wiring import viewer_period_ticks as in_ticks

    return in_ticks(_scenario(robot).graph.tf_period_s, schedule_of(robot).tick_s)


def traffic(robot: str) -> tuple[float, float, float]:
    """Messages a tick of ``robot``'s graph by its wiring table, as the floor runs it (no /clock, no latched
    topic): (publishes, deliveries to its nodes, deliveries to a recorder of every topic)."""
    from sap_leg.core.wiring import graph

    schedule, viewer = schedule_of(robot), viewer_period_ticks(robot)
    rates = [
        (1.0 / (t.period_ticks(schedule.control_period_ticks, viewer) or 1), len(t.subscribers))
        for t in graph(robot).topics
        if not t.lockstep_only and t.qos != "latched"
    ]
    publishes = sum(rate for rate, _ in rates)
    return publishes, sum(rate * n for rate, n in rates), publishes


def roles_of(robot: str) -> dict[str, Role]:
    """Every node of ``robot``'s wiring table (and the recorder), by its table name. A node's trigger is
    the last input the schedule has its block consume of the tick itself at the first tick it runs after
    tick 0 (the valve loop's torque command comes from an earlier tick), its period that tick's number."""
    from sap_leg.core.wiring import graph

    schedule = schedule_of(robot)
    viewer = viewer_period_ticks(robot)
    table = graph(robot)
    topics = [t for t in table.topics if not t.lockstep_only and t.qos != "latched"]
    roles = {}
    for node in table.nodes:
        trigger, every = None, 1
        if node != "plant":
            kind = table.kind(node)
            every = schedule.next_run_tick(kind, 1)
            names = tuple(table.local(node, t) for t in table.inputs_of(node))
            trigger = [name for name, tick in schedule.inputs_of(kind, names)(every) if tick == every][-1]
        roles[node] = Role(
            node,
            table.kind(node),
            table.node_namespace(node),
            tuple((table.local(node, t.name), t.type_name) for t in topics if node in t.subscribers),
            tuple(
                (table.local(node, t.name), t.type_name, t.period_ticks(schedule.control_period_ticks, viewer) or 1)
                for t in topics
                if t.publisher == node
            ),
            trigger,
            every,
        )
    roles[RECORDER] = Role(
        RECORDER, RECORDER, table.namespace, tuple((table.full_name(t.name), t.type_name) for t in topics), (), None, 1
    )
    return roles


def layout_processes(robot: str, layout: str) -> list[list[str]]:
    """The processes of ``layout`` (each a list of table nodes), the recorder's last.

    Raises:
        ValueError: a layout that ``robot``'s graph does not have.
    """
    from sap_leg.core.wiring import graph

    if layout not in LAYOUTS[robot]:
        raise ValueError(f"no layout '{layout}' for --robot {robot}; expected one of {', '.join(LAYOUTS[robot])}")
    table = graph(robot)
    nodes = list(table.nodes)
    if layout == "nodes":
        groups = [[n] for n in nodes]
    elif layout == "composed":
        groups = [nodes]
    else:  # composed-legs: the plant and the coordinator alone, each leg's nodes together
        groups = [[n] for n in nodes if not table.leg_of(n)]
        groups += [[n for n in nodes if table.leg_of(n) == leg] for leg in table.legs]
    return [*groups, [RECORDER]]


def _payload(type_name: str, robot: str) -> bytearray:
    """A message of the graph's own size of type ``type_name`` (sap_leg.nodes.wire), to be stamped."""
    from sap_leg.nodes import wire

    if type_name == "tf2_msgs/msg/TFMessage":
        from sap_leg.core.robot_description import robot_tf_pairs, tf_pairs

        layout = wire.TfLayout(robot_tf_pairs() if robot == "quadruped" else tf_pairs()).layout
    else:
        layout = wire.LAYOUTS[type_name]
    flags = ("in_contact", "slipping", "saturated", "active")
    integers = ("sec", "nanosec", "phase", "step_index")
    return bytearray(
        layout.encode(
            *(False if n.startswith(flags) else 0 if n.rpartition(".")[2] in integers else 0.0 for n in layout.names)
        )
    )


def _stamped(buffer: bytearray, tick: int, type_name: str) -> bytes:
    """The message with tick ``tick`` as its stamp (at 1 ms a tick: the stamp is only read back by :func:`_tick`)."""
    if type_name != "tf2_msgs/msg/TFMessage":  # header first: its stamp at byte 4 (a TFMessage's is not)
        _STAMP.pack_into(buffer, 4, tick // 1000, (tick % 1000) * 1_000_000)
    return bytes(buffer)


def _tick(data: bytes) -> int:
    sec, nanosec = _STAMP.unpack_from(data, 4)
    return sec * 1000 + nanosec // 1_000_000


def measure(domain: int, seconds: float = 10.0, robot: str = "leg", layout: str = "nodes") -> dict[str, float]:
    """Steady CPU (cores) of each process of ``layout`` of ``robot``'s graph on ``domain`` (named by its
    nodes, joined by '+'), between 2.5 s after they all matched and 1.5 s before they stop."""
    return measure_layout(domain, seconds, robot, layout)[0]


def measure_layout(domain: int, seconds: float, robot: str, layout: str) -> tuple[dict[str, float], dict[str, int]]:
    """:func:`measure`, and the ticks each node published over its run (the plant's: its ticks; another
    node's: the ticks it answered), which say whether the floor kept the schedule."""
    from sap_leg.resources import checkout_root
    from sap_leg.procstat import cpu_s, per_second
    from sap_leg.tools.bench.common import graph_env

    # the graph's transport (scripts/discovery.sh for LOCALHOST): UDP on 127.0.0.1, no shared memory
    env = graph_env(
        domain,
        {
            "FASTRTPS_DEFAULT_PROFILES_FILE": str(checkout_root() / "config" / "fastdds_loopback.xml"),
            "ROS_AUTOMATIC_DISCOVERY_RANGE": "SYSTEM_DEFAULT",
        },
    )
    procs = {
        "+".join(group): subprocess.Popen(
            [sys.executable, "-m", "sap_leg.tools.bench.floor", "--robot", robot, "--layout", layout]
            + ["--role", ",".join(group), "--seconds", str(seconds)],
            env=env,
            stdout=subprocess.PIPE,
            text=True,
        )
        for group in layout_processes(robot, layout)
    }
    published: dict[str, int] = {}
    try:
        for proc in procs.values():
            assert proc.stdout is not None
            proc.stdout.readline()  # "[role] matched"
        time.sleep(2.5)
        first, t0 = {r: cpu_s(p.pid) for r, p in procs.items()}, time.monotonic()
        time.sleep(seconds - 4.0)
        last, t1 = {r: cpu_s(p.pid) for r, p in procs.items()}, time.monotonic()
    finally:
        for proc in procs.values():
            try:
                out, _ = proc.communicate(timeout=seconds + 30)
            except subprocess.TimeoutExpired:  # a helper that never finished: none is left behind
                proc.kill()
                out, _ = proc.communicate()
            for line in out.splitlines():  # "[role] published N" of each node, at its end
                if line.startswith("[") and " published " in line:
                    name, _, count = line[1:].partition("] published ")
                    published[name] = int(count)
    cores = per_second(first, last, t1 - t0)
    return cores, published


def _seconds(text: str) -> float:
    value = float(text)
    if not value >= 5.0:
        raise argparse.ArgumentTypeError(f"{text} is not allowed; expected a number of seconds >= 5")
    return value


def main(argv: list[str] | None = None, prog: str | None = None) -> int:
    """``sapleg bench floor``: each layout's CPU; with ``--role``, run those nodes (the helper process)."""
    parser = argparse.ArgumentParser(prog=prog or "sapleg bench floor", description=__doc__.split("\n\n")[0])
    parser.add_argument("--seconds", type=_seconds, default=10.0, help="how long each role runs (s, >= 5; default 10)")
    parser.add_argument("--domain", type=int, default=78, help="ROS_DOMAIN_ID of the measurement (default 78)")
    parser.add_argument("--robot", choices=tuple(LAYOUTS), default="leg", help="whose graph (default leg)")
    parser.add_argument(
        "--layout",
        action="append",
        help="a process layout to measure (repeatable; default: every layout of the robot's graph: "
        + "; ".join(f"{r}: {', '.join(ls)}" for r, ls in LAYOUTS.items())
        + ")",
    )
    parser.add_argument(
        "--role",
        help="run only these nodes of the table (comma-separated, or 'recorder') as one process of --layout until "
        "--seconds after its peers matched (the helper process)",
    )
    args = parser.parse_args(sys.argv[1:] if argv is None else argv)
    layouts = args.layout or list(LAYOUTS[args.robot])
    for layout in layouts:
        if layout not in LAYOUTS[args.robot]:
            parser.error(
                f"no layout '{layout}' for --robot {args.robot}; expected one of {', '.join(LAYOUTS[args.robot])}"
            )
    roles = roles_of(args.robot)
    if args.role is not None:
        names = args.role.split(",")
        unknown = [n for n in names if n not in roles]
        if unknown or len(layouts) != 1:
            parser.error(
                f"--role needs one --layout and nodes of the {args.robot} graph ({', '.join(roles)}); got {args.role}"
            )
        return _run_process([roles[n] for n in names], args.robot, layouts[0] == "composed", args.seconds)
    publishes, to_nodes, to_recorder = traffic(args.robot)
    for layout in layouts:
        cores, published = measure_layout(args.domain, args.seconds, args.robot, layout)
        ticks = published.get("plant", 0)
        answered = min(
            (n / -(-ticks // roles[node].every) for node, n in published.items() if node != "plant"), default=0.0
        )
        print(
            f"floor ({args.robot}, {layout}: {len(cores) - 1} processes + recorder): the graph's messages and wake-ups "
            f"with no work: {sum(cores.values()):.2f} cores, {sum(c for r, c in cores.items() if r != RECORDER):.2f} "
            "without the recorder (" + ", ".join(f"{role} {c:.2f}" for role, c in cores.items()) + "); plant "
            f"{ticks / args.seconds:.1f} ticks/s, every node answered >= {answered:.2%} of its ticks; a tick: "
            f"{publishes:.2f} publishes, {to_nodes:.2f} deliveries to nodes and {to_recorder:.2f} to the recorder",
            flush=True,
        )
    return 0


class _Running:
    """One role's subscriptions, publishers and payloads in this process."""

    def __init__(self, role: Role, robot: str, context: Any) -> None:
        import rclpy
        from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy

        from sap_leg.nodes.topics import qos_for, type_class

        self.role = role
        self.node = rclpy.create_node(role.name, namespace=role.namespace, context=context)
        writer_qos, reader_qos = qos_for("realtime", 1000), qos_for("realtime", 1000, reader=True)
        if role.node == RECORDER:
            reader_qos = writer_qos  # a recorder asks for reliability
        self.types = {topic: type_class(type_name) for topic, type_name in role.inputs}
        self.subs = {}
        for topic, msg_type in self.types.items():
            msg_type.__class__.__import_type_support__()
            self.subs[topic] = _rclpy.Subscription(self.node.handle, msg_type, topic, reader_qos.get_c_qos_profile())
        self.pubs = [
            (
                self.node.create_publisher(type_class(t), topic, writer_qos).handle.publish_raw,
                _payload(t, robot),
                t,
                period,
            )
            for topic, t, period in role.outputs
        ]
        self.wait_set = _rclpy.WaitSet(len(self.subs), 0, 0, 0, 0, 0, context.handle)
        self.published = 0
        """Ticks this node published its outputs for."""

    def matched(self) -> bool:
        return all(h.get_publisher_count() for h in self.subs.values())

    def publish(self, tick: int) -> None:
        for send, payload, type_name, period in self.pubs:
            if tick % period == 0:
                send(_stamped(payload, tick, type_name))
        self.published += 1

    def take_all(self) -> None:
        """Take every pending message."""
        for topic, handle in self.subs.items():
            while handle.take_message(self.types[topic], True) is not None:
                pass

    def serve(self, until: float) -> None:
        """Wait on the trigger, take, publish on own ticks (or, the recorder, take every 10 ms) until ``until``."""
        if self.role.node == RECORDER:
            while time.monotonic() < until:
                time.sleep(0.01)
                self.take_all()
            return
        assert self.role.trigger is not None
        trigger = self.subs[self.role.trigger]
        while time.monotonic() < until:
            self.wait_set.clear_entities()
            self.wait_set.add_subscription(trigger)
            self.wait_set.wait(100_000_000)
            for topic, handle in self.subs.items():
                while (taken := handle.take_message(self.types[topic], True)) is not None:
                    if topic == self.role.trigger and (tick := _tick(taken[0])) % self.role.every == 0:
                        self.publish(tick)

    def pump(self, tick: int) -> None:
        """The composed layout's turn after the plant's tick ``tick``: on its own ticks take and publish."""
        if tick % self.role.every == 0:
            self.take_all()
            self.publish(tick)


MATCH_TIMEOUT_S = 60.0
"""How long a helper process waits for its peers to match before it gives up (s; discovery takes 1-3 s)."""


def _run_process(roles: list[Role], robot: str, chained: bool, seconds: float) -> int:
    """Run ``roles`` in this process for ``seconds`` after their peers matched: each on a thread of its
    own, or (``chained``, the composed layout) all on the plant's thread, in the table's order."""
    import rclpy

    tick_s = schedule_of(robot).tick_s

    rclpy.init()
    context = rclpy.get_default_context()
    running = [_Running(role, robot, context) for role in roles]
    given_up = time.monotonic() + MATCH_TIMEOUT_S
    while not all(r.matched() for r in running):
        if time.monotonic() > given_up:
            print(f"[{','.join(r.node for r in roles)}] peers not matched within {MATCH_TIMEOUT_S:g} s", flush=True)
            rclpy.shutdown()
            return 2
        time.sleep(0.02)
    print(f"[{','.join(r.node for r in roles)}] matched", flush=True)
    time.sleep(0.5)
    start = time.monotonic()
    plant = next((r for r in running if r.role.node == "plant"), None)
    others = [r for r in running if r is not plant]
    chained = chained and plant is not None  # the composed layout's recorder runs alone, as in the others
    threads = [] if chained else [threading.Thread(target=r.serve, args=(start + seconds + 1.0,)) for r in others]
    for thread in threads:
        thread.start()
    if plant is not None:
        tick = 0
        while (now := time.monotonic()) - start < seconds:
            delay = start + tick * tick_s - now
            if delay > 0:
                time.sleep(delay)
            plant.take_all()  # the valve currents (the composed layout's came before publish returned)
            plant.publish(tick)
            if chained:
                for other in others:
                    other.pump(tick)
            tick += 1
    for thread in threads:
        thread.join()
    for r in running:
        if r.role.node != RECORDER:
            print(f"[{r.role.node}] published {r.published}", flush=True)
        r.node.destroy_node()
    rclpy.shutdown()
    return 0


if __name__ == "__main__":
    sys.exit(main())
