"""The leg-level controller node: impedance law (16), (18)-(19) and stage I (30), every h = 3 ms.

Consumes leg_state (its control tick's sample) and reference; publishes torque_command and parameter_estimate.
Both modes: each control tick runs once that tick's sample and reference have arrived (the reference
comes last, so the node is woken once per control tick: sap_leg.core.block_runner); in realtime a late
reference is replaced by the freshest one held once the next sample is in, and with a stale sample
(sensor_timeout_s) or reference (reference_timeout_s) it commands zero torque and does not adapt, until
fresh inputs come back, then re-enters from the measured state (sap_leg.core.impedance: the s integrator
starts again; so it does at each recovery step of the coordinator). Started again mid-run, it begins
from the configured theta_hat_0.
"""

from __future__ import annotations

import copy
import json
from typing import Any

import numpy as np

from sap_leg.core.config import ControllerParams
from sap_leg.core.impedance import ImpedanceController
from sap_leg.core.leg import inverse_kinematics
from sap_leg.core.signals import Phase
from sap_leg.core.signals import Reference as ReferenceSignal
from sap_leg.core.wiring import reentry_gap_s
from sap_leg.nodes import wire
from sap_leg.nodes.base import resting_sample
from sap_leg.nodes.runner import run_node
from sap_leg.nodes.sample_driven import SampleDrivenNode

__all__ = ["ControllerNode", "main"]


class ControllerNode(SampleDrivenNode):
    """Adaptive impedance control of the leg."""

    block = "controller"

    def __init__(self, cli_args: list[str] | None = None) -> None:
        super().__init__(
            "controller",
            [ControllerParams],
            cli_args=cli_args,
        )
        (self.params,) = self.blocks
        self.core = ImpedanceController(
            self.params,
            self.schedule.control_period_s,
            self.schedule.tick_s,
            reentry_gap_s("controller", self.safety),
        )
        self._warm_up()
        self.pub_tau = self.advertise("torque_command")
        self.pub_theta = self.advertise("parameter_estimate")
        self.send_tau, self.send_theta = self.sender(self.pub_tau), self.sender(self.pub_theta)
        self.published_theta: np.ndarray | None = None
        """theta_hat of the last parameter_estimate published (kg m^2, kg)."""
        self._recovery_from_s: float | None = None
        """Graph time (s) of the coordinator's recovery step the references follow now (None: on the gait)."""
        self.status_message = "running"

    def _warm_up(self) -> None:
        """Run the law once on a copy, so numba's kernels are loaded before the graph starts."""
        q = inverse_kinematics(np.array([-0.05, -0.45]), self.core.geom)
        ref = ReferenceSignal(
            tick=0,
            x_d_m=np.array([-0.05, -0.45]),
            xd_d_m_s=np.zeros(2),
            xdd_d_m_s2=np.zeros(2),
            f_d_n=np.zeros(2),
            phase=0,
            step_index=0,
            phase_start_s=0.0,
        )
        copy.deepcopy(self.core).step(resting_sample(q), ref)

    def process(self, tick: int, values: dict[str, Any]) -> None:
        sample = wire.leg_state_sample(tick, values["leg_state"])
        reference = wire.reference_of(tick, values["reference"])
        command, estimate = self.core.step(sample, reference)
        self._recovery_from_s = reference.phase_start_s if reference.phase == Phase.RECOVERY else None
        self.send_tau(wire.encode_torque_command(tick, self.finite_or_zero(command.tau_d_n_m.tolist()), self.tick_ns))
        if self.published_theta is None:  # a restarted controller's log shows where its estimates started
            print(
                f"[{self.get_name()}] first estimate for tick {tick}: theta_hat "
                f"{json.dumps(estimate.theta_hat.tolist())}",
                flush=True,
            )
        self.published_theta = estimate.theta_hat
        self.publish_for_tools(self.send_theta, wire.encode_parameter_estimate(estimate, self.tick_ns))

    def retune(self, block: ControllerParams) -> None:
        self.params = block
        self.core.retune(block)

    def safe_state(self) -> str:
        return "zero torque command, no adaptation"

    def safe_output(self, tick: int) -> None:
        self.send_tau(wire.encode_torque_command(tick, (0.0, 0.0), self.tick_ns))

    def recovering(self) -> str:
        if self._recovery_from_s is None:
            return ""
        return f"following the coordinator's recovery step since t = {self._recovery_from_s:.3f} s"

    def extra_summary(self) -> dict[str, Any]:
        return {
            **super().extra_summary(),
            "reentries": self.core.reentries,
            "adaptation_paused_periods": self.core.adaptation_paused,
            "saturated_commands": self.core.saturated_periods,
        }

    def extra_diagnostics(self) -> dict[str, str]:
        return {
            **super().extra_diagnostics(),
            "theta_hat": " ".join(f"{v:.4f}" for v in self.core.theta_hat),
            "reentries": str(self.core.reentries),
            "adaptation_paused_periods": str(self.core.adaptation_paused),
            "saturated_commands": str(self.core.saturated_periods),
        }


def main(argv: list[str] | None = None) -> int:
    """Console entry point ``sapleg-controller``."""
    return run_node(ControllerNode, argv)
