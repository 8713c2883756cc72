"""A recording of the quadruped's graph read back as a robot run (``sapleg analyze`` of a bag whose
recorder stored robot=quadruped): each leg's trace from its namespace (sap_leg.tools.bag.trace, the bench's
decoding, /sap/lf ...) and the body's from body/odometry and body/support, as the in-process robot's
(sap_leg.core.quadruped.QuadrupedResult), so that the same metrics and figures come out of both."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from sap_leg.core.config.robot import LEGS, RobotScenario
from sap_leg.core.quadruped import QuadrupedResult
from sap_leg.core.wiring import ROBOT_NAMESPACE
from sap_leg.tools.bag.trace import BagError, latest_at, trace_from_bag

__all__ = ["robot_result_from_bag"]


def robot_result_from_bag(bag: Path, scenario: RobotScenario) -> QuadrupedResult:
    """The robot run ``bag`` recorded: every leg's trace and the body's (t, height, pitch as the odometry
    gives them; each leg's force reference as its F_d; force_sum of the legs' raw readings).

    Raises:
        BagError: an unreadable bag, a leg's topics missing, or no odometry for every tick.
    """
    from rosbags.rosbag2 import Reader

    from sap_leg.core.plant_quadruped import pitch_of_quaternion
    from sap_leg.tools.bag.schemas import typestore

    legs = {}
    wall = 0.0
    for leg in LEGS:
        found = trace_from_bag(bag, scenario.leg, namespace=f"{ROBOT_NAMESPACE}/{leg}")
        legs[leg], wall = found.trace, max(wall, found.wall_s)
    t = legs[LEGS[0]]["t"]
    tick_ns = int(round(scenario.leg.schedule.tick_s * 1e9))
    store = typestore()
    pose: dict[int, tuple[float, float]] = {}
    support: dict[int, tuple[np.ndarray, np.ndarray]] = {}
    odometry, flags = f"{ROBOT_NAMESPACE}/body/odometry", f"{ROBOT_NAMESPACE}/body/support"
    with Reader(bag) as reader:
        conns = [c for c in reader.connections if c.topic in (odometry, flags)]
        for conn, _, raw in reader.messages(connections=conns):
            msg = store.deserialize_cdr(raw, conn.msgtype)
            tick = (msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec + tick_ns // 2) // tick_ns
            if conn.topic == flags:
                support[int(tick)] = (np.asarray(msg.carrying, dtype=bool), np.asarray(msg.holding, dtype=bool))
                continue
            q = msg.pose.pose.orientation
            pose[int(tick)] = (float(msg.pose.pose.position.z), pitch_of_quaternion(float(q.y), float(q.w)))
    ticks = np.rint(t / scenario.leg.schedule.tick_s).astype(np.int64)
    missing = [int(k) for k in ticks if int(k) not in pose]
    if missing:
        raise BagError(
            f"{bag}: no {ROBOT_NAMESPACE}/body/odometry for {len(missing)} of {ticks.size} ticks "
            f"(first: {missing[0]}); record the robot's graph with launch_graph.sh --robot quadruped --record"
        )
    height = np.array([pose[int(k)][0] for k in ticks])
    pitch = np.array([pose[int(k)][1] for k in ticks])
    body = {
        "t": t,
        "height": height,
        "pitch": pitch,
        "forces": np.column_stack([legs[leg]["F_d"][:, 1] for leg in LEGS]),
        "force_sum": np.sum([legs[leg]["F_raw"][:, 1] for leg in LEGS], axis=0),
    }
    if support:  # each tick holds the flags of the latest control tick at or before it, as the trace does
        start = (np.ones(len(LEGS), dtype=bool), np.zeros(len(LEGS), dtype=bool))  # none yet: the level's start
        held = [start if h is None else h for h in latest_at(support, ticks)]
        body["carrying"] = np.array([c for c, _ in held])
        body["holding"] = np.array([h for _, h in held])
    return QuadrupedResult(legs, body, wall)
