"""The servovalve loop node: eq (7) at 1 kHz, currents saturated at the limit.

Consumes joint_states (q'), actuator_state (pressures) and torque_command; publishes valve_currents.
lockstep: every tick, once that tick's sample and the torque command the schedule names have arrived.
realtime: on a 1 kHz wall-clock timer, from the latest sample and command; with no fresh torque_command
for torque_command_timeout_s (or no fresh sample for sensor_timeout_s) the currents go to zero (the leg
goes limp, the safe state of a pneumatic leg) until fresh inputs come back.
"""

from __future__ import annotations

import sys
import time
from typing import Any

import numpy as np
from sap_leg_interfaces.msg import ActuatorState, TorqueCommand, ValveCurrents
from sensor_msgs.msg import JointState

from sap_leg.core.config import ValveLoopParams
from sap_leg.core.signals import ValveCommand
from sap_leg.core.valve_loop import ValveLoop
from sap_leg.nodes.base import LegNode, resting_sample, run_node
from sap_leg.nodes.conversions import sample_from_msgs, torque_command_from_msg, valve_command_to_msg

__all__ = ["ValveLoopNode", "main"]


class ValveLoopNode(LegNode):
    """Inner torque loop of the pneumatic actuators."""

    def __init__(self) -> None:
        super().__init__(
            "valve_loop", [ValveLoopParams], loop_every="tick",
            watched={"joint_states": "sensor_timeout_s", "actuator_state": "sensor_timeout_s", "torque_command": "torque_command_timeout_s"},
        )
        (self.params,) = self.blocks
        self.core = ValveLoop(self.params)
        self.core.step(np.zeros(2), resting_sample(np.zeros(2)))  # loads the numba kernel before the graph starts
        self.pub_i = self.create_publisher(ValveCurrents, "valve_currents", self.qos)
        for topic, kind in (("joint_states", JointState), ("actuator_state", ActuatorState), ("torque_command", TorqueCommand)):
            self.create_subscription(kind, topic, self.receiver(topic), self.qos)
        self.saturated_ticks = 0
        if not self.lockstep:
            self.start_realtime_loop(self.schedule.tick_s, self._realtime_step)
        self.status_message = "running"

    def inputs(self, tick: int) -> list[tuple[str, int]]:
        return self.schedule.valve_loop_inputs(tick)

    def process(self, tick: int, values: dict[str, Any]) -> None:
        sample = sample_from_msgs(values["joint_states"], act=values["actuator_state"], tick_ns=self.tick_ns)
        command = values.get("torque_command")
        tau_d = None if command is None else torque_command_from_msg(command, self.tick_ns).tau_d_n_m
        out = self.core.step(tau_d, sample)
        self.saturated_ticks += int(out.saturated.any())
        out = ValveCommand(tick=out.tick, current_a=self.finite_or_zero(out.current_a), saturated=out.saturated)
        self.pub_i.publish(valve_command_to_msg(out, self.tick_ns))
        arrived = [self.arrived_at(t, tick) for t in ("joint_states", "actuator_state")]
        if all(a is not None for a in arrived):
            self.stats.latency(time.monotonic() - max(arrived))  # sample in -> currents out, in this node

    def safe_state(self) -> str:
        return "zero valve currents (the leg goes limp)"

    def safe_output(self, tick: int, values: dict[str, Any]) -> None:
        self.pub_i.publish(valve_command_to_msg(ValveCommand(tick=tick, current_a=np.zeros(2), saturated=np.zeros(2, dtype=bool)), self.tick_ns))

    def _realtime_step(self) -> None:
        self.realtime_step(("joint_states", "actuator_state"), ("torque_command",))

    def extra_summary(self) -> dict[str, Any]:
        return {"saturated_ticks": self.saturated_ticks}


def main(argv: list[str] | None = None) -> int:
    """Console entry point ``sapleg-valve-loop``."""
    return run_node(ValveLoopNode, argv)


if __name__ == "__main__":
    sys.exit(main())
