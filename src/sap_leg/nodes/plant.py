"""The plant node: leg + actuators + sensor pad + belt (sap_leg.core.plant), the only holder of the
true parameters. Publishes joint_states, foot_wrench, actuator_state, contact (1 kHz) and /clock;
consumes valve_currents.

lockstep: waits until the whole graph is connected, then owns the clock: publishes tick k, waits for
valve_currents of tick k, integrates one tick, publishes k + 1. A missing input stops the advance and,
after ``lockstep_timeout_s`` of wall time, the node exits with status 3 naming it.
realtime: a 1 kHz wall-clock timer integrates the ticks that are due with the latest currents, or with
zero current (valves closed) once the latest valve_currents is older than current_timeout_s.
"""

from __future__ import annotations

import copy
import sys
import time
from typing import Any

import numpy as np
from geometry_msgs.msg import WrenchStamped
from rosgraph_msgs.msg import Clock as ClockMsg
from sap_leg_interfaces.msg import ActuatorState, Contact, ValveCurrents
from sensor_msgs.msg import JointState

from sap_leg.core.config import PlantParams
from sap_leg.core.plant import Plant
from sap_leg.core.schedule import WallSchedule
from sap_leg.nodes.base import LegNode, run_node
from sap_leg.nodes.conversions import sample_to_msgs, stamp_of_tick, tick_of_stamp
from sap_leg.nodes.topics import TOPICS

__all__ = ["PlantNode", "main"]

READINESS_PERIOD_S = 0.05


class PlantNode(LegNode):
    """The simulated leg on the graph."""

    def __init__(self) -> None:
        super().__init__("plant", [PlantParams], loop_every="tick", watched={"valve_currents": "current_timeout_s"})
        (self.params,) = self.blocks
        self.plant = Plant(self.params, self.schedule.tick_s)
        copy.deepcopy(self.plant).step(np.zeros(2))  # loads the numba kernels before the graph starts
        self.total_ticks = self.schedule.ticks_for(self.graph.duration_s) if self.graph.duration_s > 0 else None
        self.pub_js = self.create_publisher(JointState, "joint_states", self.qos)
        self.pub_fw = self.create_publisher(WrenchStamped, "foot_wrench", self.qos)
        self.pub_act = self.create_publisher(ActuatorState, "actuator_state", self.qos)
        self.pub_contact = self.create_publisher(Contact, "contact", self.qos)
        self.pub_clock = self.create_publisher(ClockMsg, "/clock", self.qos)  # as deep as the data: a recorder behind loses none
        self.create_subscription(ValveCurrents, "valve_currents", self._on_currents, self.qos)
        self.published_at: dict[int, float] = {}
        self.latest_current = np.zeros(2)
        self.latest_current_tick = -1
        self.started = False
        self.wait_started = time.monotonic()
        self.last_progress = time.monotonic()
        self.status_message = "waiting for the graph to connect"
        self._readiness = self.create_timer(READINESS_PERIOD_S, self._check_ready, clock=self.steady)
        if self.lockstep:
            self.create_timer(0.1, self._watchdog, clock=self.steady)

    # --- readiness ------------------------------------------------------------------------------
    def missing_endpoints(self) -> list[str]:
        """Topics whose publisher or subscribers (per sap_leg.nodes.topics, plus recorders) are not there yet."""
        missing = []
        for spec in TOPICS:
            full = self.resolve_topic_name(spec.name)  # the namespace and remaps (/clock of a namespaced graph) applied
            wanted = len(spec.subscribers) + self.graph.expected_recorders
            if spec.name == "/clock" and self.lockstep:
                wanted += 3  # coordinator, controller, valve_loop run on /clock (use_sim_time)
            pubs, subs = self.count_publishers(full), self.count_subscribers(full)
            if pubs < 1 or subs < wanted:
                missing.append(f"{full} ({pubs} publishers, {subs}/{wanted} subscribers)")
        return missing

    def _check_ready(self) -> None:
        if self.started:
            return
        missing = self.missing_endpoints()
        if missing:
            waited = time.monotonic() - self.wait_started
            if waited > 30.0:
                self.finish(3, "graph did not connect within 30 s; missing: " + "; ".join(missing))
            return
        self._readiness.cancel()
        self.started = True
        self.status_message = "running"
        print(f"[plant] graph connected after {time.monotonic() - self.wait_started:.2f} s ({self.graph.mode})", flush=True)
        self.last_progress = time.monotonic()
        self.run_started = time.monotonic()
        self.grid = WallSchedule(self.schedule.tick_s, self.run_started, done=0)  # tick 0 is published now
        self._publish_sample()
        if not self.lockstep:
            self.create_timer(self.schedule.tick_s, self._realtime_tick, clock=self.steady)

    # --- publishing -----------------------------------------------------------------------------
    def _publish_sample(self) -> None:
        sample = self.plant.sample()
        js, fw, act, contact = sample_to_msgs(sample, self.tick_ns)
        now = time.monotonic()
        self.stats.loop(now)
        self.published_at[sample.tick] = now
        self.pub_clock.publish(ClockMsg(clock=stamp_of_tick(sample.tick, self.tick_ns)))
        self.pub_js.publish(js)
        self.pub_fw.publish(fw)
        self.pub_act.publish(act)
        self.pub_contact.publish(contact)

    def _advance(self, current: np.ndarray) -> None:
        self.plant.step(current)
        self.published_at.pop(self.plant.tick - 3, None)
        if self.total_ticks is not None and self.plant.tick >= self.total_ticks:
            self.finish(0, f"done: {self.plant.tick} ticks ({self.plant.tick * self.schedule.tick_s:g} s of graph time)")
            return
        self._publish_sample()

    # --- inputs ---------------------------------------------------------------------------------
    def _on_currents(self, msg: ValveCurrents) -> None:
        tick = tick_of_stamp(msg.header.stamp, self.tick_ns)
        sent = self.published_at.get(tick)
        if sent is not None:
            self.stats.latency(time.monotonic() - sent)
        if not self.accept("valve_currents", msg):
            return
        current = np.array(msg.current, dtype=np.float64)
        self.arrival[("valve_currents", -1)] = self.clock_s()
        if tick > self.latest_current_tick:
            self.latest_current, self.latest_current_tick = current, tick
        if self.lockstep and self.started and self.exit_code is None and tick == self.plant.tick:
            self.last_progress = time.monotonic()
            self._advance(current)

    def _watchdog(self) -> None:
        if not self.started or self.exit_code is not None:
            return
        waited = time.monotonic() - self.last_progress
        if waited > self.graph.lockstep_timeout_s:
            # a killed process's publishers leave the graph only when DDS's lease expires (~20 s)
            gone = [m for m in self.missing_endpoints() if "(0 publishers" in m]
            hint = f"; no publisher on: {', '.join(gone)}" if gone else ""
            self.fault = (
                f"lockstep stopped: no valve_currents for tick {self.plant.tick} "
                f"(t = {self.plant.tick * self.schedule.tick_s:.3f} s) within {self.graph.lockstep_timeout_s:g} s{hint}"
            )
            self.finish(3, self.fault)

    def _realtime_tick(self) -> None:
        if self.exit_code is not None:
            return
        behind = self.grid.advance(time.monotonic())
        if behind == 0:
            return
        if behind > 1:
            self.stats.overruns += 1
        current = self.current_to_apply()
        for _ in range(behind):
            self._advance(current)
            if self.exit_code is not None:
                return

    def current_to_apply(self) -> np.ndarray:
        """Realtime: the latest valve currents, or zero once they are older than current_timeout_s."""
        return np.zeros(2) if self.stale_inputs(self.clock_s()) else self.latest_current

    def safe_state(self) -> str:
        return "zero valve current applied (valves closed)"

    def extra_summary(self) -> dict[str, Any]:
        run_wall = time.monotonic() - self.run_started if self.started else None
        return {"ticks": self.plant.tick, "graph_time_s": self.plant.tick * self.schedule.tick_s, "run_wall_s": run_wall,
                "startup_s": self.run_started - self._created if self.started else None}

    def extra_diagnostics(self) -> dict[str, str]:
        return {"tick": str(self.plant.tick), "graph_time_s": f"{self.plant.tick * self.schedule.tick_s:.3f}"}


def main(argv: list[str] | None = None) -> int:
    """Console entry point ``sapleg-plant``."""
    return run_node(PlantNode, argv)


if __name__ == "__main__":
    sys.exit(main())
