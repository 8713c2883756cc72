"""A foreign rclpy node that publishes into the graph (test/integration/test_closed_graph.py).

    python intruder.py TOPIC RATE_HZ DURATION_S [NAMESPACE [READERS [DURABILITY]]]

It is no part of the graph: node /intruder, plausible messages on NAMESPACE/TOPIC (torque_command 30 N m,
reference far from the gait's, valve_currents 18 mA), each stamped with the newest sample it has heard
on joint_states (on a control tick for the commands and references), as a careful intruder would: stamp
checks alone would let them through. Prints
"intruding" when it starts publishing (once READERS subscriptions, default 1, have matched its writer)
and "done N" with the count it published; then it stays, silent, until SIGINT or SIGTERM (a participant
that leaves disturbs a realtime graph for 10-30 ms by itself: the test keeps that out of its run). Its
writer is reliable with a history deeper than all it sends, so every reader that has matched it gets
every message; DURABILITY (volatile, the default, or transient_local) as the graph's readers need it
(a lockstep graph's readers are transient-local and match no volatile writer).
"""

from __future__ import annotations

import sys
import time

import rclpy
from rclpy.executors import ExternalShutdownException
from builtin_interfaces.msg import Time
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from sap_leg_interfaces.msg import Reference, TorqueCommand, ValveCurrents
from sensor_msgs.msg import JointState


def _message(topic: str):  # noqa: ANN202 - a generated message class
    if topic == "torque_command":
        return TorqueCommand(torque=[30.0, 30.0])
    if topic == "reference":
        return Reference(position=[0.10, -0.35], phase=Reference.PHASE_SWING)
    if topic == "valve_currents":
        return ValveCurrents(current=[0.018, 0.018])
    raise SystemExit(f"intruder.py: no message for topic {topic!r}")


def main() -> int:
    topic, rate_hz, duration_s = sys.argv[1], float(sys.argv[2]), float(sys.argv[3])
    namespace = sys.argv[4] if len(sys.argv) > 4 else "/sap/leg"
    readers = int(sys.argv[5]) if len(sys.argv) > 5 else 1
    durable = len(sys.argv) > 6 and sys.argv[6] == "transient_local"
    rclpy.init()
    node = rclpy.create_node("intruder")
    msg = _message(topic)
    pub = node.create_publisher(
        type(msg),
        f"{namespace}/{topic}",
        QoSProfile(
            depth=int(rate_hz * duration_s) + 100,
            reliability=ReliabilityPolicy.RELIABLE,
            durability=DurabilityPolicy.TRANSIENT_LOCAL if durable else DurabilityPolicy.VOLATILE,
        ),
    )
    stamp = {"now": None}

    control = topic in ("torque_command", "reference")  # consumed at control ticks only: stamp on one (h = 3 ms)

    def on_sample(sample: JointState) -> None:
        tick = (sample.header.stamp.sec * 1_000_000_000 + sample.header.stamp.nanosec + 500_000) // 1_000_000
        if control:
            tick -= tick % 3
        stamp["now"] = Time(sec=tick // 1000, nanosec=(tick % 1000) * 1_000_000)

    node.create_subscription(
        JointState,
        f"{namespace}/joint_states",
        on_sample,
        QoSProfile(depth=1, reliability=ReliabilityPolicy.BEST_EFFORT),
    )
    deadline = time.monotonic() + 30.0
    while stamp["now"] is None and time.monotonic() < deadline:  # the graph found
        rclpy.spin_once(node, timeout_sec=0.05)
    while pub.get_subscription_count() < readers and time.monotonic() < deadline:  # and its readers matched
        rclpy.spin_once(node, timeout_sec=0.05)
    print("intruding", flush=True)
    sent, start = 0, time.monotonic()
    while time.monotonic() - start < duration_s:
        rclpy.spin_once(node, timeout_sec=0.0)
        msg.header.stamp = stamp["now"]
        pub.publish(msg)
        sent += 1
        time.sleep(max(0.0, start + sent / rate_hz - time.monotonic()))
    print(f"done {sent}", flush=True)
    try:
        while True:  # silent until stopped; reliable delivery of what is still unacknowledged goes on
            rclpy.spin_once(node, timeout_sec=0.2)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    return 0


if __name__ == "__main__":
    sys.exit(main())
