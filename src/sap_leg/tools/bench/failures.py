"""Benchmark of the failure behaviours on a live realtime graph (nodes at SCHED_FIFO when permitted):
``sapleg bench failures [--runs N] [--domain D]``.

Per run: kill -9 of the controller (--keep-going), measured from the recorded bag and the logs: how
long after the controller's last command the valve currents are zero (receive times), how long
launch_graph takes to report the death, then the controller restarted with the line launch_graph
prints: its endpoints up -> first complete inputs (DDS discovery of the running graph), first inputs
-> first command (recorder's receive times). Then a recorder killed with kill -9: how much before the
kill the recovered bag ends. Prints each run and the medians.
"""

from __future__ import annotations

import argparse
import os
import signal
import statistics
import subprocess
import tempfile
import time
from pathlib import Path

import numpy as np

from sap_leg.resources import checkout_root
from sap_leg.tools.bench.common import launch_graph_command, read_topic, start_graph


__all__ = ["main"]

ROOT = checkout_root()


def _launch(
    run_dir: Path, bag: Path, env: dict[str, str], duration_s: float
) -> tuple[subprocess.Popen[str], dict[str, int]]:
    return start_graph(
        launch_graph_command(ROOT, "realtime", duration_s, run_dir, bag=bag, rt_priority=20, extra=["--keep-going"]),
        env,
    )


def _controller_run(work: Path, env: dict[str, str]) -> dict[str, float]:
    run_dir, bag = work / "run", work / "bag"
    proc, pids = _launch(run_dir, bag, env, 16.0)
    time.sleep(3.0)  # a benchmark: let it control for a while
    killed = time.monotonic()
    os.kill(pids["controller"], signal.SIGKILL)
    noticed: float | None = None
    hint: list[str] = []
    assert proc.stderr is not None
    for line in proc.stderr:
        if "died:" in line and "controller" in line:
            noticed = time.monotonic() - killed
        if "restart it with " in line:
            hint = line.split("restart it with ", 1)[1].split()
            break
    if noticed is None or not hint:
        proc.kill()
        raise RuntimeError(
            f"launch_graph.sh did not {'name the killed controller' if noticed is None else 'print the restart line'}; "
            f"see {run_dir / 'logs'}"
        )
    time.sleep(0.5)
    log = work / "controller2.log"
    with log.open("w") as out:
        restarted = subprocess.Popen(
            ["bash", str(ROOT / hint[0]), *hint[1:]],
            stdout=out,
            stderr=subprocess.STDOUT,
            env=env,
            start_new_session=True,
        )
    proc.communicate(timeout=120)
    os.killpg(restarted.pid, signal.SIGINT)
    restarted.wait(timeout=30)
    text = log.read_text()
    up = float(text.split("endpoints up at ")[1].split()[0])
    first_inputs = float(text.split("first inputs at ")[1].split()[0])
    received, stamps, _ = read_topic(bag, "/sap/leg/torque_command")
    gap = int(np.argmax(np.diff(received)))
    i_received, i_stamps, currents = read_topic(bag, "/sap/leg/valve_currents")
    current = np.array([m.current for m in currents])
    zero = (i_stamps > stamps[gap]) & np.all(current == 0.0, axis=1)
    return {
        # by the recorder's receive times: the valve loop answers the tick after the last command's three
        # with its safe output only when its 10 ms watchdog expires (by stamps that reads 3 ms)
        "last command -> zero currents (ms, received)": 1e3 * (i_received[zero].min() - received[gap]),
        "launch_graph notice (ms)": 1e3 * noticed,
        "restart: endpoints up -> first inputs (s)": first_inputs - up,
        "restart: first inputs -> first command (ms)": 1e3 * (received[gap + 1] - first_inputs),
    }


def _recorder_run(work: Path, env: dict[str, str]) -> dict[str, float]:
    from sap_leg.tools.bag.repair import recover

    run_dir, bag = work / "run", work / "bag"
    proc, pids = _launch(run_dir, bag, env, 8.0)
    time.sleep(3.0)
    killed = time.time()
    os.kill(pids["recorder"], signal.SIGKILL)
    proc.communicate(timeout=120)
    found = recover(bag, work / "recovered")
    if found.last_ns is None:
        raise RuntimeError(f"{bag}: nothing recovered after the recorder was killed")
    return {"recorder kill -> end of recovered data (s)": killed - found.last_ns / 1e9}


def main(argv: list[str] | None = None, prog: str | None = None) -> int:
    """Print the figures of each run and their medians."""
    parser = argparse.ArgumentParser(prog=prog, description=__doc__)
    parser.add_argument("--runs", type=int, default=3)
    parser.add_argument("--domain", type=int, default=61)
    args = parser.parse_args(argv)
    env = {**os.environ, "ROS_DOMAIN_ID": str(args.domain), "ROS_AUTOMATIC_DISCOVERY_RANGE": "LOCALHOST"}
    results: dict[str, list[float]] = {}
    with tempfile.TemporaryDirectory(prefix="sapleg-bench-failures-") as tmp:
        for i in range(args.runs):
            for kind, run in (("controller", _controller_run), ("recorder", _recorder_run)):
                work = Path(tmp) / f"{kind}{i}"
                work.mkdir()
                figures = run(work, env)
                print(f"run {i + 1} {kind}: " + "; ".join(f"{k} {v:.3f}" for k, v in figures.items()), flush=True)
                for key, value in figures.items():
                    results.setdefault(key, []).append(value)
    print(f"medians over {args.runs} runs (realtime stage12, SCHED_FIFO 20 when permitted, {os.cpu_count()} cores):")
    for key, values in results.items():
        print(f"  {key}: {statistics.median(values):.3f} (min {min(values):.3f}, max {max(values):.3f})")
    return 0
