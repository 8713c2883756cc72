"""A foreign rclpy node that publishes into the graph (test/integration/test_closed_graph.py).

    python intruder.py TOPIC RATE_HZ DURATION_S [NAMESPACE [READERS [DURABILITY [VICTIM]]]]

It is no part of the graph: node /intruder, plausible messages on NAMESPACE/TOPIC (torque_command 30 N m,
reference far from the gait's, valve_currents 18 mA), each stamped with the newest sample it has heard
on joint_states (on a control tick for the commands and references), as a careful intruder would: stamp
checks alone would let them through. Prints
"intruding" when it starts publishing (once READERS subscriptions, default 1, have matched its writer)
and "done N" with the count it published; then it stays, silent, until SIGINT or SIGTERM (a participant
that leaves disturbs a realtime graph for 10-30 ms by itself: the test keeps that out of its run). Its
writer is reliable with a history deeper than all it sends, so every reader that has matched it gets
every message; DURABILITY (volatile, the default, or transient_local) as the graph's readers need it
(a lockstep graph's readers are transient-local and match no volatile writer). With VICTIM (a node's full
name, /sap/leg/controller) it first publishes, uncounted, until VICTIM's /diagnostics count a dropped
message: its reader has matched this writer (the writer's side can match a second or more before the
reader's does on a loaded machine), so every counted message goes to a matched reader; it prints
"warmup M" with what it sent before.
"""

from __future__ import annotations

import sys
import time

import rclpy
from rclpy.executors import ExternalShutdownException
from builtin_interfaces.msg import Time
from diagnostic_msgs.msg import DiagnosticArray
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
    victim = sys.argv[7] if len(sys.argv) > 7 else None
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
    seen = {"dropped": 0}

    def on_diagnostics(array: DiagnosticArray) -> None:
        for status in array.status:
            if status.name == victim:
                values = {v.key: v.value for v in status.values}
                seen["dropped"] = max(seen["dropped"], int(values.get("intruder_messages", "0")))

    if victim is not None:
        node.create_subscription(DiagnosticArray, "/diagnostics", on_diagnostics, 10)
    deadline = time.monotonic() + 30.0
    while stamp["now"] is None and time.monotonic() < deadline:  # the graph found
        rclpy.spin_once(node, timeout_sec=0.05)
    if stamp["now"] is None:
        print(f"intruder.py: no joint_states on {namespace} within 30 s", file=sys.stderr)
        return 1
    while pub.get_subscription_count() < readers and time.monotonic() < deadline:  # and its readers matched
        rclpy.spin_once(node, timeout_sec=0.05)
    print("intruding", flush=True)

    def publish_for(seconds: float, until: object = None) -> int:
        """Publish at rate_hz for ``seconds`` (or until ``until()``); the count sent."""
        sent, start = 0, time.monotonic()
        while time.monotonic() - start < seconds and not (until is not None and until()):  # type: ignore[operator]
            rclpy.spin_once(node, timeout_sec=0.0)
            msg.header.stamp = stamp["now"]
            pub.publish(msg)
            sent += 1
            time.sleep(max(0.0, start + sent / rate_hz - time.monotonic()))
        return sent

    if victim is not None:
        warmup = publish_for(10.0, lambda: seen["dropped"] > 0)
        if seen["dropped"] == 0:
            print(f"intruder.py: {victim} reported no dropped message within 10 s", file=sys.stderr)
            return 1
        print(f"warmup {warmup}", flush=True)
    print(f"done {publish_for(duration_s)}", flush=True)
    try:
        while True:  # silent until stopped; reliable delivery of what is still unacknowledged goes on
            rclpy.spin_once(node, timeout_sec=0.2)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    return 0


if __name__ == "__main__":
    sys.exit(main())
