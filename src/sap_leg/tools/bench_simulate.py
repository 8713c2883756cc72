"""Benchmark of the reference run: ``python -m sap_leg.tools.bench_simulate --runs N --scenario NAME``."""

from __future__ import annotations

import argparse
import os
import statistics
import sys

__all__ = ["main"]


def main(argv: list[str] | None = None) -> int:
    """Print per-run and median wall times and real-time factors."""
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--runs", type=int, default=9)
    parser.add_argument("--scenario", default="stage12")
    parser.add_argument("--duration", type=float, default=8.0)
    args = parser.parse_args(argv)
    from sap_leg.core.config import load_scenario
    from sap_leg.core.reference_run import simulate, warm_up

    scenario = load_scenario(args.scenario)
    warm_up(scenario)
    walls = [simulate(scenario=scenario, duration_s=args.duration).wall_s for _ in range(args.runs)]
    median = statistics.median(walls)
    print(f"reference run '{scenario.name}', {args.duration:g} s simulated, {args.runs} runs, {os.cpu_count()} cores")
    print("wall per run (s): " + " ".join(f"{w:.3f}" for w in walls))
    print(f"median wall {median:.3f} s (min {min(walls):.3f}, max {max(walls):.3f}); "
          f"real-time factor {args.duration / median:.1f}x; {median / args.duration:.3f} of simulated time")
    return 0


if __name__ == "__main__":
    sys.exit(main())
