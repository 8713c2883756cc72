"""Benchmark of the plant backends: ``sapleg bench backends --runs N --scenario NAME``.

In one process, alternating run by run (so a slow phase of the machine hits all alike): the numba
reference run (the compiled loop), the numba plant stepped as the nodes step it (simulate_blocks) and
the MuJoCo plant (simulate_blocks: the compiled loop holds the numba plant's kernels), and the quadruped
(four legs on MuJoCo, config/robot/quadruped_trot.yaml, the same simulated time: its compiled tick, and
its blocks stepped one call at a time). Prints each one's median
wall time and real-time factor, and the ratios to the compiled numba run.
"""

from __future__ import annotations

import argparse
import os
import statistics

__all__ = ["main"]


def main(argv: list[str] | None = None, prog: str | None = None) -> int:
    """Print the medians, real-time factors and ratios of the three ways to run a scenario."""
    parser = argparse.ArgumentParser(prog=prog, description=__doc__)
    parser.add_argument("--runs", type=int, default=5, help="runs of each (default 5)")
    parser.add_argument("--scenario", default="stage12")
    parser.add_argument("--duration", type=float, default=8.0, help="simulated time per run in s (default 8)")
    parser.add_argument("--robot", default="quadruped_trot", help="the robot scenario (config/robot/)")
    args = parser.parse_args(argv)
    if args.runs < 1:
        parser.error(f"--runs must be >= 1, got {args.runs}")
    if not args.duration > 0.0:
        parser.error(f"--duration must be > 0 s, got {args.duration:g}")
    from sap_leg.core.config import load_scenario, with_settings
    from sap_leg.core.config.robot import load_robot_scenario
    from sap_leg.core.quadruped import simulate_quadruped, simulate_quadruped_blocks
    from sap_leg.core.reference_run import simulate, simulate_blocks, warm_up

    numba = with_settings(load_scenario(args.scenario), ["plant.backend=numba"])
    mujoco = with_settings(numba, ["plant.backend=mujoco"])
    warm_up(numba)
    robot = load_robot_scenario(args.robot)
    simulate(scenario=mujoco, duration_s=0.01)  # MuJoCo's import and model compile outside the timing
    simulate_quadruped(robot, 0.01)
    variants = {
        "numba, compiled loop": lambda: simulate(scenario=numba, duration_s=args.duration).wall_s,
        "numba, blocks stepped": lambda: simulate_blocks(scenario=numba, duration_s=args.duration).wall_s,
        "mujoco, blocks stepped": lambda: simulate(scenario=mujoco, duration_s=args.duration).wall_s,
        f"quadruped ({args.robot})": lambda: simulate_quadruped(robot, args.duration).wall_s,
        "quadruped, blocks stepped": lambda: simulate_quadruped_blocks(robot, args.duration).wall_s,
    }
    walls: dict[str, list[float]] = {name: [] for name in variants}
    for _ in range(args.runs):
        for name, run in variants.items():
            walls[name].append(run())
    print(
        f"plant backends, '{args.scenario}' {args.duration:g} s simulated, {args.runs} runs each (alternating), "
        f"{os.cpu_count()} cores"
    )
    base = statistics.median(walls["numba, compiled loop"])
    for name, values in walls.items():
        median = statistics.median(values)
        print(
            f"  {name:26s} median {median:7.3f} s  ({args.duration / median:7.1f}x real time, "
            f"{median / base:6.1f} x the compiled numba run); runs " + " ".join(f"{v:.3f}" for v in values)
        )
    return 0
