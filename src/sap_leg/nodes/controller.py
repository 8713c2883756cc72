"""The leg-level controller node: impedance law (16), (18)-(19) and stage I (30), every h = 3 ms.

Consumes joint_states, foot_wrench and reference; publishes torque_command and parameter_estimate.
lockstep: on each control tick, once that tick's sample and reference have arrived.
realtime: on a 333.3 Hz wall-clock timer, from the latest sample and reference; with a stale sample
(sensor_timeout_s) or reference (reference_timeout_s) it commands zero torque and does not adapt, until
fresh inputs come back. Started again mid-run, it begins from the configured theta_hat_0.
"""

from __future__ import annotations

import copy
import sys
from typing import Any

import numpy as np
from geometry_msgs.msg import WrenchStamped
from sap_leg_interfaces.msg import ParameterEstimate, Reference, TorqueCommand
from sensor_msgs.msg import JointState

from sap_leg.core.config import ControllerParams
from sap_leg.core.impedance import ImpedanceController
from sap_leg.core.leg import inverse_kinematics
from sap_leg.core.signals import Reference as ReferenceSignal
from sap_leg.core.signals import TorqueCommand as TorqueCommandSignal
from sap_leg.nodes.base import LegNode, resting_sample, run_node
from sap_leg.nodes.conversions import (
    parameter_estimate_to_msg,
    reference_from_msg,
    sample_from_msgs,
    torque_command_to_msg,
)

__all__ = ["ControllerNode", "main"]


class ControllerNode(LegNode):
    """Adaptive impedance control of the leg."""

    def __init__(self) -> None:
        super().__init__(
            "controller", [ControllerParams], loop_every="control",
            watched={"joint_states": "sensor_timeout_s", "foot_wrench": "sensor_timeout_s", "reference": "reference_timeout_s"},
        )
        (self.params,) = self.blocks
        self.core = ImpedanceController(self.params, self.schedule.control_period_s)
        self._warm_up()
        self.pub_tau = self.create_publisher(TorqueCommand, "torque_command", self.qos)
        self.pub_theta = self.create_publisher(ParameterEstimate, "parameter_estimate", self.qos)
        for topic, kind in (("joint_states", JointState), ("foot_wrench", WrenchStamped), ("reference", Reference)):
            self.create_subscription(kind, topic, self.receiver(topic), self.qos)
        if not self.lockstep:
            self.start_realtime_loop(self.schedule.control_period_s, self._realtime_step)
        self.status_message = "running"

    def _warm_up(self) -> None:
        """Run the law once on a copy, so numba's kernels are loaded before the graph starts."""
        q = inverse_kinematics(np.array([-0.05, -0.45]), self.core.geom)
        ref = ReferenceSignal(tick=0, x_d_m=np.array([-0.05, -0.45]), xd_d_m_s=np.zeros(2), xdd_d_m_s2=np.zeros(2), f_d_n=np.zeros(2),
                        phase=0, step_index=0, phase_start_s=0.0)
        copy.deepcopy(self.core).step(resting_sample(q), ref)

    def inputs(self, tick: int) -> list[tuple[str, int]]:
        return self.schedule.controller_inputs(tick)

    def process(self, tick: int, values: dict[str, Any]) -> None:
        sample = sample_from_msgs(values["joint_states"], values["foot_wrench"], tick_ns=self.tick_ns)
        command, estimate = self.core.step(sample, reference_from_msg(values["reference"], self.tick_ns))
        command = TorqueCommandSignal(tick=command.tick, tau_d_n_m=self.finite_or_zero(command.tau_d_n_m))
        self.pub_tau.publish(torque_command_to_msg(command, self.tick_ns))
        self.pub_theta.publish(parameter_estimate_to_msg(estimate, self.tick_ns))

    def safe_state(self) -> str:
        return "zero torque command, no adaptation"

    def safe_output(self, tick: int, values: dict[str, Any]) -> None:
        self.pub_tau.publish(torque_command_to_msg(TorqueCommandSignal(tick=tick, tau_d_n_m=np.zeros(2)), self.tick_ns))

    def _realtime_step(self) -> None:
        self.realtime_step(("joint_states", "foot_wrench", "reference"))

    def extra_diagnostics(self) -> dict[str, str]:
        return {"theta_hat": " ".join(f"{v:.4f}" for v in self.core.theta_hat)}


def main(argv: list[str] | None = None) -> int:
    """Console entry point ``sapleg-controller``."""
    return run_node(ControllerNode, argv)


if __name__ == "__main__":
    sys.exit(main())
