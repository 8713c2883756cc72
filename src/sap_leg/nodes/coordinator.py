"""The coordinator node (Fig. 6, upper level): references x_d, F_d and stage II, every h = 3 ms.

Consumes leg_state (the control tick's joints and foot force, 333 Hz); publishes reference and
ground_estimate. Both modes: each control tick runs once that tick's leg_state has arrived
(sap_leg.core.block_runner); in
realtime, with a stale sample (sensor_timeout_s) it publishes nothing and does not adapt (the controller,
its reference growing old, commands zero torque). It brings the leg back onto the gait from the measured
foot after it was off its reference, after a gap in its own runs and when started again mid-run (a
recovery step, phase RECOVERY: sap_leg.core.coordinator).
"""

from __future__ import annotations

import copy
from typing import Any

import numpy as np

from sap_leg.core.config import CoordinatorParams
from sap_leg.core.coordinator import Coordinator
from sap_leg.core.leg import inverse_kinematics
from sap_leg.core.wiring import reentry_gap_s
from sap_leg.nodes import wire
from sap_leg.nodes.base import resting_sample
from sap_leg.nodes.runner import run_node
from sap_leg.nodes.sample_driven import SampleDrivenNode

__all__ = ["CoordinatorNode", "main"]


class CoordinatorNode(SampleDrivenNode):
    """Gait, force profile and ground estimation."""

    block = "coordinator"
    safe_publishes = False  # its safe state publishes no reference

    def __init__(self, cli_args: list[str] | None = None) -> None:
        super().__init__(
            "coordinator",
            [CoordinatorParams],
            cli_args=cli_args,
        )
        (self.params,) = self.blocks
        self.core = Coordinator(
            self.params,
            self.schedule.control_period_s,
            self.schedule.tick_s,
            reentry_gap_s("coordinator", self.safety),
        )
        copy.deepcopy(self.core).step(
            resting_sample(inverse_kinematics(np.array(self.params.initial_foot_position_m), self.core.geom))
        )
        self.pub_ref = self.advertise("reference")
        self.pub_ground = self.advertise("ground_estimate")
        self.send_ref, self.send_ground = self.sender(self.pub_ref), self.sender(self.pub_ground)
        self.status_message = "running"

    def process(self, tick: int, values: dict[str, Any]) -> None:
        ref, ground = self.core.step(wire.leg_state_sample(tick, values["leg_state"]))
        self.send_ref(wire.encode_reference(ref, self.tick_ns))
        self.publish_for_tools(self.send_ground, wire.encode_ground_estimate(ground, self.tick_ns))

    def retune(self, block: CoordinatorParams) -> None:
        self.params = block
        self.core.retune(block)

    def safe_state(self) -> str:
        return "no reference published, no stage II adaptation"

    def safe_output(self, tick: int) -> None:
        return

    def recovering(self) -> str:
        if not self.core.recovering:
            return ""
        start, end = self.core.recovery_window_s
        return (
            f"recovery step since t = {start:.3f} s ({self.core.recovery_reason}); back on the gait at t = {end:.3f} s"
        )

    def extra_summary(self) -> dict[str, Any]:
        return {**super().extra_summary(), "recovery_steps": self.core.recoveries}

    def extra_diagnostics(self) -> dict[str, str]:
        return {
            **super().extra_diagnostics(),
            "recovery_steps": str(self.core.recoveries),
            "K_e_hat_n_per_m": f"{self.core.stiffness_hat:.1f}",
            "y_e_hat_m": f"{self.core.height_hat:.5f}",
        }


def main(argv: list[str] | None = None) -> int:
    """Console entry point ``sapleg-coordinator``."""
    return run_node(CoordinatorNode, argv)
