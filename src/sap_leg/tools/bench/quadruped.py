"""Benchmark of the quadruped in process: ``sapleg bench quadruped [--scenario S] [--duration 8] [--runs 3]``.

Times :func:`sap_leg.core.quadruped.simulate_quadruped` (what ``sapleg simulate --scenario quadruped_trot``
runs, without writing its outputs) against ``mujoco.mj_step`` alone on the same MJCF, the same number of
steps from the same start (the robot's physics: the floor of the in-process robot), the two alternating in
one process, and prints each run, the medians and their ratio (issue 34's guard: <= 1.3).
"""

from __future__ import annotations

import argparse
import statistics
import time

__all__ = ["main"]


def main(argv: list[str] | None = None, prog: str | None = None) -> int:
    """Print both walls per run, their medians and the ratio."""
    parser = argparse.ArgumentParser(prog=prog, description=__doc__.split("\n\n")[0])
    parser.add_argument("--scenario", default="quadruped_trot", help="a robot scenario (config/robot/)")
    parser.add_argument("--duration", type=float, default=8.0, help="simulated time a run (s)")
    parser.add_argument("--runs", type=int, default=3, help="runs of each, alternating")
    args = parser.parse_args(argv)
    if not args.duration > 0.0 or args.runs < 1:
        parser.error("--duration must be > 0 s and --runs >= 1")
    import mujoco

    from sap_leg.core.config.robot import load_robot_scenario
    from sap_leg.core.quadruped import _robot_blocks, simulate_quadruped

    scenario = load_robot_scenario(args.scenario)
    simulate_quadruped(scenario, 0.1)  # its kernels compiled before it is timed

    def physics_only() -> tuple[float, int]:
        _, ticks, _, plant, _ = _robot_blocks(scenario, args.duration)
        steps = ticks * plant.substeps
        m, d, step = plant.model, plant.data, mujoco.mj_step
        start = time.perf_counter()
        for _ in range(steps):
            step(m, d)
        return time.perf_counter() - start, steps

    robot, physics = [], []
    steps = 0
    for _ in range(args.runs):
        start = time.perf_counter()
        simulate_quadruped(scenario, args.duration)
        robot.append(time.perf_counter() - start)
        wall, steps = physics_only()
        physics.append(wall)
    ratios = [r / p for r, p in zip(robot, physics)]
    print(f"quadruped '{scenario.name}' in process, {args.duration:g} s simulated, {steps} MuJoCo steps a run")
    for i, (r, p) in enumerate(zip(robot, physics)):
        print(f"  run {i + 1}: simulate_quadruped {r:.3f} s, mj_step alone {p:.3f} s, ratio {r / p:.2f}")
    print(
        f"median: simulate_quadruped {statistics.median(robot):.3f} s, "
        f"mj_step alone {statistics.median(physics):.3f} s, ratio {statistics.median(ratios):.2f} (guard <= 1.3)"
    )
    return 0
