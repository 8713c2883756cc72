"""Benchmark of the node graph: ``sapleg bench graph`` (scripts/bench_graph.sh).

One run measures every variant the same way, one after the other on this machine (compare them within
the run: the machine's speed drifts by 10% and more between runs):

- realtime stage12, ``--duration`` s, recorded by launch_graph.sh, at normal priority and at SCHED_FIFO 20
  (``--priorities``): rates by receive time, samples answered once, sample -> current latency, all-zero
  (safe-state) currents (sap_leg.tools.bag.timing); CPU of every process launch_graph started, sampled
  from /proc between 2 s and 10 s after the graph connected (as shared/checks/cpu_of.py), and in the same
  window each process's time runnable but waiting for a CPU (schedstat) and the hypervisor's steal; the bag
  analysed (``sapleg analyze``): pos_rms_free and force_err_last against the reference run's.
- lockstep stage12 8 s, recorded: launch_graph.sh wall (start-up included), the run's wall, the largest
  difference of the recorded joint_states from the reference run's q.
- variants: ``--before REV`` (the graph of a git revision in a temporary worktree, this venv: the
  design before the change), one process per node (the default), the four nodes in one process
  (``--composed``).
- floors, measured the same way: a bare rclpy 1 kHz ping-pong between two processes (round trip), and
  the messaging floor of one process per node (sap_leg.tools.bench.floor: the graph's messages and
  wake-ups with no work in them).
- a tool joining a normal-priority realtime graph five times (``topic echo``, per variant but the
  composed one): the largest gap in the recorded joint_states near each join.
- tools beside a normal-priority realtime graph: ``topic hz``, ``topic echo --once``, a second
  ``bag record`` (messages missing by their stamps).
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from sap_leg.resources import checkout_root
from sap_leg.core.config import load_scenario
from sap_leg.core.wiring import topic, viewer_period_ticks
from sap_leg.procstat import cpu_s as _cpu_s, per_second, run_queue_wait_s, stolen_s
from sap_leg.tools.bench.common import graph_env, launch_graph_command

__all__ = ["graph_env", "main"]

ROOT = checkout_root()
PING_PONG = r"""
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
"""


@dataclass
class Variant:
    """A way to bring the graph up: ``root``'s launch_graph.sh with ``args``, Python code from ``pythonpath``."""

    name: str
    root: Path
    args: list[str] = field(default_factory=list)
    pythonpath: str | None = None
    scenario: str = "stage12"


def _launch(
    variant: Variant, mode: str, duration: float, rt: int, work: Path, domain: int, *, cpu_window: bool
) -> dict[str, Any]:
    """Run launch_graph.sh once, recorded; its wall time, the processes' steady CPU (cores), the bag."""
    from sap_leg.tools.graph.launch_output import read_until_connected

    tag = f"{variant.name}-{mode}-{rt}"
    n = 0
    while (work / f"{tag}-{n}-run").exists():  # --runs N: each launch a directory and a bag of its own
        n += 1
    tag = f"{tag}-{n}"
    run_dir, bag = work / f"{tag}-run", work / f"{tag}-bag"
    env = graph_env(domain, {"PYTHONPATH": variant.pythonpath} if variant.pythonpath else None)
    cmd = launch_graph_command(
        variant.root, mode, duration, run_dir, bag=bag, rt_priority=rt, extra=variant.args, scenario=variant.scenario
    )
    start = time.monotonic()
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env)
    stdout, stderr = proc.stdout, proc.stderr
    assert stdout is not None and stderr is not None
    pids = read_until_connected(stdout)
    connected = time.monotonic()
    rest: list[str] = []
    errs: list[str] = []
    readers = [
        threading.Thread(target=lambda: rest.extend(stdout), daemon=True),  # one reader per pipe,
        threading.Thread(target=lambda: errs.extend(stderr), daemon=True),
    ]  # neither fills up
    for reader in readers:
        reader.start()
    cores: dict[str, float] = {}
    waiting: dict[str, float] = {}
    stolen = float("nan")
    if cpu_window:
        time.sleep(max(0.0, connected + 2.0 - time.monotonic()))
        first, t0 = {n: _cpu_s(p) for n, p in pids.items()}, time.monotonic()
        waited, stolen0 = {n: run_queue_wait_s(p) for n, p in pids.items()}, stolen_s()
        time.sleep(min(8.0, max(1.0, duration - 4.0)))
        last, t1 = {n: _cpu_s(p) for n, p in pids.items()}, time.monotonic()
        waited_last, stolen1 = {n: run_queue_wait_s(p) for n, p in pids.items()}, stolen_s()
        cores, waiting = per_second(first, last, t1 - t0), per_second(waited, waited_last, t1 - t0)
        stolen = (stolen1 - stolen0) / (t1 - t0)
    proc.wait(timeout=duration * 4 + 120)
    for reader in readers:
        reader.join(timeout=10)
    err = "".join(errs)
    if proc.returncode != 0:
        raise RuntimeError(f"{tag}: launch_graph exit {proc.returncode}: {err.strip().splitlines()[-3:]}")
    return {
        "wall_s": time.monotonic() - start,
        "cores": cores,
        "waiting": waiting,
        "stolen": stolen,
        "bag": bag,
        "run_dir": run_dir,
    }


def _analysis(bag: Path, work: Path, variant: Variant) -> dict[str, float]:
    """``sapleg analyze`` of a variant's bag, by the variant's own code (its messages are its own)."""
    out = work / (bag.name + "-analysis")
    subprocess.run(
        [sys.executable, "-m", "sap_leg.tools.cli", "analyze", str(bag), "--out", str(out)],
        check=True,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
        env=graph_env(0, {"PYTHONPATH": variant.pythonpath} if variant.pythonpath else None),
    )
    metrics = json.loads((out / "metrics.json").read_text())
    nan = float("nan")  # a metric the run gives no window for is null in metrics.json
    pos, force = metrics.get("pos_rms_free_m"), metrics.get("force_err_last_N")
    return {"pos_rms_free_mm": nan if pos is None else 1e3 * pos, "force_err_last_n": nan if force is None else force}


def _reference_metrics(duration_s: float) -> dict[str, Any]:
    from sap_leg.core.config import load_scenario
    from sap_leg.core.metrics import scenario_metrics
    from sap_leg.core.reference_run import simulate

    scenario = load_scenario("stage12")
    result = simulate(scenario=scenario, duration_s=duration_s)
    m = scenario_metrics(result.trace, scenario, duration_s=duration_s, wall_s=result.wall_s)
    return {
        "pos_rms_free_mm": 1e3 * m["pos_rms_free_m"],
        "force_err_last_n": m["force_err_last_N"],
        "q": result.trace["q"],
    }


def _realtime_row(variant: Variant, rt: int, args: argparse.Namespace, work: Path) -> dict[str, Any]:
    from sap_leg.tools.bag.timing import realtime_figures
    from sap_leg.tools.graph.summary import written_verdict

    run = _launch(variant, "realtime", args.duration, rt, work, args.domain, cpu_window=True)
    figures = realtime_figures(run["bag"], args.duration)
    # the run's own verdict (None: a revision measured with --before that wrote none)
    verdict = written_verdict(run["run_dir"])
    return {"run": run, "figures": figures, "analysis": _analysis(run["bag"], work, variant), "verdict": verdict}


def _lockstep_row(variant: Variant, work: Path, args: argparse.Namespace, q_ref: np.ndarray) -> dict[str, Any]:
    from rosbags.rosbag2 import Reader

    from sap_leg.nodes import wire
    from sap_leg.tools.graph.summary import read_summaries

    run = _launch(variant, "lockstep", 8.0, 0, work, args.domain, cpu_window=False)
    q: dict[int, tuple[float, float]] = {}
    with Reader(run["bag"]) as reader:
        conns = [c for c in reader.connections if c.topic == "/sap/leg/joint_states"]
        for _, _, raw in reader.messages(connections=conns):
            values = wire.JOINT_STATE.decode(raw)
            if values is not None:
                q[wire.tick_of_bytes(raw, 1_000_000)] = values[2:4]
    recorded = np.array([q[k] for k in sorted(q)])
    diff = float(np.max(np.abs(recorded - q_ref))) if recorded.shape == q_ref.shape else float("inf")
    plant = read_summaries(run["run_dir"] / "logs").get("plant", {})
    return {"wall_s": run["wall_s"], "run_wall_s": plant.get("run_wall_s"), "max_dq": diff, "ticks": len(q)}


def _ping_pong(domain: int, n: int = 5000) -> tuple[float, float]:
    env = graph_env(domain)
    echo = subprocess.Popen([sys.executable, "-c", PING_PONG, "echo", str(n)], env=env)
    try:
        out = subprocess.run(
            [sys.executable, "-c", PING_PONG, "ping", str(n)],
            env=env,
            capture_output=True,
            text=True,
            check=True,
            timeout=120,
        )
    finally:
        echo.kill()
        echo.wait()
    _, p50, p99 = out.stdout.split()
    return float(p50), float(p99)


def _tools_beside(args: argparse.Namespace, work: Path) -> dict[str, Any]:
    """topic hz, topic echo --once and a second recorder beside a normal-priority realtime graph."""
    from sap_leg.tools.graph.launch_output import read_until_connected

    env = graph_env(args.domain)
    duration = 20.0
    proc = subprocess.Popen(
        launch_graph_command(ROOT, "realtime", duration, work / "beside-run", bag=work / "beside-bag"),
        stdout=subprocess.PIPE,
        stderr=subprocess.DEVNULL,
        text=True,
        env=env,
    )
    assert proc.stdout is not None
    read_until_connected(proc.stdout)
    sapleg = [sys.executable, "-m", "sap_leg.tools.cli"]
    recorder = subprocess.Popen(
        [*sapleg, "bag", "record", "-o", str(work / "second-bag"), "-e", "^/sap/leg/"],
        env=env,
        stdout=subprocess.PIPE,
        text=True,
    )
    hz = subprocess.run(
        [*sapleg, "topic", "hz", "/sap/leg/joint_states", "--duration", "6", "--window", "3000"],
        env=env,
        capture_output=True,
        text=True,
        timeout=60,
    )
    started = time.monotonic()
    echo = subprocess.run(
        [*sapleg, "topic", "echo", "/sap/leg/reference", "--once"], env=env, capture_output=True, text=True, timeout=60
    )
    echo_s = time.monotonic() - started
    proc.wait(timeout=duration + 60)
    recorder.send_signal(2)
    log, _ = recorder.communicate(timeout=60)
    rates = [float(line.split(":")[1]) for line in hz.stdout.splitlines() if line.startswith("average rate:")]
    # the plant publishes its four topics at every tick: a gap in their stamps is a message lost (the
    # others have gaps of their own, e.g. no parameter_estimate while the controller is in its safe state)
    plant_topics = [f"/sap/leg/{t}:" for t in ("joint_states", "foot_wrench", "actuator_state", "contact")]
    missing = sum(
        int(line.split("(")[1].split()[0])
        for line in log.splitlines()
        if "missing by their stamps" in line and any(t in line for t in plant_topics)
    )
    total = sum(int(line.split(": ")[1].split()[0]) for line in log.splitlines() if line.startswith("[record]   "))
    return {
        "hz": rates[-1] if rates else float("nan"),
        "echo_ok": echo.returncode == 0 and "phase:" in echo.stdout,
        "echo_s": echo_s,
        "recorded": total,
        "missing": missing,
    }


def _joins(variant: Variant, args: argparse.Namespace, work: Path, joins: int = 5) -> dict[str, Any]:
    """``joins`` times, a ``sapleg topic echo`` of valve_currents joins a normal-priority realtime graph
    for 2 s (then leaves; 1 s between): the largest gap in the recorded joint_states within 3 s of each
    join (the plant's samples stop when its process stalls), the largest elsewhere, and the safe-state
    periods the valve loop counted."""
    from rosbags.rosbag2 import Reader

    from sap_leg.tools.graph.summary import read_summaries
    from sap_leg.tools.graph.launch_output import read_until_connected

    tag = f"{variant.name}-joins"
    bag, run_dir = work / f"{tag}-bag", work / f"{tag}-run"
    env = graph_env(args.domain, {"PYTHONPATH": variant.pythonpath} if variant.pythonpath else None)
    duration = 3.0 + 3.5 * joins + 2.0
    proc = subprocess.Popen(
        launch_graph_command(variant.root, "realtime", duration, run_dir, bag=bag, extra=variant.args),
        stdout=subprocess.PIPE,
        stderr=subprocess.DEVNULL,
        text=True,
        env=env,
    )
    out = proc.stdout
    assert out is not None
    read_until_connected(out)
    drain = threading.Thread(target=lambda: out.read(), daemon=True)
    drain.start()
    tool_env = graph_env(args.domain)  # a tool as a user starts it: sapleg's own default discovery
    tool_env.pop("ROS_AUTOMATIC_DISCOVERY_RANGE")
    time.sleep(3.0)  # a benchmark: let the graph run before the first join
    starts = []
    for _ in range(joins):
        starts.append(time.time())
        echo = subprocess.Popen(
            [sys.executable, "-m", "sap_leg.tools.cli", "topic", "echo", "/sap/leg/valve_currents"],
            env=tool_env,
            stdout=subprocess.DEVNULL,
            stderr=subprocess.DEVNULL,
        )
        time.sleep(2.0)
        echo.send_signal(2)
        echo.wait(timeout=30)
        time.sleep(1.5)
    proc.wait(timeout=duration * 4 + 120)
    drain.join(timeout=10)
    with Reader(bag) as reader:
        conns = [c for c in reader.connections if c.topic == "/sap/leg/joint_states"]
        received = np.array([t for _, t, _ in reader.messages(connections=conns)], dtype=np.float64) * 1e-9
    gaps, at = np.diff(received), received[:-1]
    near = np.zeros(len(gaps), dtype=bool)
    per_join = []
    for start in starts:
        inside = (at >= start) & (at < start + 3.0)
        near |= inside
        per_join.append(float(gaps[inside].max()) if inside.any() else float("nan"))
    settled = at > received[0] + 2.0
    summaries = read_summaries(run_dir / "logs")
    return {
        "per_join_ms": [1e3 * g for g in per_join],
        "elsewhere_ms": 1e3 * float(gaps[settled & ~near].max()),
        "valve_stale": summaries.get("valve_loop", {}).get("stale_inputs"),
        "valve_rejected": summaries.get("valve_loop", {}).get("rejected_messages"),
    }


def _before_variant(rev: str, work: Path) -> Variant:
    """The graph of git revision ``rev``, in a worktree that uses this venv (its own Python code first)."""
    tree = work / "before"
    subprocess.run(
        ["git", "-C", str(ROOT), "worktree", "add", "--detach", str(tree), rev], check=True, capture_output=True
    )
    (tree / ".venv").symlink_to(ROOT / ".venv")
    env = graph_env(0, {"PYTHONPATH": str(tree / "src")})
    subprocess.run(
        [
            sys.executable,
            "-c",
            "from sap_leg.core.config import load_scenario; from sap_leg.core.reference_run import warm_up; "
            "warm_up(load_scenario('stage12'))",
        ],
        env=env,
        check=True,
    )  # its numba kernels compiled before it is timed
    return Variant(f"before ({rev})", tree, pythonpath=str(tree / "src"))


def _print_realtime(rows: list[tuple[str, int, dict[str, Any]]], reference: dict[str, float]) -> None:
    print(
        "\nrealtime stage12, recorded; targets: rates within 1% of nominal, >= 99.5% answered, <= 0.5% twice, "
        "latency p99 <= 1.0 ms "
        f"(p50 <= 0.5), no all-zero currents, graph + recorder <= 0.8 core; reference run pos_rms_free "
        f"{reference['pos_rms_free_mm']:.2f} mm, force_err_last {reference['force_err_last_n']:.2f} N"
    )
    head = (
        f"  {'variant':<24}{'priority':>9}{'js Hz':>8}{'vc Hz':>8}{'tc Hz':>7}{'ref Hz':>7}{'answered':>9}{'twice':>7}"
        f"{'lat p50':>8}{'p99 ms':>7}{'zeros':>6}{'cores':>6}{'pos mm':>7}{'F_err N':>8}{'held':>6}  CPU per process"
    )
    print(head)
    for name, rt, row in rows:
        f, a, cores = row["figures"], row["analysis"], row["run"]["cores"]
        r = f.rates_hz
        print(
            f"  {name:<24}{'normal' if rt == 0 else f'FIFO {rt}':>9}"
            f"{r.get('joint_states', 0):>8.1f}{r.get('valve_currents', 0):>8.1f}"
            f"{r.get('torque_command', 0):>7.1f}{r.get('reference', 0):>7.1f}"
            f"{100 * f.answered:>8.2f}%{100 * f.answered_twice:>6.2f}%"
            f"{f.latency_ms[0]:>8.2f}{f.latency_ms[1]:>7.2f}{f.zero_currents:>6}{sum(cores.values()):>6.2f}{a['pos_rms_free_mm']:>7.2f}"
            f"{a['force_err_last_n']:>8.2f}{_HELD[_held(row)]:>6}  "
            + ", ".join(f"{n} {c:.2f}" for n, c in cores.items())
        )
        if row["run"]["waiting"]:
            print(f"  {'':<24}{_waiting_line(row['run'])}")
    judged = [held for _, _, row in rows if (held := _held(row)) is not None]
    print(f"  realtime held (each run's verdict, config/realtime.yaml): {sum(judged)} of {len(judged)} runs")
    for name, rt, row in rows:
        if _held(row) is False:
            print(f"    not held, {name} {'normal' if rt == 0 else f'FIFO {rt}'}: " + "; ".join(row["verdict"].reasons))


def _waiting_line(run: dict[str, Any]) -> str:
    """The CPU window's contention: each process's time runnable but waiting for a CPU, and the time the
    hypervisor stole, both per second of the window."""
    waiting = run["waiting"]
    return (
        f"waiting for a CPU {sum(waiting.values()):.2f} s/s ("
        + ", ".join(f"{n} {w:.2f}" for n, w in waiting.items())
        + f"); stolen by the hypervisor {run['stolen']:.3f} s/s"
    )


def _held(row: dict[str, Any]) -> bool | None:
    """A realtime row's verdict: held or not (None: a revision before the verdict)."""
    return None if row["verdict"] is None else row["verdict"].held


_HELD = {True: "yes", False: "NO", None: "n/a"}
"""The held column."""


def _variants(args: argparse.Namespace, work: Path) -> list[Variant]:
    """The graphs measured: one process per node, composed, and with ``--before`` that revision's first."""
    variants = [Variant("one process per node", ROOT), Variant("composed (--composed)", ROOT, ["--composed"])]
    if args.before:
        variants.insert(0, _before_variant(args.before, work))
    return variants


def _lockstep_line(name: str, row: dict[str, Any]) -> str:
    return (
        f"  {name:<24} launch_graph.sh {row['wall_s']:.2f} s, run {row['run_wall_s']:.2f} s, {row['ticks']} ticks, "
        f"max |q - q_ref| {row['max_dq']:.3g} rad"
    )


def _remove_worktree(work: Path) -> None:
    """Remove the ``--before`` revision's temporary worktree."""
    subprocess.run(
        ["git", "-C", str(ROOT), "worktree", "remove", "--force", str(work / "before")],
        check=False,
        capture_output=True,
    )


def _lockstep_only(args: argparse.Namespace) -> int:
    """``--lockstep-only``: the whole launch_graph.sh of 8 s of stage12 lockstep, recorded, --runs times per
    variant (interleaved, so that the machine's drift falls on all alike), each with its run's wall, and
    the medians."""
    q_ref = _reference_metrics(8.0)["q"]
    print(f"lockstep stage12 8 s, recorded, {args.runs} runs a variant; target: launch_graph.sh <= 10 s with start-up")
    with tempfile.TemporaryDirectory(prefix="sapleg-bench-") as tmp:
        work = Path(tmp)
        variants = _variants(args, work)
        rows: dict[str, list[dict[str, Any]]] = {v.name: [] for v in variants}
        try:
            for i in range(args.runs):
                for v in variants:
                    (work / f"run{i}").mkdir(exist_ok=True)
                    row = _lockstep_row(v, work / f"run{i}", args, q_ref)  # each run its own bag
                    rows[v.name].append(row)
                    print(_lockstep_line(v.name, row), flush=True)
        finally:
            if args.before:
                _remove_worktree(work)
    print("  medians:")
    for name, mine in rows.items():
        print(
            f"  {name:<24} launch_graph.sh {statistics.median(r['wall_s'] for r in mine):.2f} s, run "
            f"{statistics.median(r['run_wall_s'] for r in mine):.2f} s, max |q - q_ref| "
            f"{max(r['max_dq'] for r in mine):.3g} rad"
        )
    return 0


def main(argv: list[str] | None = None, prog: str | None = None) -> int:
    """Run the benchmark and print its figures."""
    parser = argparse.ArgumentParser(prog=prog, description=__doc__.split("\n\n")[0])
    parser.add_argument("--duration", type=float, default=14.0, help="realtime run length (s of graph time)")
    parser.add_argument(
        "--before",
        metavar="REV",
        help="also measure the graph of this git revision (e.g. the commit before the change)",
    )
    parser.add_argument(
        "--priorities", default="0,20", help="realtime priorities to run: 0 (normal) and/or SCHED_FIFO levels"
    )
    parser.add_argument("--runs", type=int, default=1, help="realtime runs of each variant and priority")
    parser.add_argument("--no-tools", action="store_true", help="skip the tools-beside-the-graph measurement")
    parser.add_argument(
        "--lockstep-only",
        action="store_true",
        help="only the lockstep launches, --runs times each variant, with their medians (about 10 s a launch)",
    )
    parser.add_argument("--domain", type=int, default=77)
    args = parser.parse_args(argv)
    if args.lockstep_only:
        return _lockstep_only(args)
    priorities = [int(p) for p in args.priorities.split(",")]
    print(f"graph benchmark on {os.cpu_count()} cores, scenario stage12")
    reference = _reference_metrics(args.duration)
    q_ref = _reference_metrics(8.0)["q"]
    with tempfile.TemporaryDirectory(prefix="sapleg-bench-") as tmp:
        work = Path(tmp)
        variants = _variants(args, work)
        try:
            rows = [
                (v.name, rt, _realtime_row(v, rt, args, work))
                for _ in range(args.runs)
                for v in variants
                for rt in priorities
            ]
            _print_realtime(rows, reference)
            if args.runs > 1:
                print("  medians:")
                for v in variants:
                    for rt in priorities:
                        mine = [row for name, p, row in rows if name == v.name and p == rt]
                        cores = statistics.median(sum(r["run"]["cores"].values()) for r in mine)
                        p99 = statistics.median(r["figures"].latency_ms[1] for r in mine)
                        zeros = statistics.median(r["figures"].zero_currents for r in mine)
                        waiting = statistics.median(sum(r["run"]["waiting"].values()) for r in mine)
                        print(
                            f"  {v.name:<24}{'normal' if rt == 0 else f'FIFO {rt}':>9}  cores {cores:.2f}, "
                            f"latency p99 {p99:.2f} ms, zeros {zeros:g}, waiting for a CPU {waiting:.2f} s/s"
                        )
            print(
                "\nlockstep stage12 8 s, recorded; target: launch_graph.sh <= 10 s with start-up, equal to the "
                "reference run"
            )
            for v in variants:
                row = _lockstep_row(v, work, args, q_ref)
                print(_lockstep_line(v.name, row))
            # the composed graph is one process on the same transport: not measured again
            joined = [] if args.no_tools else [(v, _joins(v, args, work)) for v in variants if not v.args]
        finally:
            if args.before:
                _remove_worktree(work)
        p50, p99 = _ping_pong(args.domain)
        from sap_leg.tools.bench.floor import measure as floor_of

        floor = floor_of(args.domain)
        print(
            "\nfloor: bare rclpy 1 kHz ping-pong between two processes (EventsExecutor): round trip p50 "
            f"{p50:.3f} ms, p99 {p99:.3f} ms"
        )
        print(
            f"floor: the graph's messages and wake-ups with no work, one process per node (sap_leg.tools.bench.floor): "
            f"{sum(floor.values()):.2f} cores (" + ", ".join(f"{n} {c:.2f}" for n, c in floor.items()) + ")"
        )
        if not args.no_tools:
            print(
                "\na tool joins a normal-priority realtime graph 5 times (sapleg topic echo, 2 s each): "
                "largest gap in the "
                "recorded joint_states within 3 s of each join"
            )
            for v, j in joined:
                print(
                    f"  {v.name:<24} joins: "
                    + ", ".join(f"{g:.1f}" for g in j["per_join_ms"])
                    + f" ms; elsewhere at most "
                    f"{j['elsewhere_ms']:.1f} ms; valve loop safe-state periods {j['valve_stale']}, rejected "
                    f"{j['valve_rejected']}"
                )
            t = _tools_beside(args, work)
            stage12 = load_scenario("stage12")
            nominal = topic("joint_states").rate_hz(
                stage12.schedule.tick_s,
                stage12.schedule.control_period_ticks,
                stage12.graph.diagnostics_period_s,
                viewer_period_ticks(stage12.graph.tf_period_s, stage12.schedule.tick_s),
            )
            print(
                f"\ntools beside a normal-priority realtime graph (one process per node): topic hz {t['hz']:.1f} Hz "
                f"({100 * (t['hz'] / nominal - 1):+.2f}% of its {nominal:g} Hz, target within 2%); topic echo "
                f"--once {'answered' if t['echo_ok'] else 'FAILED'} "
                f"in {t['echo_s']:.1f} s; a second bag record: {t['recorded']} messages, {t['missing']} of the "
                "plant's missing by their stamps"
            )
    return 0
