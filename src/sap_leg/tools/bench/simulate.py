"""Benchmark of the reference run: ``sapleg bench simulate --runs N --scenario NAME``.

Times the compiled loop (sap_leg.core.reference_run.simulate) and, in the same process, the block
objects stepped one call at a time (simulate_blocks, the nodes' path), checks that both give the same
trace bit for bit, and prints the medians, the real-time factor and the ratio of the two.
"""

from __future__ import annotations

import argparse
import os
import statistics

import numpy as np

__all__ = ["main"]


def main(argv: list[str] | None = None, prog: str | None = None) -> int:
    """Print per-run and median wall times, real-time factors and the compiled / blocks ratio."""
    parser = argparse.ArgumentParser(prog=prog, description=__doc__)
    parser.add_argument("--runs", type=int, default=9)
    parser.add_argument("--block-runs", type=int, default=3, help="runs of the block path (slow)")
    parser.add_argument("--scenario", default="stage12")
    parser.add_argument("--duration", type=float, default=8.0)
    args = parser.parse_args(argv)
    from sap_leg.core.config import load_scenario
    from sap_leg.core.metrics import scenario_metrics
    from sap_leg.core.reference_run import simulate, simulate_blocks, warm_up

    scenario = load_scenario(args.scenario)
    warm_up(scenario)
    runs = [simulate(scenario=scenario, duration_s=args.duration) for _ in range(args.runs)]
    blocks = [simulate_blocks(scenario=scenario, duration_s=args.duration) for _ in range(args.block_runs)]
    same = all(np.array_equal(runs[0].trace[k], blocks[0].trace[k]) for k in runs[0].trace)
    walls = [r.wall_s for r in runs]
    median = statistics.median(walls)
    block_median = statistics.median(r.wall_s for r in blocks)
    metrics = scenario_metrics(runs[0].trace, scenario, duration_s=args.duration, wall_s=median)
    print(f"reference run '{scenario.name}', {args.duration:g} s simulated, {args.runs} runs, {os.cpu_count()} cores")
    print("wall per run (s): " + " ".join(f"{w:.3f}" for w in walls))
    print(
        f"median wall {median:.3f} s (min {min(walls):.3f}, max {max(walls):.3f}); "
        f"real-time factor {args.duration / median:.1f}x; {median / args.duration:.3f} of simulated time"
    )
    print(
        f"blocks stepped as the nodes step them: median {block_median:.3f} s over {args.block_runs} runs; "
        f"compiled / blocks = {median / block_median:.2f}; traces {'identical' if same else 'DIFFER'}"
    )
    print(
        f"metrics: force_err_last {metrics['force_err_last_N']:.4f} N, pos_rms_free {metrics['pos_rms_free_m']:.6f} m, "
        f"current_peak {metrics['current_peak_A']:.6f} A"
    )
    return 0 if same else 1
