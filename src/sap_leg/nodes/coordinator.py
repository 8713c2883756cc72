"""The coordinator node (Fig. 6, upper level): references x_d, F_d and stage II, every h = 3 ms.

Consumes joint_states and foot_wrench; publishes reference and ground_estimate.
lockstep: on each control tick, once that tick's joint_states and foot_wrench have arrived.
realtime: on a 333.3 Hz wall-clock timer, from the latest sample; with a stale sample (sensor_timeout_s)
it publishes nothing and does not adapt (the controller, its reference growing old, commands zero torque).
"""

from __future__ import annotations

import copy
import sys
from typing import Any

import numpy as np
from geometry_msgs.msg import WrenchStamped
from sap_leg_interfaces.msg import GroundEstimate, Reference
from sensor_msgs.msg import JointState

from sap_leg.core.config import CoordinatorParams
from sap_leg.core.coordinator import Coordinator
from sap_leg.core.leg import inverse_kinematics
from sap_leg.nodes.base import LegNode, resting_sample, run_node
from sap_leg.nodes.conversions import ground_estimate_to_msg, reference_to_msg, sample_from_msgs

__all__ = ["CoordinatorNode", "main"]


class CoordinatorNode(LegNode):
    """Gait, force profile and ground estimation."""

    def __init__(self) -> None:
        super().__init__(
            "coordinator", [CoordinatorParams], loop_every="control",
            watched={"joint_states": "sensor_timeout_s", "foot_wrench": "sensor_timeout_s"},
        )
        (self.params,) = self.blocks
        self.core = Coordinator(self.params, self.schedule.control_period_s, self.schedule.tick_s)
        copy.deepcopy(self.core).step(resting_sample(inverse_kinematics(np.array(self.params.initial_foot_position_m), self.core.geom)))
        self.pub_ref = self.create_publisher(Reference, "reference", self.qos)
        self.pub_ground = self.create_publisher(GroundEstimate, "ground_estimate", self.qos)
        for topic, kind in (("joint_states", JointState), ("foot_wrench", WrenchStamped)):
            self.create_subscription(kind, topic, self.receiver(topic), self.qos)
        if not self.lockstep:
            self.start_realtime_loop(self.schedule.control_period_s, self._realtime_step)
        self.status_message = "running"

    def inputs(self, tick: int) -> list[tuple[str, int]]:
        return self.schedule.coordinator_inputs(tick)

    def process(self, tick: int, values: dict[str, Any]) -> None:
        sample = sample_from_msgs(values["joint_states"], values["foot_wrench"], tick_ns=self.tick_ns)
        ref, ground = self.core.step(sample)
        self.pub_ref.publish(reference_to_msg(ref, self.tick_ns))
        self.pub_ground.publish(ground_estimate_to_msg(ground, self.tick_ns))

    def safe_state(self) -> str:
        return "no reference published, no stage II adaptation"

    def safe_output(self, tick: int, values: dict[str, Any]) -> None:
        return

    def _realtime_step(self) -> None:
        self.realtime_step(("joint_states", "foot_wrench"))

    def extra_diagnostics(self) -> dict[str, str]:
        return {"K_e_hat_n_per_m": f"{self.core.stiffness_hat:.1f}", "y_e_hat_m": f"{self.core.height_hat:.5f}"}


def main(argv: list[str] | None = None) -> int:
    """Console entry point ``sapleg-coordinator``."""
    return run_node(CoordinatorNode, argv)


if __name__ == "__main__":
    sys.exit(main())
