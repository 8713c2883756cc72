"""The quadruped's gait coordinator node (Fig. 6's upper level for four legs): the body level
(sap_leg.core.quadruped.BodyLevel: the gait, the stance legs' share of the weight and of the trunk's
height and pitch correction) and each leg's trajectory generator and stage II estimator, every h = 3 ms.

In namespace /sap it consumes each leg's leg_state (lf/leg_state: /sap/lf/leg_state, 333 Hz) and the
trunk's body/odometry; it publishes each leg's reference and ground_estimate, in that leg's
namespace, which its controller reads as the bench's controller reads the bench's coordinator, and
body/support (which legs carry, which hold: for the recorder and the tools). Each control tick runs
once every leg's sample and the odometry of that tick are in (sap_leg.core.block_runner); in realtime,
with a stale input it publishes nothing and adapts nothing (the legs' controllers, their references
growing old, command zero torque).
"""

from __future__ import annotations

import copy
from typing import Any

import numpy as np

from sap_leg.core.config import ConfigError, CoordinatorParams, PlantParams, live_fields
from sap_leg.core.config.robot import LEGS, RobotParams
from sap_leg.core.leg import inverse_kinematics
from sap_leg.core.plant_quadruped import BodyState, body_of_odometry
from sap_leg.core.quadruped import BodyLevel, weight_of
from sap_leg.core.wiring import ROBOT_GRAPH
from sap_leg.nodes import wire
from sap_leg.nodes.base import resting_sample
from sap_leg.nodes.runner import run_node
from sap_leg.nodes.sample_driven import SampleDrivenNode

__all__ = ["GaitCoordinatorNode", "main"]


class GaitCoordinatorNode(SampleDrivenNode):
    """The robot's coordinator: gait, force shares and every leg's stage II."""

    block = "coordinator"
    safe_publishes = False  # its safe state publishes no reference

    def __init__(self, cli_args: list[str] | None = None) -> None:
        super().__init__(
            "coordinator",
            [CoordinatorParams, RobotParams, PlantParams],
            cli_args=cli_args,
            prefixes={RobotParams: "body.", PlantParams: "plant."},
        )
        if self.graph.robot != "quadruped":
            raise ConfigError(
                f"the gait coordinator runs in the quadruped's graph, not graph.robot = {self.graph.robot}"
            )
        self.params, self.robot, plant = self.blocks
        # the weight the body level carries: the configured masses (its model of the robot)
        gap = ROBOT_GRAPH.reentry_gap_s("coordinator", self.safety)  # as the bench's coordinator node
        self.level = BodyLevel(self.robot, self.params, weight_of(plant, self.robot), self.schedule, gap)
        warm = copy.deepcopy(self.level)
        q = inverse_kinematics(np.array(self.params.initial_foot_position_m), warm.coordinators[0].geom)
        warm.step([resting_sample(q) for _ in LEGS], BodyState(self.robot.trunk_height_m, 0.0, 0.0, 0.0))
        self.send_ref = {leg: self.sender(self.advertise(f"{leg}/reference")) for leg in LEGS}
        self.send_ground = {leg: self.sender(self.advertise(f"{leg}/ground_estimate")) for leg in LEGS}
        self.send_support = self.sender(self.advertise("body/support"))
        self.status_message = "running"

    def process(self, tick: int, values: dict[str, Any]) -> None:
        samples = [wire.leg_state_sample(tick, values[f"{leg}/leg_state"]) for leg in LEGS]
        body = BodyState(*body_of_odometry(*wire.odometry_of(values["body/odometry"])))
        for leg, (ref, ground) in zip(LEGS, self.level.step(samples, body)):
            self.send_ref[leg](wire.encode_reference(ref, self.tick_ns))
            self.publish_for_tools(self.send_ground[leg], wire.encode_ground_estimate(ground, self.tick_ns))
        carrying, holding = self.level.support_flags()
        self.publish_for_tools(self.send_support, wire.encode_body_support(tick, carrying, holding, self.tick_ns))

    def retune(self, block: CoordinatorParams) -> None:
        """A live change of the legs' coordinator block: every leg's coordinator takes its live values
        (each keeps its own start, which the gait gave it)."""
        import dataclasses

        live = live_fields(CoordinatorParams)
        self.params = block
        for coordinator in self.level.coordinators:
            coordinator.retune(dataclasses.replace(coordinator.params, **{f: getattr(block, f) for f in live}))

    def safe_state(self) -> str:
        return "no reference published to any leg, no stage II adaptation"

    def safe_output(self, tick: int) -> None:
        return

    def extra_diagnostics(self) -> dict[str, str]:
        return {
            **super().extra_diagnostics(),
            **{f"{leg}_y_e_hat_m": f"{c.height_hat:.5f}" for leg, c in zip(LEGS, self.level.coordinators)},
            "forces_n": " ".join(f"{f:.2f}" for f in self.level.forces_n),
        }


def main(argv: list[str] | None = None) -> int:
    """Console entry point ``sapleg-gait-coordinator``."""
    return run_node(GaitCoordinatorNode, argv)
