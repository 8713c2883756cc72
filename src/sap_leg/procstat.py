"""What the kernel says of a process's scheduling, from /proc: the time its threads spent runnable but
waiting for a CPU (schedstat), and the time the hypervisor stole from the machine (/proc/stat). The nodes
put their own wait into their summaries; the benchmarks read the graph's processes from outside."""

from __future__ import annotations

import os
from pathlib import Path

__all__ = ["TCK", "run_queue_wait_s", "stolen_s"]

TCK = os.sysconf("SC_CLK_TCK")
"""Clock ticks a second (the unit of /proc/stat and /proc/PID/stat)."""


def run_queue_wait_s(pid: int) -> float | None:
    """Time (s) the threads of process ``pid`` have spent runnable but waiting for a CPU so far (the
    kernel's schedstats, /proc/PID/task/*/schedstat, second field), or None when it is gone. A thread
    that ended before the call is not counted."""
    total_ns, seen = 0, False
    try:
        tasks = list(Path(f"/proc/{pid}/task").iterdir())
    except OSError:
        return None
    for task in tasks:
        try:
            total_ns += int((task / "schedstat").read_text().split()[1])
            seen = True
        except (OSError, IndexError, ValueError):
            continue  # a thread that ended between the listing and the read
    return total_ns * 1e-9 if seen else None


def stolen_s(stat: str | None = None) -> float:
    """CPU time (s, all CPUs together) the hypervisor has stolen from this machine since boot: the steal
    column of /proc/stat's first line (``stat``: that file's text; None reads it)."""
    line = (Path("/proc/stat").read_text() if stat is None else stat).splitlines()[0].split()
    if line[0] != "cpu" or len(line) < 9:
        raise ValueError(f"not /proc/stat's cpu line: {' '.join(line)!r}")
    return int(line[8]) / TCK
