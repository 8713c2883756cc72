"""The servovalve loop node: eq (7) at 1 kHz, currents saturated at the limit.

Consumes actuator_state (pressures and q') and torque_command; publishes valve_currents,
stamped with the tick of the sample they answer. Both modes: each tick runs once its sample and the
torque command the schedule names have arrived (sap_leg.core.block_runner); in realtime a command that is
late when the next sample is in is replaced by the freshest one held, and with no fresh torque_command for
torque_command_timeout_s (or no fresh sample for sensor_timeout_s) the currents go to zero (the leg goes
limp, the safe state of a pneumatic leg) until fresh inputs come back.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from sap_leg.core.config import ValveLoopParams
from sap_leg.core.valve_loop import ValveLoop
from sap_leg.nodes import wire
from sap_leg.nodes.base import resting_sample
from sap_leg.nodes.runner import run_node
from sap_leg.nodes.sample_driven import SampleDrivenNode

__all__ = ["ValveLoopNode", "main"]


class ValveLoopNode(SampleDrivenNode):
    """Inner torque loop of the pneumatic actuators."""

    block = "valve_loop"
    optional = ("torque_command",)  # before the first command: hold the present torque (ValveLoop.step)

    def __init__(self, cli_args: list[str] | None = None) -> None:
        super().__init__(
            "valve_loop",
            [ValveLoopParams],
            cli_args=cli_args,
        )
        (self.params,) = self.blocks
        self.core = ValveLoop(self.params)
        self.core.step(np.zeros(2), resting_sample(np.zeros(2)))  # loads the numba kernel before the graph starts
        self.pub_i = self.advertise("valve_currents")
        self.send_i = self.sender(self.pub_i)
        self.saturated_ticks = 0
        self.status_message = "running"

    def process(self, tick: int, values: dict[str, Any]) -> None:
        sample = wire.actuator_sample(tick, values["actuator_state"])
        command = values.get("torque_command")
        tau_d = None if command is None else np.array(command[2:4])
        out = self.core.step(tau_d, sample)
        saturated = out.saturated.tolist()
        self.saturated_ticks += int(any(saturated))
        self.send_i(
            wire.encode_valve_currents(tick, self.finite_or_zero(out.current_a.tolist()), saturated, self.tick_ns)
        )

    def retune(self, block: ValveLoopParams) -> None:
        self.params = block
        self.core.retune(block)

    def safe_state(self) -> str:
        return "zero valve currents (the leg goes limp)"

    def safe_output(self, tick: int) -> None:
        self.send_i(wire.encode_valve_currents(tick, (0.0, 0.0), (False, False), self.tick_ns))

    def extra_summary(self) -> dict[str, Any]:
        return {**super().extra_summary(), "saturated_ticks": self.saturated_ticks}


def main(argv: list[str] | None = None) -> int:
    """Console entry point ``sapleg-valve-loop``."""
    return run_node(ValveLoopNode, argv)
