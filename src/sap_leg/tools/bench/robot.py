"""Benchmark of the quadruped's graph: ``sapleg bench robot`` (scripts/bench_robot.sh).

The whole ``launch_graph.sh --robot quadruped`` of 8 s of quadruped_trot in lockstep, recorded, start-up
included, ``--runs`` times for each process layout (10 processes, one per leg stack, one), interleaved
so that the machine's drift falls on all alike: its wall time, the run's (the plant's, from the graph connected
to the last tick), the ticks recorded and each leg's joint_states against the in-process robot
(sap_leg.core.quadruped.simulate_quadruped); then the medians. Goals (issue 21): 10 processes <= 40 s,
``--composed`` <= 12 s.
"""

from __future__ import annotations

import argparse
import statistics
import tempfile
from pathlib import Path
from typing import Any

import numpy as np

from sap_leg.resources import checkout_root
from sap_leg.tools.bench.graph import Variant, _launch

__all__ = ["main"]

DURATION_S = 8.0
"""Graph time of each launch (s): the issue's 8 s trot."""


def _row(variant: Variant, work: Path, domain: int, reference: dict[str, np.ndarray]) -> dict[str, Any]:
    from rosbags.rosbag2 import Reader

    from sap_leg.nodes import wire
    from sap_leg.tools.graph.summary import read_summaries

    run = _launch(variant, "lockstep", DURATION_S, 0, work, domain, cpu_window=False)
    worst, ticks = 0.0, []
    with Reader(run["bag"]) as reader:
        for leg, q_ref in reference.items():
            q: dict[int, tuple[float, float]] = {}
            conns = [c for c in reader.connections if c.topic == f"/sap/{leg}/joint_states"]
            for _, _, raw in reader.messages(connections=conns):
                values = wire.JOINT_STATE.decode(raw)
                if values is not None:
                    q[wire.tick_of_bytes(raw, 1_000_000)] = values[2:4]
            recorded = np.array([q[k] for k in sorted(q)])
            ticks.append(len(q))
            worst = max(worst, float(np.max(np.abs(recorded - q_ref))) if recorded.shape == q_ref.shape else np.inf)
    plant = read_summaries(run["run_dir"] / "logs").get("plant", {})
    return {"wall_s": run["wall_s"], "run_wall_s": plant.get("run_wall_s"), "max_dq": worst, "ticks": min(ticks)}


def main(argv: list[str] | None = None, prog: str | None = None) -> int:
    """Run the benchmark and print its figures."""
    parser = argparse.ArgumentParser(prog=prog, description=__doc__.split("\n\n")[0])
    parser.add_argument("--runs", type=int, default=3, help="launches of each layout (default 3)")
    parser.add_argument("--domain", type=int, default=79)
    args = parser.parse_args(argv)
    if args.runs < 1:
        parser.error(f"--runs must be >= 1, got {args.runs}")
    from sap_leg.core.config.robot import LEGS, load_robot_scenario
    from sap_leg.core.quadruped import simulate_quadruped

    result = simulate_quadruped(load_robot_scenario("quadruped_trot"), DURATION_S)
    reference = {leg: result.legs[leg]["q"] for leg in LEGS}
    root, robot = checkout_root(), ["--robot", "quadruped"]
    variants = [
        Variant("10 processes", root, robot, scenario="quadruped_trot"),
        Variant("--composed-legs", root, [*robot, "--composed-legs"], scenario="quadruped_trot"),
        Variant("--composed", root, [*robot, "--composed"], scenario="quadruped_trot"),
    ]
    print(
        f"lockstep quadruped_trot {DURATION_S:g} s, recorded, {args.runs} runs a layout; in process: "
        f"{result.wall_s:.2f} s; goals: 10 processes <= 40 s, --composed <= 12 s, start-up included"
    )
    rows: dict[str, list[dict[str, Any]]] = {v.name: [] for v in variants}
    with tempfile.TemporaryDirectory(prefix="sapleg-bench-robot-") as tmp:
        for i in range(args.runs):
            for v in variants:
                work = Path(tmp) / f"run{i}"
                work.mkdir(exist_ok=True)
                row = _row(v, work, args.domain, reference)
                rows[v.name].append(row)
                print(
                    f"  {v.name:<16} launch_graph.sh {row['wall_s']:.2f} s, run {row['run_wall_s']:.2f} s, "
                    f"{row['ticks']} ticks a leg, max |q - q_ref| {row['max_dq']:.3g} rad",
                    flush=True,
                )
    print("  medians:")
    for name, mine in rows.items():
        print(
            f"  {name:<16} launch_graph.sh {statistics.median(r['wall_s'] for r in mine):.2f} s, run "
            f"{statistics.median(r['run_wall_s'] for r in mine):.2f} s, max |q - q_ref| "
            f"{max(r['max_dq'] for r in mine):.3g} rad"
        )
    return 0
