"""What the closed graph's checks cost per message (``scripts/bench_checks.sh``): in one process, N
joint_states of the graph's own layout published and taken back, each step timed on its own:

- take: rclpy's raw ``take_message`` (no publisher gid) against rcl's own take through ctypes with the
  gid (sap_leg.nodes.transport), warm, N messages each;
- the publisher filter (sap_leg.core.sources) on taken messages of the owner and of an intruder;
- the stamp check (sap_leg.core.stamps): graph clock and realtime rule.

Prints microseconds per message, medians of the rounds. The graph's nodes take ~3-6 messages per tick.
"""

from __future__ import annotations

import argparse
import statistics
import time

__all__ = ["main"]


def main(argv: list[str] | None = None, prog: str | None = None) -> int:
    parser = argparse.ArgumentParser(prog=prog, description=__doc__.split("\n\n")[0])
    parser.add_argument("--messages", type=int, default=2000, help="messages per round (default 2000)")
    parser.add_argument("--rounds", type=int, default=7, help="rounds; medians are printed (default 7)")
    args = parser.parse_args(argv)

    import rclpy
    from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy
    from rclpy.qos import QoSProfile
    from sensor_msgs.msg import JointState

    from sap_leg.core.sources import SourceFilter
    from sap_leg.core.stamps import SampleClock
    from sap_leg.nodes import wire
    from sap_leg.nodes.transport import _RclTake

    rclpy.init()
    node = rclpy.create_node("bench_checks")
    n = args.messages
    qos = QoSProfile(depth=n)
    pub = node.create_publisher(JointState, "bench_checks", qos)
    with node.handle:
        sub = _rclpy.Subscription(node.handle, JointState, "bench_checks", qos.get_c_qos_profile())
    data = wire.JOINT_STATE.encode(0, 0, 0.1, 1.4, 0.0, 0.0, 0.0, 0.0)
    rcl_take = _RclTake()
    deadline = time.monotonic() + 10.0
    while pub.get_subscription_count() == 0 and time.monotonic() < deadline:
        time.sleep(0.01)

    def fill() -> None:
        for _ in range(n):
            pub.publish(data)
        time.sleep(0.2)  # delivery within the process; not part of any timing

    def timed(fn) -> float:  # noqa: ANN001 - a drain function
        fill()
        t0 = time.perf_counter()
        taken = fn()
        dt = time.perf_counter() - t0
        assert taken == n, f"took {taken} of {n}"
        return dt / n * 1e6

    def rclpy_drain() -> int:
        count = 0
        while sub.take_message(JointState, True) is not None:
            count += 1
        return count

    address = sub.pointer

    def ctypes_drain() -> int:
        count = 0
        while rcl_take.take(address) is not None:
            count += 1
        return count

    results: dict[str, list[float]] = {
        "take, rclpy (no gid)": [],
        "take, rcl via ctypes (gid)": [],
        "publisher filter, owner": [],
        "publisher filter, intruder": [],
        "stamp check": [],
    }
    owner, foreign = b"o" * 16, b"f" * 16
    expected = {"joint_states": "/sap/leg/plant"}
    for _ in range(args.rounds):
        results["take, rclpy (no gid)"].append(timed(rclpy_drain))
        results["take, rcl via ctypes (gid)"].append(timed(ctypes_drain))
        for label, gid in (("publisher filter, owner", owner), ("publisher filter, intruder", foreign)):
            sources = SourceFilter(expected, lambda _t: [(owner, "/sap/leg/plant"), (foreign, "/intruder")])
            sources.sort([("joint_states", data, 0.0, gid)], 0.0)  # judged once, as in a run
            batch = [("joint_states", data, 0.0, gid)] * n
            t0 = time.perf_counter()
            sources.sort(batch, 0.0)
            results[label].append((time.perf_counter() - t0) / n * 1e6)
        clock = SampleClock(0.001)
        t0 = time.perf_counter()
        for k in range(n):  # as a consumer does for each joint_states: note it, then judge it
            arrival = 1.0 + k * 0.001
            clock.note(k, arrival)
            clock.problem(k, arrival, 0.010)
        results["stamp check"].append((time.perf_counter() - t0) / n * 1e6)
    rcl_take.destroy()
    node.destroy_node()
    rclpy.shutdown()
    print(f"per message, median of {args.rounds} rounds of {n} (us):")
    for label, values in results.items():
        print(f"  {label:<30} {statistics.median(values):6.2f}")
    extra = statistics.median(results["take, rcl via ctypes (gid)"]) - statistics.median(
        results["take, rclpy (no gid)"]
    )
    checks = extra + statistics.median(results["publisher filter, owner"]) + statistics.median(results["stamp check"])
    print(f"  {'closed graph (take extra + filter + stamp)':<30} {checks:6.2f}")
    return 0
