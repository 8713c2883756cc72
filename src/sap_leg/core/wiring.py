"""The graph's wiring, in one table: per topic its message type, rate, publisher, subscribers, QoS and
the watchdog timeout of its subscribers (the paper's Fig. 6 as topics). Two graphs are made of the same
rows (:class:`Graph`): the single leg on its bench (``/sap/leg``), and the quadruped (``/sap``), whose
legs each have the single leg's topics in their own namespace (``/sap/lf``...), served by the robot's one
plant and one gait coordinator, with the trunk's odometry beside them.

The nodes build their publishers, subscriptions and watchdogs from it (sap_leg.nodes), the schedule
reads its inputs' names from it (sap_leg.core.schedule), the tools and tests read the topic list from
it. No ROS import: the types are names (``sensor_msgs/msg/JointState``).

Order: the order in which the graph produces the topics within a tick (the plant's sample first, then
the coordinator's, the controller's and the valve loop's outputs), which is the order in which a block
waits for its inputs.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

from sap_leg.core.config.robot import LEGS

__all__ = [
    "CONTROL_PERIOD",
    "GRAPHS",
    "Graph",
    "LEG_GRAPH",
    "LEG_NAMESPACE",
    "ROBOT_GRAPH",
    "ROBOT_LEGS",
    "ROBOT_NAMESPACE",
    "ROBOT_TOPICS",
    "graph",
    "ONCE",
    "TICK",
    "VIEWER_PERIOD",
    "DIAGNOSTICS",
    "NODES",
    "TOPICS",
    "Topic",
    "inputs_of",
    "published_by",
    "signals_of",
    "viewer_period_ticks",
    "viewer_topics",
    "reentry_gap_s",
    "topic",
    "watched_of",
]

NODES = ("plant", "coordinator", "controller", "valve_loop")
"""The leg's nodes (each runs the block of its name)."""

TICK, CONTROL_PERIOD, VIEWER_PERIOD, DIAGNOSTICS_PERIOD, ONCE = (
    "tick",
    "control period",
    "viewer period",
    "diagnostics period",
    "once",
)


@dataclass(frozen=True)
class Topic:
    """One topic of the graph.

    Attributes:
        name: relative to the graph's namespace (``/sap/leg``); absolute when it starts with ``/``.
        type_name: ROS 2 message type.
        publisher: the node that publishes it (``every node`` for /diagnostics).
        subscribers: the leg's nodes that consume it (tools may read any topic).
        every: ``tick`` (1 kHz at tick_s = 1 ms), ``control period`` (h = 3 ms: 333 Hz), ``viewer period``
            (graph.tf_period_s: the picture's /tf for viewers, 50 Hz), ``diagnostics period`` or ``once``
            (at start: /robot_description).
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

    def rate_hz(
        self, tick_s: float, control_period_ticks: int, diagnostics_period_s: float, viewer_period_ticks: int
    ) -> float:
        """The topic's nominal rate (Hz) on a schedule (tick (s), control period (ticks)), diagnostics period
        (s) and the viewers' period (ticks: :meth:`period_ticks` of graph.tf_period_s)."""
        if self.every == TICK:
            return 1.0 / tick_s
        if self.every == CONTROL_PERIOD:
            return 1.0 / (tick_s * control_period_ticks)
        if self.every == VIEWER_PERIOD:
            return 1.0 / (tick_s * viewer_period_ticks)
        if self.every == ONCE:
            return 0.0
        return 1.0 / diagnostics_period_s

    def period_ticks(self, control_period_ticks: int, viewer_period_ticks: int) -> int | None:
        """Ticks between two messages of a topic the plant's ticks pace (None: the diagnostics' wall clock, or
        once)."""
        return {TICK: 1, CONTROL_PERIOD: control_period_ticks, VIEWER_PERIOD: viewer_period_ticks}.get(self.every)


def viewer_period_ticks(tf_period_s: float, tick_s: float) -> int:
    """Ticks between two messages of a ``viewer period`` topic (/tf): graph.tf_period_s (s) in whole ticks of
    ``tick_s`` (s), at least one. The plants publish /tf at the ticks that are multiples of it."""
    return max(1, int(round(tf_period_s / tick_s)))


_SENSOR = "sensor_timeout_s"


def _leg_rows(leg: str, plant: str, coordinator: str) -> dict[str, tuple[Topic, ...]]:
    """One leg's topics, by their producer's turn in a tick: ``sample`` (the plant's), ``plan`` (the
    coordinator's), ``control`` (the controller's) and ``current`` (the valve loop's). ``leg``: its
    namespace relative to the graph's ("" for the single leg, ``lf``...); ``plant``, ``coordinator``: the
    nodes that serve it (the leg's own, or the robot's one plant and one gait coordinator)."""
    at = f"{leg}/" if leg else ""
    controller, valve = f"{at}controller", f"{at}valve_loop"
    return {
        # what each block reads of a tick comes in one message at its own rate (DESIGN.md section 3, the
        # message budget): the control blocks' leg_state on control ticks, the valve loop's actuator_state
        # every tick; joint_states and foot_wrench, the standard types at the sensors' 1 kHz, are for the
        # recorder, the tools and the viewers
        "sample": (
            Topic(
                f"{at}leg_state",
                "sap_leg_interfaces/msg/LegState",
                plant,
                (coordinator, controller),
                CONTROL_PERIOD,
                watchdog=_SENSOR,
            ),
            Topic(
                f"{at}actuator_state", "sap_leg_interfaces/msg/ActuatorState", plant, (valve,), TICK, watchdog=_SENSOR
            ),
            Topic(f"{at}joint_states", "sensor_msgs/msg/JointState", plant, (), TICK),
            Topic(f"{at}foot_wrench", "geometry_msgs/msg/WrenchStamped", plant, (), TICK),
            Topic(f"{at}contact", "sap_leg_interfaces/msg/Contact", plant, (), TICK),
        ),
        "plan": (
            Topic(
                f"{at}reference",
                "sap_leg_interfaces/msg/Reference",
                coordinator,
                (controller,),
                CONTROL_PERIOD,
                watchdog="reference_timeout_s",
            ),
            Topic(f"{at}ground_estimate", "sap_leg_interfaces/msg/GroundEstimate", coordinator, (), CONTROL_PERIOD),
        ),
        "control": (
            Topic(
                f"{at}torque_command",
                "sap_leg_interfaces/msg/TorqueCommand",
                controller,
                (valve,),
                CONTROL_PERIOD,
                watchdog="torque_command_timeout_s",
            ),
            Topic(
                f"{at}parameter_estimate", "sap_leg_interfaces/msg/ParameterEstimate", controller, (), CONTROL_PERIOD
            ),
        ),
        "current": (
            Topic(
                f"{at}valve_currents",
                "sap_leg_interfaces/msg/ValveCurrents",
                valve,
                (plant,),
                TICK,
                watchdog="current_timeout_s",
            ),
        ),
    }


_CLOCK = Topic("/clock", "rosgraph_msgs/msg/Clock", "plant", (), TICK, lockstep_only=True)
_PICTURE = (
    Topic("/tf", "tf2_msgs/msg/TFMessage", "plant", (), VIEWER_PERIOD, picture=True),
    Topic("/robot_description", "std_msgs/msg/String", "plant", (), ONCE, qos="latched", picture=True),
)
_ODOMETRY = Topic("body/odometry", "nav_msgs/msg/Odometry", "plant", ("coordinator",), TICK, watchdog=_SENSOR)
"""The robot's trunk (REP 103: x forward, z up), for the gait coordinator's body level."""
_SUPPORT = Topic("body/support", "sap_leg_interfaces/msg/BodySupport", "coordinator", (), CONTROL_PERIOD)
"""The body level's support of the legs (which carry, which hold), for the recorder and the tools."""

_LEG = _leg_rows("", "plant", "coordinator")
TOPICS: tuple[Topic, ...] = (_CLOCK, *_LEG["sample"], *_PICTURE, *_LEG["plan"], *_LEG["control"], *_LEG["current"])
"""The data topics of the single leg's graph (namespace /sap/leg), in the order a tick produces them."""

ROBOT_LEGS = LEGS
"""The quadruped's legs (sap_leg.core.config.robot.LEGS), each a namespace of the robot's graph."""
_ROBOT = [_leg_rows(leg, "plant", "coordinator") for leg in ROBOT_LEGS]
ROBOT_TOPICS: tuple[Topic, ...] = (
    _CLOCK,
    *(row for leg in _ROBOT for row in leg["sample"]),
    _ODOMETRY,
    *_PICTURE,
    *(row for leg in _ROBOT for row in leg["plan"]),
    _SUPPORT,
    *(row for turn in ("control", "current") for leg in _ROBOT for row in leg[turn]),
)
"""The data topics of the quadruped's graph (namespace /sap): each leg's as the single leg's, in its own
namespace, served by the robot's one plant and one gait coordinator; the trunk's odometry."""

DIAGNOSTICS = Topic(
    "/diagnostics", "diagnostic_msgs/msg/DiagnosticArray", "every node", (), DIAGNOSTICS_PERIOD, qos="diagnostics"
)
"""Each node's status (diagnostic_msgs), beside the data topics."""


@dataclass(frozen=True)
class Graph:
    """One graph of the table: the single leg's or the quadruped's.

    Topic and node names are relative to :attr:`namespace` (absolute when they start with ``/``); a leg
    node of the robot is named with its leg's namespace (``lf/controller``: node ``controller`` in
    ``/sap/lf``), and sees its leg's topics by the single leg's names (:meth:`local`).
    """

    robot: str
    namespace: str
    legs: tuple[str, ...]
    """The legs' namespaces relative to :attr:`namespace` (``("",)``: the single leg, in the graph's own)."""
    nodes: tuple[str, ...]
    topics: tuple[Topic, ...]

    @cached_property
    def _by_name(self) -> dict[str, Topic]:
        return {t.name: t for t in (*self.topics, DIAGNOSTICS)}

    def topic(self, name: str) -> Topic:
        """The topic called ``name``.

        Raises:
            KeyError: no such topic in the table.
        """
        try:
            return self._by_name[name]
        except KeyError:
            known = ", ".join(self._by_name)
            raise KeyError(
                f"no topic '{name}' in the wiring table of the {self.robot} graph; expected one of {known}"
            ) from None

    def check_node(self, node: str) -> str:
        """``node`` itself, if the graph has it.

        Raises:
            KeyError: no such node (the message lists the graph's nodes).
        """
        if node not in self.nodes:
            raise KeyError(f"no node '{node}' in the {self.robot} graph; expected one of {', '.join(self.nodes)}")
        return node

    def inputs_of(self, node: str) -> tuple[str, ...]:
        """The topics ``node`` subscribes to, in production order."""
        return tuple(t.name for t in self.topics if node in t.subscribers)

    def published_by(self, node: str) -> tuple[str, ...]:
        """The data topics ``node`` publishes, in production order."""
        return tuple(t.name for t in self.topics if t.publisher == node)

    def signals_of(self, node: str) -> tuple[str, ...]:
        """The signals ``node`` publishes in both modes: its data topics but /clock (lockstep only) and the
        picture (what a trace, a replay and their comparisons read)."""
        return tuple(t.name for t in self.topics if t.publisher == node and not (t.lockstep_only or t.picture))

    def viewer_topics(self) -> tuple[str, ...]:
        """The graph's topics outside its namespace (absolute names: /clock, /tf, /robot_description,
        /diagnostics): a graph in another namespace has them inside it instead (scripts/start_node.sh)."""
        return tuple(t.name for t in (*self.topics, DIAGNOSTICS) if t.name.startswith("/"))

    def watched_of(self, node: str) -> dict[str, str]:
        """``node``'s watched inputs: topic -> the SafetyParams field of its timeout."""
        return {t.name: t.watchdog for t in self.topics if node in t.subscribers and t.watchdog is not None}

    def reentry_gap_s(self, node: str, safety: object) -> float:
        """The gap in ``node``'s runs (s) after which it re-enters from the measured state: the longest
        watchdog timeout of its inputs (``safety``: a SafetyParams). Its runs stop for longer only when it
        was stopped, or its inputs were (its safe state)."""
        return max(float(getattr(safety, key)) for key in self.watched_of(node).values())

    def full_name(self, name: str) -> str:
        """The absolute name of a topic or node of the table."""
        return name if name.startswith("/") else f"{self.namespace}/{name}"

    def leg_of(self, node: str) -> str:
        """The leg whose namespace ``node`` is in ("" for a node of the graph's own namespace)."""
        head, _, rest = node.rpartition("/")
        return head if rest and head in self.legs else ""

    def kind(self, node: str) -> str:
        """The block ``node`` runs: its name without the leg (``lf/controller`` -> ``controller``)."""
        return node.rpartition("/")[2]

    def node_namespace(self, node: str) -> str:
        """The namespace ``node`` runs in (``/sap/lf`` for ``lf/controller``)."""
        leg = self.leg_of(node)
        return f"{self.namespace}/{leg}" if leg else self.namespace

    def local(self, node: str, name: str) -> str:
        """Topic ``name`` of the table as ``node`` names it, relative to its own namespace: a leg node
        drops its leg's namespace (``lf/joint_states`` is its ``joint_states``)."""
        leg = self.leg_of(node)
        return name[len(leg) + 1 :] if leg and name.startswith(f"{leg}/") else name

    def global_name(self, node: str, name: str) -> str:
        """The table's name of topic ``name`` as ``node`` names it: the inverse of :meth:`local`."""
        leg = self.leg_of(node)
        return f"{leg}/{name}" if leg and not name.startswith("/") else name

    def graph_namespace(self, node: str, node_namespace: str) -> str:
        """The namespace the graph runs in, from the one ``node`` runs in (its leg's namespace dropped):
        ``/sap`` for ``lf/controller`` in ``/sap/lf``; a single leg's graph in any namespace is that one."""
        ns = node_namespace.rstrip("/") or "/"
        return ns.rpartition("/")[0] or "/" if self.leg_of(node) else ns

    def node_of(self, namespace: str, name: str) -> str:
        """The table's name of the node ``name`` running in ``namespace`` (its leg prefixed when that is one
        of the legs' namespaces).

        Raises:
            KeyError: the graph has no such node.
        """
        leg = namespace.rstrip("/").rpartition("/")[2] if namespace.rstrip("/") != self.namespace else ""
        node = f"{leg}/{name}" if leg in self.legs and leg else name
        return self.check_node(node)


LEG_NAMESPACE = "/sap/leg"
"""The single leg's namespace (scripts/launch_graph.sh)."""
ROBOT_NAMESPACE = "/sap"
"""The quadruped's namespace: its plant and gait coordinator; each leg's nodes in ``/sap/<leg>``."""
LEG_GRAPH = Graph("leg", LEG_NAMESPACE, ("",), NODES, TOPICS)
"""The single leg on its bench."""
ROBOT_GRAPH = Graph(
    "quadruped",
    ROBOT_NAMESPACE,
    ROBOT_LEGS,
    ("plant", "coordinator", *(f"{leg}/{node}" for leg in ROBOT_LEGS for node in ("controller", "valve_loop"))),
    ROBOT_TOPICS,
)
"""The quadruped: one plant, one gait coordinator, a controller and a valve loop a leg (10 nodes)."""
GRAPHS = {g.robot: g for g in (LEG_GRAPH, ROBOT_GRAPH)}
"""The graphs by ``--robot`` name."""


def graph(robot: str) -> Graph:
    """The graph of ``robot`` (``leg`` or ``quadruped``).

    Raises:
        ValueError: another name.
    """
    try:
        return GRAPHS[robot]
    except KeyError:
        raise ValueError(f"unknown robot '{robot}'; expected one of {', '.join(GRAPHS)}") from None


def topic(name: str) -> Topic:
    """The single leg's topic called ``name``.

    Raises:
        KeyError: no such topic in the table.
    """
    return LEG_GRAPH.topic(name)


def inputs_of(node: str) -> tuple[str, ...]:
    """The topics the single leg's ``node`` subscribes to, in production order."""
    return LEG_GRAPH.inputs_of(node)


def published_by(node: str) -> tuple[str, ...]:
    """The data topics the single leg's ``node`` publishes, in production order."""
    return LEG_GRAPH.published_by(node)


def signals_of(node: str) -> tuple[str, ...]:
    """:meth:`Graph.signals_of` of the single leg."""
    return LEG_GRAPH.signals_of(node)


def viewer_topics() -> tuple[str, ...]:
    """:meth:`Graph.viewer_topics` of the single leg."""
    return LEG_GRAPH.viewer_topics()


def watched_of(node: str) -> dict[str, str]:
    """The single leg's ``node``'s watched inputs: topic -> the SafetyParams field of its timeout."""
    return LEG_GRAPH.watched_of(node)


def reentry_gap_s(node: str, safety: object) -> float:
    """:meth:`Graph.reentry_gap_s` of the single leg."""
    return LEG_GRAPH.reentry_gap_s(node, safety)
