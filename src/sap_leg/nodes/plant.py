"""The plant node: leg + actuators + sensor pad + belt (sap_leg.core.plant), the only holder of the
true parameters. Publishes leg_state (the control blocks' sample, every control tick), actuator_state (the
valve loop's, every tick), joint_states, foot_wrench and contact (1 kHz, for the tools), /tf (every frame of
the leg, sap_leg.core.robot_description, at the viewers' graph.tf_period_s) and, in lockstep, /clock;
/robot_description (the URDF) once, latched; consumes valve_currents.

Its data thread waits until the whole graph is connected, then paces the run:
lockstep: owns the clock: publishes tick k, waits for the valve_currents of tick k, integrates one tick,
publishes k + 1. A missing input stops the advance and, after ``lockstep_timeout_s`` of wall time (the first
tick: ``connect_timeout_s``, its answer waits for every writer to match its readers), the
node exits with status 3 naming it.
realtime: the hardware: its own schedule of absolute 1 kHz deadlines on the monotonic clock (a late
wake-up never shifts it). At each deadline it takes the valve_currents that arrived, integrates the tick
with the freshest currents it holds (zero current, valves closed, once they are older than
current_timeout_s) and publishes the next sample; if it woke more than a tick late it integrates and
publishes every tick that is due, taking what has arrived before each, so no sample is lost.
"""

from __future__ import annotations

import copy
import time
from collections.abc import Callable
from typing import Any

import numpy as np

from sap_leg.core.config import PlantParams
from sap_leg.core.plant import make_plant
from sap_leg.core.robot_description import leg_transforms, leg_urdf, tf_pairs
from sap_leg.core.schedule import WallSchedule
from sap_leg.core.stamps import realtime_stamp_problem
from sap_leg.core.signals import SensorSample
from sap_leg.core.watchdog import Watchdog
from sap_leg.core.wiring import viewer_period_ticks
from sap_leg.nodes import wire
from sap_leg.nodes.base import IDLE_WAIT_S, UNKNOWN_NODE, LegNode
from sap_leg.nodes.runner import run_node
from sap_leg.nodes.topics import message_class

__all__ = ["PlantNode", "main"]

PUBLISHED_KEPT = 1000
"""Ticks a sample's publication time is kept for its answer's latency (realtime: an answer a stalled valve
loop sends a second late is still measured)."""
READINESS_PERIOD_S = 0.02
"""How often the plant looks whether the graph is connected before the first tick (s)."""


class PlantNode(LegNode):
    """The simulated leg on the graph."""

    def __init__(self, cli_args: list[str] | None = None) -> None:
        super().__init__("plant", [PlantParams], period_ticks=1, cli_args=cli_args)
        (self.params,) = self.blocks
        self.watchdog = Watchdog(self.watchdog_timeouts)
        self.plant = make_plant(self.params, self.schedule.tick_s)
        copy.deepcopy(self.plant).step(np.zeros(2))  # loads the numba kernels before the graph starts
        self.total_ticks = self.schedule.ticks_for(self.graph.duration_s) if self.graph.duration_s > 0 else None
        self.pub_leg = self.advertise("leg_state")
        self.pub_js = self.advertise("joint_states")
        self.pub_fw = self.advertise("foot_wrench")
        self.pub_act = self.advertise("actuator_state")
        self.pub_contact = self.advertise("contact")
        self.tf_every = viewer_period_ticks(self.graph.tf_period_s, self.schedule.tick_s)
        # the leg's picture for viewers (Foxglove, RViz): the URDF once (transient-local), its frames each tick
        self.pub_description = self.advertise("/robot_description")
        self.pub_description.publish(message_class("/robot_description")(data=leg_urdf(self.params)))
        self.pub_tf = self.advertise("/tf")
        self.send_tf = self.sender(self.pub_tf)
        self.tf_layout = wire.TfLayout(tf_pairs())
        # graph time for the tools in lockstep, as deep as the data (a recorder behind loses none); in
        # realtime the wall clock is the clock and the stamps count ticks
        self.pub_clock = self.advertise("/clock") if self.lockstep else None
        self.send_leg, self.send_js, self.send_fw, self.send_act, self.send_contact = (
            self.sender(p) for p in (self.pub_leg, self.pub_js, self.pub_fw, self.pub_act, self.pub_contact)
        )
        self.send_clock = self.sender(self.pub_clock) if self.pub_clock is not None else None
        self.published_at: dict[int, float] = {}
        self.latest_current = (0.0, 0.0)
        self.latest_current_tick = -1
        self.current_arrival_s: float | None = None
        self.currents_used = {"own": 0, "older": 0, "zero": 0}
        """Ticks integrated with the currents answering that tick's sample, with older ones (held), with
        zero current (stale: the safe state)."""
        self.after_publish: Callable[[int], None] | None = None
        """Runs after each sample is published, with its tick (sap_leg.nodes.composed runs the other blocks there)."""
        self.started = False
        self.run_started = 0.0
        self.wait_started = time.monotonic()
        self.status_message = "waiting for the graph to connect"

    # --- readiness ------------------------------------------------------------------------------
    def missing_endpoints(self) -> list[str]:
        """Topics whose publisher or subscribers (per sap_leg.nodes.topics, plus recorders) are not there yet
        (matched and named), and the valve loop as the owner of valve_currents.

        On the plant's own topics it counts what its writers (and its reader) have matched, not only what
        the graph lists: in realtime a sample sent before a reader is matched is not sent again."""
        own_writers = self.own_writers()
        missing = []
        for spec in self.table.topics:
            if (spec.lockstep_only and not self.lockstep) or spec.picture:
                # the picture (/tf, /robot_description) holds no graph back: a recorder or viewer need not take
                # it (the URDF is latched; in lockstep /tf is transient-local, as deep as the data)
                continue
            full = self.resolve_topic_name(spec.name)  # the namespace and remaps (/clock of a namespaced graph) applied
            wanted = len(spec.subscribers) + self.graph.expected_recorders
            # endpoints count once the graph names their node: the other nodes learn names as late as this
            # one, and a node drops the messages of a writer it cannot name yet (sap_leg.core.sources)
            writers = [i for i in self.get_publishers_info_by_topic(full) if i.node_name != UNKNOWN_NODE]
            # a writer of another type matches none of the topic's readers: it is named, not counted
            wrong = [f"{i.node_name} publishes it as {i.topic_type}" for i in writers if i.topic_type != spec.type_name]
            pubs = len(writers) - len(wrong)
            subs = sum(info.node_name != UNKNOWN_NODE for info in self.get_subscriptions_info_by_topic(full))
            writer = own_writers.get(spec.name)
            if writer is not None:
                subs = min(subs, writer.get_subscription_count())
            elif spec.name in self.io.handles:
                pubs = min(pubs, self.io.handles[spec.name].get_publisher_count())
            if pubs < 1 or subs < wanted:
                typed = f"; {', '.join(wrong)}, not {spec.type_name}" if wrong else ""
                missing.append(f"{full} ({pubs} publishers, {subs}/{wanted} subscribers{typed})")
        if not missing and not self.sources.prime(time.monotonic()):
            missing.append(f"{', '.join(self.io.handles)} (the publisher, a valve loop, not known yet)")
        return missing

    def own_writers(self) -> dict[str, Any]:
        """The plant's writers of the data topics, by table name (their matched readers are counted)."""
        return {
            "leg_state": self.pub_leg,
            "joint_states": self.pub_js,
            "foot_wrench": self.pub_fw,
            "actuator_state": self.pub_act,
            "contact": self.pub_contact,
            "/clock": self.pub_clock,
        }

    def wait_for_graph(self) -> bool:
        """Wait until every endpoint of the graph is matched (False: stopped or timed out first)."""
        while self.running():
            missing = self.missing_endpoints()
            if not missing:
                return True
            if time.monotonic() - self.wait_started > self.graph.connect_timeout_s:
                self.finish(
                    3,
                    f"graph did not connect within {self.graph.connect_timeout_s:g} s "
                    "(graph.connect_timeout_s); missing: " + "; ".join(missing),
                )
                return False
            time.sleep(READINESS_PERIOD_S)
        return False

    # --- the data thread ------------------------------------------------------------------------
    def run_loop(self) -> None:
        if not self.wait_for_graph():
            return
        self.started = True
        self.status_message = "running"
        print(
            f"[plant] graph connected after {time.monotonic() - self.wait_started:.2f} s ({self.graph.mode})",
            flush=True,
        )
        self.run_started = time.monotonic()
        self.cpu_waits.mark()
        self._publish_sample()
        if self.lockstep:
            self._lockstep_loop()
        else:
            self._realtime_loop()

    def _lockstep_loop(self) -> None:
        last_progress = time.monotonic()
        # the first answer is part of connecting: each writer must have matched its readers, which the plant
        # sees for its own writers only (a node started last, an external one, may be matched a second
        # later by the others' discovery): it is given the connect timeout, every later tick the lockstep one
        bound = max(self.graph.lockstep_timeout_s, self.graph.connect_timeout_s)
        while self.running():
            left = bound - (time.monotonic() - last_progress)
            if left <= 0:
                self._lockstep_stopped(bound)
                return
            self.io.wait(
                self.awaited(),
                min(IDLE_WAIT_S, left, self.sources.refresh_s if self.sources.held() else IDLE_WAIT_S),
            )
            self._take_currents()
            if self.answered():
                last_progress = time.monotonic()
                bound = self.graph.lockstep_timeout_s
                self.currents_used["own"] += 1
                self._advance(self.answer())

    def awaited(self) -> tuple[str, ...]:
        """Lockstep: the inputs whose next message can answer the plant's tick."""
        return ("valve_currents",)

    def answered(self) -> bool:
        """Lockstep: have the currents of the plant's tick arrived?"""
        return self.latest_current_tick == self.plant.tick

    def answer(self) -> Any:
        """Lockstep: the currents that answered the plant's tick."""
        return self.latest_current

    def _lockstep_stopped(self, bound_s: float) -> None:
        # a killed process's publishers leave the graph only when DDS's lease expires (5 s, config/fastdds.xml)
        gone = [m for m in self.missing_endpoints() if "(0 publishers" in m]
        hint = f"; no publisher on: {', '.join(gone)}" if gone else ""
        self.fault = (
            f"lockstep stopped: no {self.unanswered()} for tick {self.plant.tick} "
            f"(t = {self.plant.tick * self.schedule.tick_s:.3f} s) within {bound_s:g} s{hint}"
        )
        self.finish(3, self.fault)

    def unanswered(self) -> str:
        """Lockstep: the inputs of the plant's tick still missing (for the stop's message)."""
        return "valve_currents"

    def _realtime_loop(self) -> None:
        grid = WallSchedule(self.schedule.tick_s, self.run_started, done=0)  # tick 0 is published
        while self.running():
            delay = grid.origin_s + (grid.done + 1) * grid.period_s - time.monotonic()
            if delay > 0:
                time.sleep(delay)
            due = grid.advance(time.monotonic())
            if due == 0:
                continue
            if due > 1:
                self.stats.overruns += 1  # a catch-up: every due tick is still integrated and published
            for _ in range(due):
                # before each tick: in a catch-up the currents answering the tick just published may be in
                # (in one process they are: sap_leg.nodes.composed runs the blocks after each sample)
                self._take_currents()
                current = self.current_to_apply(self.clock_s())
                self._count_current(current)
                self._advance(current)
                if not self.running():
                    return

    def _count_current(self, current: tuple[float, float]) -> None:
        if self.timing is not None:
            self.timing.integrated(self.plant.tick, limp=current[0] == 0.0 and current[1] == 0.0)
        if self.watchdog.stale:
            self.currents_used["zero"] += 1
        elif self.latest_current_tick == self.plant.tick:
            self.currents_used["own"] += 1
        else:
            self.currents_used["older"] += 1

    # --- inputs ---------------------------------------------------------------------------------
    def _take_currents(self) -> None:
        for topic, data, arrival, _ in self.take_inputs():
            self.receive(topic, data, arrival)

    def receive(self, topic: str, data: bytes, arrival_s: float) -> None:
        """A valve_currents message (CDR bytes) that arrived at ``arrival_s`` (monotonic s)."""
        values = self.accept(topic, data)
        if values is None:
            return
        tick = self.tick_of(values)
        sent = self.published_at.pop(tick, None)
        if sent is not None:
            self.stats.latency(arrival_s - sent)  # sample published -> its currents back (a late answer too)
            if self.timing is not None:
                self.timing.latency(tick, arrival_s - sent)
        problem = self._stamp_problem(tick)
        if problem is not None:
            self.reject(topic, problem)
            return
        self.current_arrival_s = arrival_s
        if tick > self.latest_current_tick:
            self.latest_current, self.latest_current_tick = (values[2], values[3]), tick

    def _stamp_problem(self, tick: int) -> str | None:
        """Why valve_currents stamped ``tick`` must not be used (sap_leg.core.stamps): lockstep, for a tick
        already integrated or a second one for the tick; realtime, ahead of the plant's tick or older
        than current_timeout_s. None when they may."""
        if self.lockstep:
            if tick < self.plant.tick:
                return f"for tick {tick}, already processed (the plant is at tick {self.plant.tick})"
            if tick == self.latest_current_tick:
                return f"a second message for tick {tick}"
            return None
        return realtime_stamp_problem(
            tick, self.plant.tick, self.plant.tick, self.schedule.tick_s, self.safety.current_timeout_s
        )

    def current_to_apply(self, now_s: float) -> tuple[float, float]:
        """Realtime: the latest valve currents, or zero once they are older than current_timeout_s."""
        stale = self.watchdog.check(now_s, {"valve_currents": self.current_arrival_s})
        self.note_stale(stale)
        return (0.0, 0.0) if stale else self.latest_current

    def watchdog_state(self) -> tuple[dict[str, float], str]:
        return self.watchdog.stale, self.watchdog.describe()

    def safe_state(self) -> str:
        return "zero valve current applied (valves closed)"

    # --- publishing -----------------------------------------------------------------------------
    def _publish_sample(self, sample: SensorSample | None = None) -> None:
        """Publish the sample of the plant's tick (``sample``: already taken, else taken now)."""
        sample = self.plant.sample() if sample is None else sample
        js, fw, act, contact = wire.encode_sample(sample, self.tick_ns)
        now = time.monotonic()
        # first what the next hop waits for: on a control tick the control chain's leg_state (coordinator,
        # controller, then the valve loop, which waits for that tick's command), then the valve loop's own
        if self.schedule.is_control_tick(sample.tick):
            self.send_leg(wire.encode_leg_state(sample, self.tick_ns))
        self.send_act(act)
        # the rest is for the tools only (the 1 kHz standard types, the clock in lockstep, the ground truth, the
        # picture at the viewers' rate): sent after, off the tick's critical path
        self.publish_for_tools(self.send_js, js)
        self.publish_for_tools(self.send_fw, fw)
        if self.send_clock is not None:
            self.publish_for_tools(self.send_clock, wire.encode_clock(sample.tick, self.tick_ns))
        self.publish_for_tools(self.send_contact, contact)
        if sample.tick % self.tf_every == 0:
            q1, q2 = sample.q_rad.tolist()
            self.publish_for_tools(
                self.send_tf, self.tf_layout.encode(sample.tick, leg_transforms(self.params, q1, q2), self.tick_ns)
            )
        self.stats.loop(now)
        self.note_published(sample.tick, now)
        self.published_at[sample.tick] = now
        self.published_at.pop(sample.tick - PUBLISHED_KEPT, None)  # never answered (realtime): forget it
        self.graph_tick = sample.tick
        if self.after_publish is not None:
            self.after_publish(sample.tick)

    def note_published(self, tick: int, now_s: float) -> None:
        """Realtime: the verdict's lateness of sample ``tick`` published at ``now_s`` (monotonic s) against its
        deadline on the plant's grid (tick 0 at the run's start)."""
        if self.timing is not None and self.started:
            self.timing.lateness(tick, now_s - (self.run_started + tick * self.schedule.tick_s))

    def _advance(self, current: tuple[float, float]) -> None:
        sample = self.plant.step(np.array(current))
        if self.total_ticks is not None and self.plant.tick >= self.total_ticks:
            self.finish(
                0, f"done: {self.plant.tick} ticks ({self.plant.tick * self.schedule.tick_s:g} s of graph time)"
            )
            return
        self._publish_sample(sample)

    def extra_summary(self) -> dict[str, Any]:
        run_wall = time.monotonic() - self.run_started if self.started else None
        return {
            "ticks": self.plant.tick,
            "graph_time_s": self.plant.tick * self.schedule.tick_s,
            "run_wall_s": run_wall,
            "startup_s": self.run_started - self._created if self.started else None,
            "watchdog_trips": self.watchdog.trips,
            **{f"ticks_with_{k}_currents": v for k, v in self.currents_used.items()},
        }

    def extra_diagnostics(self) -> dict[str, str]:
        return {
            "tick": str(self.plant.tick),
            "graph_time_s": f"{self.plant.tick * self.schedule.tick_s:.3f}",
            "watchdog_trips": str(self.watchdog.trips),
            **{f"ticks_with_{k}_currents": str(v) for k, v in self.currents_used.items()},
        }


def main(argv: list[str] | None = None) -> int:
    """Console entry point ``sapleg-plant``."""
    return run_node(PlantNode, argv)
