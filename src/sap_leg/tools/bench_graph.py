"""Benchmark of the node graph: ``python -m sap_leg.tools.bench_graph`` (scripts/bench_graph.sh).

Prints, from one run each: lockstep real-time factor (8 s of graph time / wall of the run, start-up
excluded) and the start-up time; realtime achieved rate per topic (messages computed from samples
stamped in the run, per second), p50/p99 period error and share of late periods (> 2x nominal) per
node, p50/p99 sensor-to-current latency (plant: publish of a sample -> arrival of the currents
computed from it), CPU per node; both at normal priority and at SCHED_FIFO 20; and the floor measured
the same way: a bare rclpy 1 kHz ping-pong between two processes with the EventsExecutor.
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

__all__ = ["graph_env", "main"]

ROOT = Path(__file__).resolve().parents[3]
NS = "/sap/leg"
PING_PONG = r'''
import sys, time, rclpy
from rclpy.experimental import EventsExecutor
from rclpy.qos import QoSProfile, ReliabilityPolicy
from std_msgs.msg import Header
role, n = sys.argv[1], int(sys.argv[2])
rclpy.init(); node = rclpy.create_node("pp_" + role)
qos = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
ex = EventsExecutor(); ex.add_node(node)
if role == "echo":
    pub = node.create_publisher(Header, "pong", qos)
    node.create_subscription(Header, "ping", pub.publish, qos)
    t0 = time.time()
    while time.time() - t0 < 60: ex.spin_once(timeout_sec=0.1)
else:
    pub = node.create_publisher(Header, "ping", qos)
    rtt, sent = [], {}
    def back(msg):
        rtt.append(time.perf_counter() - sent.pop(msg.frame_id))
    node.create_subscription(Header, "pong", back, qos)
    while pub.get_subscription_count() < 1 or node.count_publishers("pong") < 1: ex.spin_once(timeout_sec=0.05)
    time.sleep(0.5)
    next_t = time.perf_counter()
    for i in range(n):
        next_t += 0.001
        sent[str(i)] = time.perf_counter(); pub.publish(Header(frame_id=str(i)))
        while time.perf_counter() < next_t: ex.spin_once(timeout_sec=max(0.0, next_t - time.perf_counter()))
    t_end = time.perf_counter() + 0.5
    while time.perf_counter() < t_end: ex.spin_once(timeout_sec=0.05)
    import numpy as np
    r = np.array(rtt) * 1e3
    print(f"{len(r)} {np.percentile(r, 50):.3f} {np.percentile(r, 99):.3f}")
'''


def graph_env(domain: int) -> dict[str, str]:
    """The environment of a benchmark graph: its own domain, discovery kept on this machine."""
    env = dict(os.environ)
    env["ROS_DOMAIN_ID"] = str(domain)
    env["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    return env


def _launch(work: Path, mode: str, duration: float, domain: int, rt_priority: int) -> tuple[dict, Path, float]:
    from sap_leg.tools.graph_summary import read_summaries

    run_dir, bag = work / f"{mode}-{rt_priority}", work / f"{mode}-{rt_priority}-bag"
    start = time.monotonic()
    subprocess.run(["bash", str(ROOT / "scripts" / "launch_graph.sh"), "--scenario", "stage12", "--mode", mode,
                    "--duration", str(duration), "--record", str(bag), "--run-dir", str(run_dir), "--rt-priority", str(rt_priority)],
                   env=graph_env(domain), check=True, stdout=subprocess.DEVNULL)
    return read_summaries(run_dir / "logs"), bag, time.monotonic() - start


def _topic_rates(bag: Path, duration: float) -> dict[str, float]:
    from rosbags.rosbag2 import Reader

    from sap_leg.tools.schemas import typestore

    store = typestore()
    horizon = int((duration - 0.1) * 1e9)
    rates = {}
    with Reader(bag) as reader:
        for conn in reader.connections:
            if not conn.topic.startswith(NS):
                continue
            stamps = [
                (m := store.deserialize_cdr(raw, conn.msgtype)).header.stamp.sec * 10**9 + m.header.stamp.nanosec
                for _, _, raw in reader.messages(connections=[conn])
            ]
            rates[conn.topic[len(NS) + 1:]] = float(np.count_nonzero(np.array(stamps) < horizon)) / (horizon / 1e9)
    return rates


def _ping_pong(domain: int, n: int = 5000) -> tuple[float, float]:
    env = graph_env(domain)
    echo = subprocess.Popen([sys.executable, "-c", PING_PONG, "echo", str(n)], env=env)
    try:
        out = subprocess.run([sys.executable, "-c", PING_PONG, "ping", str(n)], env=env, capture_output=True, text=True, check=True, timeout=120)
    finally:
        echo.kill()
        echo.wait()
    _, p50, p99 = out.stdout.split()
    return float(p50), float(p99)


def main(argv: list[str] | None = None) -> int:
    """Run the benchmark and print its figures."""
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--lockstep-duration", type=float, default=8.0)
    parser.add_argument("--realtime-duration", type=float, default=10.0)
    parser.add_argument("--domain", type=int, default=77)
    args = parser.parse_args(argv)
    nominal = {"joint_states": 1000.0, "foot_wrench": 1000.0, "actuator_state": 1000.0, "contact": 1000.0, "valve_currents": 1000.0,
               "torque_command": 1000.0 / 3, "reference": 1000.0 / 3, "ground_estimate": 1000.0 / 3, "parameter_estimate": 1000.0 / 3}
    print(f"graph benchmark on {os.cpu_count()} cores, scenario stage12")
    with tempfile.TemporaryDirectory(prefix="sapleg-bench-") as tmp:
        work = Path(tmp)
        s, _, total = _launch(work, "lockstep", args.lockstep_duration, args.domain, 0)
        plant = s["plant"]
        print(f"\nlockstep, {args.lockstep_duration:g} s of graph time, recorded:")
        print(f"  run wall {plant['run_wall_s']:.2f} s -> real-time factor {args.lockstep_duration / plant['run_wall_s']:.2f}x "
              f"(start-up excluded); plant start-up to first tick {plant['startup_s']:.2f} s; whole launch_graph.sh {total:.1f} s")
        print(f"  sensor-to-current round trip per tick: p50 {1e3 * plant['latency_p50_s']:.3f} ms, p99 {1e3 * plant['latency_p99_s']:.3f} ms")
        for prio in (0, 20):
            s, bag, _ = _launch(work, "realtime", args.realtime_duration, args.domain, prio)
            rates = _topic_rates(bag, args.realtime_duration)
            label = "normal priority" if prio == 0 else f"SCHED_FIFO {prio}"
            print(f"\nrealtime, {args.realtime_duration:g} s, recorded, nodes at {label}:")
            print("  topic rates (Hz, error vs nominal): " + ", ".join(
                f"{t} {rates[t]:.1f} ({100 * (rates[t] / nominal[t] - 1):+.1f}%)" for t in nominal if t in rates))
            print(f"  {'node':<12}{'rate Hz':>9}{'per.err p50 ms':>15}{'p99 ms':>8}{'late %':>8}{'overruns':>9}{'CPU %':>7}")
            for node in ("plant", "valve_loop", "controller", "coordinator"):
                n = s[node]
                print(f"  {node:<12}{n['rate_hz']:>9.1f}{1e3 * n['period_err_p50_s']:>15.3f}{1e3 * n['period_err_p99_s']:>8.3f}"
                      f"{100 * n['late_fraction']:>8.2f}{n['overruns']:>9}{100 * n['cpu_s'] / n['alive_s']:>7.1f}")
            print(f"  sensor-to-current latency (plant): p50 {1e3 * s['plant']['latency_p50_s']:.3f} ms, p99 {1e3 * s['plant']['latency_p99_s']:.3f} ms")
    p50, p99 = _ping_pong(args.domain)
    print(f"\nfloor: bare rclpy 1 kHz ping-pong between two processes (EventsExecutor): round trip p50 {p50:.3f} ms, p99 {p99:.3f} ms")
    return 0


if __name__ == "__main__":
    sys.exit(main())
