"""Benchmark of bag play, replay and the Foxglove server: ``sapleg bench play``.

Records a realtime stage12 run (default 14 s) and a lockstep one (8 s) at normal priority, then prints:
- ``bag play`` of the whole realtime recording at 1x and 2x: messages/s achieved against the
  recording's own (x rate), joint_states' rate as ``sapleg topic hz`` receives it, how late the player
  sent each message against its scaled receive time (p50, p99, max), and the player's CPU;
- ``sapleg replay`` of the 8 s lockstep recording, per node: wall time of the command (process start
  included) and of the tick-by-tick feeding alone, and whether it agreed;
- ``sapleg foxglove`` beside a realtime graph: its CPU (cores) with no client and with a client
  subscribed to every topic of the graph, and the joint_states frames that client got per second;
- ``bag play``'s time to its first message (from its process's start: the interpreter, the imports, the
  ROS start, the matching wait), cold (the page cache dropped first, where this user may) and warm.
"""

from __future__ import annotations

import argparse
import asyncio
import json
import os
import re
import resource
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from sap_leg.resources import checkout_root
from sap_leg.procstat import cpu_s
from sap_leg.tools.bench.common import graph_env, launch_graph_command

__all__ = ["main"]

ROOT = checkout_root()
SAPLEG = [sys.executable, "-m", "sap_leg.tools.cli"]


def _record(work: Path, mode: str, duration: float, domain: int) -> Path:
    bag = work / f"{mode}-bag"
    subprocess.run(
        launch_graph_command(ROOT, mode, duration, work / f"{mode}-run", bag=bag),
        env=graph_env(domain),
        check=True,
        stdout=subprocess.DEVNULL,
    )
    return bag


def _children_cpu_s() -> float:
    usage = resource.getrusage(resource.RUSAGE_CHILDREN)
    return usage.ru_utime + usage.ru_stime


def _bench_play(bag: Path, rate: float, domain: int) -> None:
    from rosbags.rosbag2 import Reader

    with Reader(bag) as reader:
        total, span_s = reader.message_count, (reader.end_time - reader.start_time) / 1e9
    env = graph_env(domain)
    hz = subprocess.Popen(
        [*SAPLEG, "topic", "hz", "/sap/leg/joint_states", "--duration", f"{span_s / rate + 6:.1f}"],
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
        env=env,
    )
    time.sleep(4.0)  # benchmark only: let hz discover before the player starts (a test would wait on output)
    cpu0 = _children_cpu_s()
    start = time.monotonic()
    played = subprocess.run(
        [*SAPLEG, "bag", "play", str(bag), "-r", str(rate)], capture_output=True, text=True, env=env, check=True
    )
    wall = time.monotonic() - start
    cpu = _children_cpu_s() - cpu0
    hz_out, _ = hz.communicate(timeout=60)
    rates = re.findall(r"average rate: ([0-9.]+)", hz_out)
    late = re.search(r"p50 ([0-9.]+) ms, p99 ([0-9.]+) ms, max ([0-9.]+) ms", played.stdout)
    assert late is not None, played.stdout
    sent = int(re.search(r"played (\d+) messages", played.stdout).group(1))  # type: ignore[union-attr]
    print(
        f"bag play -r {rate:g}: {sent}/{total} messages in {wall:.2f} s wall (process start included): "
        f"{sent / wall:.0f} msg/s against the recording's {total / span_s:.0f} x {rate:g} = "
        f"{total / span_s * rate:.0f}; "
        f"joint_states received at {float(rates[-1]) if rates else float('nan'):.1f} Hz (topic hz); "
        f"sent late by p50 {late.group(1)} ms, p99 {late.group(2)} ms, max {late.group(3)} ms; "
        f"player CPU {cpu / wall:.2f} cores"
    )


def _bench_replay(bag: Path, work: Path, domain: int) -> None:
    for node in ("controller", "valve_loop", "coordinator"):
        out = work / f"replay-{node}"
        start = time.monotonic()
        result = subprocess.run(
            [*SAPLEG, "replay", str(bag), "--node", node, "--out", str(out)],
            capture_output=True,
            text=True,
            env=graph_env(domain),
            check=False,
        )
        wall = time.monotonic() - start
        report = json.loads((out / "replay.json").read_text())
        print(
            f"replay --node {node} of the 8 s lockstep bag: {wall:.2f} s wall (process and node start "
            "included), feeding "
            f"{report['wall_s']:.2f} s for {report['ticks']['runs']} runs "
            f"({1e3 * report['wall_s'] / report['ticks']['runs']:.3f} ms a run); "
            f"exit {result.returncode}, agree {report['agree']}"
        )


def _cpu_of(pid: int) -> float:
    """The Foxglove server's CPU time so far (s); it must be alive."""
    cpu = cpu_s(pid)
    if cpu is None:
        raise RuntimeError(f"the Foxglove server (pid {pid}) is gone")
    return cpu


async def _subscribe_all(url: str, seconds: float) -> dict[str, int]:
    import websockets

    counts: dict[str, int] = {}
    from websockets.typing import Subprotocol

    async with websockets.connect(url, subprotocols=[Subprotocol("foxglove.sdk.v1")], max_size=None) as ws:
        channels: dict[int, str] = {}
        deadline = time.monotonic() + 5.0
        while time.monotonic() < deadline:
            try:
                raw = await asyncio.wait_for(ws.recv(), 0.5)
            except asyncio.TimeoutError:
                continue
            if isinstance(raw, str) and json.loads(raw).get("op") == "advertise":
                channels.update({c["id"]: c["topic"] for c in json.loads(raw)["channels"]})
        subs = {i + 1: (cid, topic) for i, (cid, topic) in enumerate(channels.items()) if topic.startswith("/sap/leg/")}
        await ws.send(
            json.dumps(
                {"op": "subscribe", "subscriptions": [{"id": i, "channelId": cid} for i, (cid, _) in subs.items()]}
            )
        )
        end = time.monotonic() + seconds
        while (left := end - time.monotonic()) > 0:
            try:
                raw = await asyncio.wait_for(ws.recv(), left)
            except asyncio.TimeoutError:
                break
            if isinstance(raw, bytes) and raw[0] == 1:
                topic = subs[int.from_bytes(raw[1:5], "little")][1]
                counts[topic] = counts.get(topic, 0) + 1
    return counts


def _bench_foxglove(work: Path, domain: int, port: int) -> None:
    env = graph_env(domain)
    graph = subprocess.Popen(
        launch_graph_command(ROOT, "realtime", 40.0, work / "foxglove-run"),
        stdout=subprocess.PIPE,
        stderr=subprocess.DEVNULL,
        text=True,
        env=env,
        start_new_session=True,
    )
    assert graph.stdout is not None
    for line in graph.stdout:
        if "graph connected" in line:
            break
    bridge = subprocess.Popen(
        [*SAPLEG, "foxglove", "--port", str(port)], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, env=env
    )
    try:
        time.sleep(6.0)  # benchmark only: discovery and start-up out of the window
        c0, t0 = _cpu_of(bridge.pid), time.monotonic()
        time.sleep(8.0)
        idle = (_cpu_of(bridge.pid) - c0) / (time.monotonic() - t0)
        seconds = 8.0
        c0, t0 = _cpu_of(bridge.pid), time.monotonic()
        counts = asyncio.run(_subscribe_all(f"ws://127.0.0.1:{port}", seconds))
        busy = (_cpu_of(bridge.pid) - c0) / (time.monotonic() - t0)
        per_s = {t: n / seconds for t, n in sorted(counts.items())}
        print(
            f"foxglove beside a realtime graph: {idle:.3f} cores with no client, {busy:.3f} cores with a client "
            "subscribed to "
            f"{len(counts)} topics ({sum(counts.values()) / seconds:.0f} frames/s; joint_states "
            f"{per_s.get('/sap/leg/joint_states', 0):.0f}/s "
            f"over {seconds:g} s, subscription and advertisement included)"
        )
    finally:
        bridge.send_signal(signal.SIGINT)
        bridge.wait(timeout=30)
        os.killpg(graph.pid, signal.SIGINT)
        graph.wait(timeout=60)


def main(argv: list[str] | None = None, prog: str | None = None) -> int:
    """Run and print."""
    parser = argparse.ArgumentParser(
        prog=prog, description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--realtime-duration", type=float, default=14.0)
    parser.add_argument("--domain", type=int, default=79)
    parser.add_argument("--port", type=int, default=8797)
    parser.add_argument("--first-message-runs", type=int, default=3, help="cold and warm runs of bag play's start")
    args = parser.parse_args(argv)
    with tempfile.TemporaryDirectory(prefix="sapleg-bench-play-") as tmp:
        work = Path(tmp)
        realtime = _record(work, "realtime", args.realtime_duration, args.domain)
        lockstep = _record(work, "lockstep", 8.0, args.domain)
        for rate in (1.0, 2.0):
            _bench_play(realtime, rate, args.domain)
        _bench_replay(lockstep, work, args.domain)
        _bench_foxglove(work, args.domain, args.port)
        _bench_first_message(realtime, args.domain, runs=args.first_message_runs)
    return 0


def _drop_page_cache() -> bool:
    """Drop the kernel's page cache (root only): the next start reads its libraries from disk."""
    try:
        os.sync()
        Path("/proc/sys/vm/drop_caches").write_text("3\n")
    except OSError:
        return False
    return True


def _bench_first_message(bag: Path, domain: int, runs: int) -> None:
    """``bag play``'s first message, from its process's start (its own report), cold and warm."""
    env = graph_env(domain)
    figures: dict[str, list[float]] = {"cold": [], "warm": []}
    for i in range(2 * runs):
        kind = "cold" if i % 2 == 0 and _drop_page_cache() else "warm"
        done = subprocess.run(
            [*SAPLEG, "bag", "play", str(bag), "--playback-duration", "0.2"],
            env=env,
            capture_output=True,
            text=True,
            timeout=120,
            check=False,
        )
        found = re.search(r"first message sent ([0-9.]+) s", done.stdout)
        if found:
            figures[kind].append(float(found.group(1)))
    for kind, values in figures.items():
        if values:
            shown = ", ".join(f"{v:.2f}" for v in values)
            print(
                f"bag play, first message ({kind}): median {sorted(values)[len(values) // 2]:.2f} s after its process "
                f"started ({shown} s; the matching wait is 1.5-2 s of it)"
            )
