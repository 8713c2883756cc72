"""What the benchmarks share: the command line of scripts/launch_graph.sh for a stage12 run, and the
environment of a benchmark graph (its own domain, discovery on this machine)."""

from __future__ import annotations

import os
from pathlib import Path

__all__ = ["graph_env", "launch_graph_command"]


def launch_graph_command(
    root: Path,
    mode: str,
    duration_s: float,
    run_dir: Path,
    *,
    bag: Path | None = None,
    rt_priority: int | None = None,
    extra: tuple[str, ...] | list[str] = (),
) -> list[str]:
    """``root``'s launch_graph.sh running stage12 in ``mode`` for ``duration_s`` (s) into ``run_dir``,
    recording ``bag`` when given, its nodes at SCHED_FIFO ``rt_priority`` when given, then ``extra``."""
    cmd = ["bash", str(root / "scripts" / "launch_graph.sh"), "--scenario", "stage12", "--mode", mode]
    cmd += ["--duration", str(duration_s), "--run-dir", str(run_dir)]
    if bag is not None:
        cmd += ["--record", str(bag)]
    if rt_priority is not None:
        cmd += ["--rt-priority", str(rt_priority)]
    return [*cmd, *extra]


def graph_env(domain: int, extra: dict[str, str] | None = None) -> dict[str, str]:
    """The environment of a benchmark graph: its own domain, discovery kept on this machine."""
    env = dict(os.environ)
    env["ROS_DOMAIN_ID"] = str(domain)
    env["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    env.update(extra or {})
    return env
