"""The quadruped's plant node: the trunk and four legs on MuJoCo (sap_leg.core.plant_quadruped), the
only holder of the robot's true parameters. In namespace /sap it publishes each leg's leg_state (control
ticks), actuator_state, joint_states, foot_wrench and contact in that leg's namespace (lf/joint_states is
/sap/lf/joint_states: what the bench's plant publishes in /sap/leg), the trunk's body/odometry
(nav_msgs/Odometry, REP 103/105) and, in lockstep, /clock, each tick; /tf (the trunk in odom, every leg's
frames) at the viewers' rate; /robot_description (the robot's URDF) once, latched; it consumes each leg's
valve_currents.

It paces the graph as the bench's plant does (sap_leg.nodes.plant): lockstep, tick k + 1 once every leg's
valve_currents of tick k are in; realtime, on its own 1 kHz deadlines, each leg with the freshest currents
it holds, zero (valves closed) for a leg whose currents are older than current_timeout_s while the other
three go on.
"""

from __future__ import annotations

import copy
from typing import Any

import numpy as np

from sap_leg.core.config import ConfigError, CoordinatorParams, PlantParams
from sap_leg.core.config.robot import LEGS, RobotParams
from sap_leg.core.plant_quadruped import QuadrupedPlant
from sap_leg.core.quadruped import gait_starts
from sap_leg.core.robot_description import robot_tf_pairs, robot_transforms, robot_urdf
from sap_leg.core.signals import SensorSample
from sap_leg.core.stamps import realtime_stamp_problem
from sap_leg.core.watchdog import Watchdog
from sap_leg.core.wiring import viewer_period_ticks
from sap_leg.nodes import wire
from sap_leg.nodes.base import LegNode
from sap_leg.nodes.plant import PUBLISHED_KEPT, PlantNode
from sap_leg.nodes.runner import run_node
from sap_leg.nodes.topics import message_class

__all__ = ["RobotPlantNode", "main"]

_SAMPLE_TOPICS = ("leg_state", "actuator_state", "joint_states", "foot_wrench", "contact")


class RobotPlantNode(PlantNode):
    """The simulated quadruped on the graph."""

    def __init__(self, cli_args: list[str] | None = None) -> None:
        LegNode.__init__(
            self,
            "plant",
            [PlantParams, RobotParams, CoordinatorParams],
            period_ticks=1,
            cli_args=cli_args,
            prefixes={RobotParams: "body.", CoordinatorParams: "coordinator."},
        )
        if self.graph.robot != "quadruped":
            raise ConfigError(f"the robot's plant runs in the quadruped's graph, not graph.robot = {self.graph.robot}")
        self.params, self.robot, coordinator = self.blocks
        self.watchdog = Watchdog(self.watchdog_timeouts)
        # the feet start where the gait puts them (the gait coordinator's starts: sap_leg.core.quadruped)
        feet = np.array([[x, -self.robot.trunk_height_m] for _, x in gait_starts(self.robot, coordinator)])
        self.plant = QuadrupedPlant(self.params, self.robot, self.schedule.tick_s, feet)
        copy.deepcopy(self.plant).step(np.zeros((len(LEGS), 2)))  # loads the numba kernels before the graph starts
        self.total_ticks = self.schedule.ticks_for(self.graph.duration_s) if self.graph.duration_s > 0 else None
        self.leg_writers = {leg: {name: self.advertise(f"{leg}/{name}") for name in _SAMPLE_TOPICS} for leg in LEGS}
        self.leg_sends = {
            leg: {n: self.sender(w) for n, w in writers.items()} for leg, writers in self.leg_writers.items()
        }
        self.pub_odometry = self.advertise("body/odometry")
        self.send_odometry = self.sender(self.pub_odometry)
        self.pub_description = self.advertise("/robot_description")
        self.pub_description.publish(
            message_class("/robot_description", self.table)(data=robot_urdf(self.params, self.robot))
        )
        self.pub_tf = self.advertise("/tf")
        self.send_tf = self.sender(self.pub_tf)
        self.tf_layout = wire.TfLayout(robot_tf_pairs())
        self.tf_every = viewer_period_ticks(self.graph.tf_period_s, self.schedule.tick_s)
        self.pub_clock = self.advertise("/clock") if self.lockstep else None
        self.send_clock = self.sender(self.pub_clock) if self.pub_clock is not None else None
        self.current_topics = tuple(f"{leg}/valve_currents" for leg in LEGS)
        self.published_at: dict[int, float] = {}
        self.currents = np.zeros((len(LEGS), 2))
        """Each leg's latest valve currents (A)."""
        self.current_ticks = dict.fromkeys(self.current_topics, -1)
        self.current_arrivals: dict[str, float | None] = dict.fromkeys(self.current_topics, None)
        self.currents_used = {"own": 0, "older": 0, "zero": 0}
        """Ticks integrated with every leg's currents answering that tick's samples, with a leg's older ones
        (held), with a leg's at zero (stale: that leg's safe state)."""
        self.after_publish: Any = None
        """Runs after each tick's samples are published (sap_leg.nodes.composed runs the other blocks there)."""
        self.started = False
        self.run_started = 0.0
        self.wait_started = self._created
        self.status_message = "waiting for the graph to connect"

    def own_writers(self) -> dict[str, Any]:
        writers: dict[str, Any] = {f"{leg}/{n}": w for leg, ws in self.leg_writers.items() for n, w in ws.items()}
        return {**writers, "body/odometry": self.pub_odometry, "/clock": self.pub_clock}

    # --- inputs ---------------------------------------------------------------------------------
    def awaited(self) -> tuple[str, ...]:
        return tuple(t for t in self.current_topics if self.current_ticks[t] != self.plant.tick)[-1:]

    def answered(self) -> bool:
        return all(tick == self.plant.tick for tick in self.current_ticks.values())

    def answer(self) -> np.ndarray:
        return self.currents.copy()

    def unanswered(self) -> str:
        return ", ".join(t for t in self.current_topics if self.current_ticks[t] != self.plant.tick)

    def receive(self, topic: str, data: bytes, arrival_s: float) -> None:
        """One leg's valve_currents (CDR bytes) that arrived at ``arrival_s`` (monotonic s)."""
        values = self.accept(topic, data)
        if values is None:
            return
        tick = self.tick_of(values)
        problem = self._leg_stamp_problem(topic, tick)
        if problem is not None:
            self.reject(topic, problem)
            return
        self.current_arrivals[topic] = arrival_s
        if tick > self.current_ticks[topic]:
            self.currents[self.current_topics.index(topic)] = (values[2], values[3])
            self.current_ticks[topic] = tick
        if all(t == tick for t in self.current_ticks.values()):
            sent = self.published_at.pop(tick, None)
            if sent is not None:
                self.stats.latency(arrival_s - sent)  # samples published -> the last leg's currents back
                if self.timing is not None:
                    self.timing.latency(tick, arrival_s - sent)

    def _leg_stamp_problem(self, topic: str, tick: int) -> str | None:
        if self.lockstep:
            if tick < self.plant.tick:
                return f"for tick {tick}, already processed (the plant is at tick {self.plant.tick})"
            if tick == self.current_ticks[topic]:
                return f"a second message for tick {tick}"
            return None
        return realtime_stamp_problem(
            tick, self.plant.tick, self.plant.tick, self.schedule.tick_s, self.safety.current_timeout_s
        )

    def current_to_apply(self, now_s: float) -> Any:
        """Realtime: each leg's latest valve currents, zero for a leg whose currents are older than
        current_timeout_s (its safe state; the other legs go on)."""
        stale = self.watchdog.check(now_s, self.current_arrivals)
        self.note_stale(stale)
        currents = self.currents.copy()
        for topic in stale:
            currents[self.current_topics.index(topic)] = 0.0
        return currents

    def _count_current(self, current: Any) -> None:
        if self.timing is not None:  # a leg with zero current: the robot's limp tick
            self.timing.integrated(self.plant.tick, limp=any(i0 == 0.0 and i1 == 0.0 for i0, i1 in current.tolist()))
        if self.watchdog.stale:
            self.currents_used["zero"] += 1
        elif self.answered():
            self.currents_used["own"] += 1
        else:
            self.currents_used["older"] += 1

    def safe_state(self) -> str:
        return "zero valve current applied to the stale legs (their valves closed); the others go on"

    # --- publishing -----------------------------------------------------------------------------
    def _publish_sample(self, sample: SensorSample | None = None) -> None:
        """Publish every leg's sample of the plant's tick, the trunk's odometry, then the tools' topics."""
        import time

        samples = self.plant.samples()
        tick = self.plant.tick
        now = time.monotonic()
        encoded = [wire.encode_sample(s, self.tick_ns) for s in samples]
        body = self.plant.body()
        # first what the next hops wait for (the bench's plant's order, sap_leg.nodes.plant): each leg's
        # leg_state and the trunk on a control tick (the gait coordinator), each leg's actuator_state
        control = self.schedule.is_control_tick(tick)
        if control:
            for leg, sample in zip(LEGS, samples):
                self.leg_sends[leg]["leg_state"](wire.encode_leg_state(sample, self.tick_ns))
        self.send_odometry(wire.encode_odometry(tick, body.odometry(), self.tick_ns))
        for leg, (_, _, act, _) in zip(LEGS, encoded):
            self.leg_sends[leg]["actuator_state"](act)
        for leg, (js, fw, _, contact) in zip(LEGS, encoded):
            sends = self.leg_sends[leg]
            self.publish_for_tools(sends["joint_states"], js)
            self.publish_for_tools(sends["foot_wrench"], fw)
            self.publish_for_tools(sends["contact"], contact)
        if self.send_clock is not None:
            self.publish_for_tools(self.send_clock, wire.encode_clock(tick, self.tick_ns))
        if tick % self.tf_every == 0:
            frames = robot_transforms(
                self.params, self.robot, body.height_m, body.pitch_rad, [tuple(s.q_rad.tolist()) for s in samples]
            )
            self.publish_for_tools(self.send_tf, self.tf_layout.encode(tick, frames, self.tick_ns))
        self.stats.loop(now)
        self.note_published(tick, now)
        self.published_at[tick] = now
        self.published_at.pop(tick - PUBLISHED_KEPT, None)  # never answered (realtime): forget it
        self.graph_tick = tick
        if self.after_publish is not None:
            self.after_publish(tick)

    def _advance(self, current: Any) -> None:
        self.plant.step_legs(np.asarray(current, dtype=np.float64))
        if self.total_ticks is not None and self.plant.tick >= self.total_ticks:
            self.finish(
                0, f"done: {self.plant.tick} ticks ({self.plant.tick * self.schedule.tick_s:g} s of graph time)"
            )
            return
        self._publish_sample()


def main(argv: list[str] | None = None) -> int:
    """Console entry point ``sapleg-robot-plant``."""
    return run_node(RobotPlantNode, argv)
