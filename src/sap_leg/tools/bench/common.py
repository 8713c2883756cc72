"""What the benchmarks share: the command line of scripts/launch_graph.sh for a stage12 run, its start up
to "graph connected", the environment of a benchmark graph (its own domain, discovery on this machine),
and a topic of its recording read back."""

from __future__ import annotations

import os
import subprocess
from pathlib import Path
from typing import Any

import numpy as np

__all__ = ["graph_env", "launch_graph_command", "read_topic", "start_graph"]


def launch_graph_command(
    root: Path,
    mode: str,
    duration_s: float,
    run_dir: Path,
    *,
    bag: Path | None = None,
    rt_priority: int | None = None,
    extra: tuple[str, ...] | list[str] = (),
    scenario: str = "stage12",
) -> list[str]:
    """``root``'s launch_graph.sh running ``scenario`` in ``mode`` for ``duration_s`` (s) into ``run_dir``,
    recording ``bag`` when given, its nodes at SCHED_FIFO ``rt_priority`` when given, then ``extra``."""
    cmd = ["bash", str(root / "scripts" / "launch_graph.sh"), "--scenario", scenario, "--mode", mode]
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


def start_graph(cmd: list[str], env: dict[str, str]) -> tuple[subprocess.Popen[str], dict[str, int]]:
    """``cmd`` (a :func:`launch_graph_command`) in its own session, stdout and stderr piped, read up to
    "graph connected": the process and the pid of each node it started.

    Raises:
        RuntimeError: it ended before the graph connected.
    """
    from sap_leg.tools.graph.launch_output import read_until_connected

    proc = subprocess.Popen(
        cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env, start_new_session=True
    )
    assert proc.stdout is not None and proc.stderr is not None
    pids = read_until_connected(proc.stdout)
    if "plant" not in pids and "graph" not in pids:
        proc.kill()
        raise RuntimeError(f"launch_graph.sh did not connect: {' '.join(cmd)}")
    return proc, pids


def read_topic(bag: Path, topic: str) -> tuple[np.ndarray, np.ndarray, list[Any]]:
    """The recorder's receive times (s), the header stamps (s) and the decoded messages of ``topic``."""
    from sap_leg.tools.bag.schemas import typestore
    from sap_leg.tools.bag.trace import open_bag

    store = typestore()
    reader = open_bag(bag)
    try:
        conns = [c for c in reader.connections if c.topic == topic]
        rows = [(t, store.deserialize_cdr(raw, c.msgtype)) for c, t, raw in reader.messages(connections=conns)]
    finally:
        reader.close()
    return (
        np.array([t for t, _ in rows]) / 1e9,
        np.array([m.header.stamp.sec + m.header.stamp.nanosec * 1e-9 for _, m in rows]),
        [m for _, m in rows],
    )
