"""Benchmark of the offline tools and the recorder: ``sapleg bench tools``.

Records a realtime stage12 run (default 60 s) and a lockstep one (8 s), then prints: the recorder's
counts and the messages missing by their stamps (loss) for both; ``sapleg analyze`` wall time of the
realtime bag against the floor of merely iterating the same bag's messages with rosbags (raw, and
with CDR deserialization).
"""

from __future__ import annotations

import argparse
import re
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from sap_leg.resources import checkout_root
from sap_leg.tools.bench.common import graph_env, launch_graph_command

__all__ = ["main"]

ROOT = checkout_root()


def _record_run(work: Path, mode: str, duration: float, domain: int) -> tuple[Path, str]:

    env = graph_env(domain)
    bag, run_dir = work / f"{mode}-bag", work / f"{mode}-run"
    subprocess.run(
        launch_graph_command(ROOT, mode, duration, run_dir, bag=bag, rt_priority=20),
        env=env,
        check=True,
        stdout=subprocess.DEVNULL,
    )
    return bag, (run_dir / "logs" / "recorder.log").read_text()


def main(argv: list[str] | None = None, prog: str | None = None) -> int:
    """Run and print."""
    parser = argparse.ArgumentParser(prog=prog, description=__doc__)
    parser.add_argument("--realtime-duration", type=float, default=60.0)
    parser.add_argument("--domain", type=int, default=78)
    args = parser.parse_args(argv)
    from rosbags.rosbag2 import Reader

    from sap_leg.tools.bag.schemas import typestore

    with tempfile.TemporaryDirectory(prefix="sapleg-bench-tools-") as tmp:
        work = Path(tmp)
        for mode, duration in (("lockstep", 8.0), ("realtime", args.realtime_duration)):
            bag, log = _record_run(work, mode, duration, args.domain)
            lines = [line.replace("[record]   ", "") for line in log.splitlines() if line.startswith("[record]   ")]
            lost = sum(int(m.group(1)) for line in lines if (m := re.search(r"\((\d+) missing by their stamps", line)))
            total = sum(int(line.split(": ")[1].split()[0]) for line in lines)
            print(
                f"\nbag record, {mode} {duration:g} s (nodes and recorder at SCHED_FIFO): {total} messages; "
                f"missing by their stamps: {lost}"
            )
            for line in lines:
                if "missing" in line:
                    print(f"  {line}")
        realtime_bag = work / "realtime-bag"
        store = typestore()
        start = time.perf_counter()
        with Reader(realtime_bag) as reader:
            n = sum(1 for _ in reader.messages())
        raw_s = time.perf_counter() - start
        start = time.perf_counter()
        with Reader(realtime_bag) as reader:
            for conn, _, raw in reader.messages():
                store.deserialize_cdr(raw, conn.msgtype)
        decode_s = time.perf_counter() - start
        start = time.perf_counter()
        subprocess.run(
            [sys.executable, "-m", "sap_leg.tools.cli", "analyze", str(realtime_bag), "--out", str(work / "analysis")],
            check=True,
            stdout=subprocess.DEVNULL,
            stderr=subprocess.DEVNULL,
        )
        analyze_s = time.perf_counter() - start
        print(
            f"\nanalyze of the {args.realtime_duration:g} s realtime bag ({n} messages): {analyze_s:.1f} s wall "
            "(process start, figures included)"
        )
        print(
            f"floor: iterating its messages with rosbags {raw_s:.2f} s raw, {decode_s:.2f} s with CDR deserialization; "
            f"analyze / deserializing floor = {analyze_s / decode_s:.1f}x"
        )
    return 0
