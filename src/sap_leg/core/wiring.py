"""The graph's wiring, in one table: per topic its message type, rate, publisher, subscribers, QoS and
the watchdog timeout of its subscribers (the paper's Fig. 6 as topics).

The nodes build their publishers, subscriptions and watchdogs from it (sap_leg.nodes), the schedule
reads its inputs' names from it (sap_leg.core.schedule), the tools and tests read the topic list from
it. No ROS import: the types are names (``sensor_msgs/msg/JointState``).

Order: the order in which the graph produces the topics within a tick (the plant's sample first, then
the coordinator's, the controller's and the valve loop's outputs), which is the order in which a block
waits for its inputs.
"""

from __future__ import annotations

from dataclasses import dataclass

__all__ = [
    "CONTROL_PERIOD",
    "ONCE",
    "TICK",
    "DIAGNOSTICS",
    "NODES",
    "TOPICS",
    "Topic",
    "inputs_of",
    "published_by",
    "signals_of",
    "viewer_topics",
    "reentry_gap_s",
    "topic",
    "watched_of",
]

NODES = ("plant", "coordinator", "controller", "valve_loop")
"""The leg's nodes (each runs the block of its name)."""

TICK, CONTROL_PERIOD, DIAGNOSTICS_PERIOD, ONCE = "tick", "control period", "diagnostics period", "once"


@dataclass(frozen=True)
class Topic:
    """One topic of the graph.

    Attributes:
        name: relative to the graph's namespace (``/sap/leg``); absolute when it starts with ``/``.
        type_name: ROS 2 message type.
        publisher: the node that publishes it (``every node`` for /diagnostics).
        subscribers: the leg's nodes that consume it (tools may read any topic).
        every: ``tick`` (1 kHz at tick_s = 1 ms), ``control period`` (h = 3 ms: 333 Hz), ``diagnostics period``
            or ``once`` (at start: /robot_description).
        qos: ``graph``: reliable, transient-local in lockstep, depth graph.qos_depth (sap_leg.nodes.topics.qos_for;
            the nodes' own readers best effort in realtime); ``diagnostics``: reliable, volatile, depth 10;
            ``latched``: reliable, transient-local, depth 1 in both modes (a viewer started late gets it).
        watchdog: the safety block's timeout (field of SafetyParams, s) after which its subscribers treat it
            as stopped in realtime (their safe state); None: no subscriber watches it.
        lockstep_only: published in lockstep mode only (/clock).
        picture: the robot's picture for viewers (/robot_description, /tf: sap_leg.core.robot_description),
            not one of the leg's signals: the trace, replay and the message layouts of the data path leave it out.
    """

    name: str
    type_name: str
    publisher: str
    subscribers: tuple[str, ...]
    every: str
    qos: str = "graph"
    watchdog: str | None = None
    lockstep_only: bool = False
    picture: bool = False

    def rate_hz(self, tick_s: float, control_period_ticks: int, diagnostics_period_s: float) -> float:
        """The topic's nominal rate (Hz) on a schedule (tick (s), control period (ticks)) and diagnostics period (s)."""
        if self.every == TICK:
            return 1.0 / tick_s
        if self.every == CONTROL_PERIOD:
            return 1.0 / (tick_s * control_period_ticks)
        if self.every == ONCE:
            return 0.0
        return 1.0 / diagnostics_period_s


_SENSOR = "sensor_timeout_s"
TOPICS: tuple[Topic, ...] = (
    Topic("/clock", "rosgraph_msgs/msg/Clock", "plant", (), TICK, lockstep_only=True),
    Topic(
        "joint_states",
        "sensor_msgs/msg/JointState",
        "plant",
        ("coordinator", "controller", "valve_loop"),
        TICK,
        watchdog=_SENSOR,
    ),
    Topic(
        "foot_wrench", "geometry_msgs/msg/WrenchStamped", "plant", ("coordinator", "controller"), TICK, watchdog=_SENSOR
    ),
    Topic("actuator_state", "sap_leg_interfaces/msg/ActuatorState", "plant", ("valve_loop",), TICK, watchdog=_SENSOR),
    Topic("contact", "sap_leg_interfaces/msg/Contact", "plant", (), TICK),
    Topic("/tf", "tf2_msgs/msg/TFMessage", "plant", (), TICK, picture=True),
    Topic("/robot_description", "std_msgs/msg/String", "plant", (), ONCE, qos="latched", picture=True),
    Topic(
        "reference",
        "sap_leg_interfaces/msg/Reference",
        "coordinator",
        ("controller",),
        CONTROL_PERIOD,
        watchdog="reference_timeout_s",
    ),
    Topic("ground_estimate", "sap_leg_interfaces/msg/GroundEstimate", "coordinator", (), CONTROL_PERIOD),
    Topic(
        "torque_command",
        "sap_leg_interfaces/msg/TorqueCommand",
        "controller",
        ("valve_loop",),
        CONTROL_PERIOD,
        watchdog="torque_command_timeout_s",
    ),
    Topic("parameter_estimate", "sap_leg_interfaces/msg/ParameterEstimate", "controller", (), CONTROL_PERIOD),
    Topic(
        "valve_currents",
        "sap_leg_interfaces/msg/ValveCurrents",
        "valve_loop",
        ("plant",),
        TICK,
        watchdog="current_timeout_s",
    ),
)
"""The data topics of the graph, in the order a tick produces them."""

DIAGNOSTICS = Topic(
    "/diagnostics", "diagnostic_msgs/msg/DiagnosticArray", "every node", (), DIAGNOSTICS_PERIOD, qos="diagnostics"
)
"""Each node's status (diagnostic_msgs), beside the data topics."""

_BY_NAME = {t.name: t for t in (*TOPICS, DIAGNOSTICS)}


def topic(name: str) -> Topic:
    """The topic called ``name``.

    Raises:
        KeyError: no such topic in the table.
    """
    try:
        return _BY_NAME[name]
    except KeyError:
        raise KeyError(f"no topic '{name}' in the wiring table; expected one of {', '.join(_BY_NAME)}") from None


def inputs_of(node: str) -> tuple[str, ...]:
    """The topics ``node`` subscribes to, in production order."""
    return tuple(t.name for t in TOPICS if node in t.subscribers)


def published_by(node: str) -> tuple[str, ...]:
    """The data topics ``node`` publishes, in production order."""
    return tuple(t.name for t in TOPICS if t.publisher == node)


def signals_of(node: str) -> tuple[str, ...]:
    """The leg's signals ``node`` publishes in both modes: its data topics but /clock (lockstep only) and
    the picture (what a trace, a replay and their comparisons read)."""
    return tuple(t.name for t in TOPICS if t.publisher == node and not (t.lockstep_only or t.picture))


def viewer_topics() -> tuple[str, ...]:
    """The graph's topics outside its namespace (absolute names: /clock, /tf, /robot_description,
    /diagnostics): a graph in another namespace has them inside it instead (scripts/start_node.sh)."""
    return tuple(t.name for t in (*TOPICS, DIAGNOSTICS) if t.name.startswith("/"))


def watched_of(node: str) -> dict[str, str]:
    """``node``'s watched inputs: topic -> the SafetyParams field of its timeout."""
    return {t.name: t.watchdog for t in TOPICS if node in t.subscribers and t.watchdog is not None}


def reentry_gap_s(node: str, safety: object) -> float:
    """The gap in ``node``'s runs (s) after which it re-enters from the measured state: the longest
    watchdog timeout of its inputs (``safety``: a SafetyParams). Its runs stop for longer only when it
    was stopped, or its inputs were (its safe state)."""
    return max(float(getattr(safety, key)) for key in watched_of(node).values())
