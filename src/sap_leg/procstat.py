"""What the kernel says of a process's scheduling, from /proc: its CPU time (stat), the time its threads
spent runnable but waiting for a CPU (schedstat), and the time the hypervisor stole from the machine
(/proc/stat). The nodes put their own wait into their summaries (:class:`WaitSince`); the benchmarks read
the graph's processes from outside."""

from __future__ import annotations

import os
import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from pathlib import Path

__all__ = ["TCK", "WaitSince", "cpu_s", "per_second", "run_queue_wait_by_thread", "run_queue_wait_s", "stolen_s"]

TCK = os.sysconf("SC_CLK_TCK")
"""Clock ticks a second (the unit of /proc/stat and /proc/PID/stat)."""


def cpu_s(pid: int) -> float | None:
    """CPU time (user + system, s) process ``pid`` has used so far (/proc/PID/stat), or None when it is gone."""
    try:
        fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    except OSError:
        return None
    return (int(fields[11]) + int(fields[12])) / TCK


def run_queue_wait_by_thread(pid: int) -> dict[int, float] | None:
    """Time (s) each thread of process ``pid`` has spent runnable but waiting for a CPU so far, by thread
    id (the kernel's schedstats, /proc/PID/task/TID/schedstat, second field), or None when it is gone. A
    thread that ended before the call is not in it."""
    waits: dict[int, float] = {}
    try:
        tasks = list(Path(f"/proc/{pid}/task").iterdir())
    except OSError:
        return None
    for task in tasks:
        try:
            waits[int(task.name)] = int((task / "schedstat").read_text().split()[1]) * 1e-9
        except (OSError, IndexError, ValueError):
            continue  # a thread that ended between the listing and the read
    return waits or None


def run_queue_wait_s(pid: int) -> float | None:
    """Time (s) the threads of process ``pid`` have spent runnable but waiting for a CPU so far, together
    (:func:`run_queue_wait_by_thread`), or None when it is gone. A thread that ended before the call is not
    counted."""
    waits = run_queue_wait_by_thread(pid)
    return None if waits is None else sum(waits.values())


def stolen_s(stat: str | None = None) -> float:
    """CPU time (s, all CPUs together) the hypervisor has stolen from this machine since boot: the steal
    column of /proc/stat's first line (``stat``: that file's text; None reads it)."""
    line = (Path("/proc/stat").read_text() if stat is None else stat).splitlines()[0].split()
    if line[0] != "cpu" or len(line) < 9:
        raise ValueError(f"not /proc/stat's cpu line: {' '.join(line)!r}")
    return int(line[8]) / TCK


def per_second(first: Mapping[str, float | None], last: Mapping[str, float | None], seconds: float) -> dict[str, float]:
    """Each counter's growth per second between two readings ``seconds`` apart (CPU s/s: cores; wait s/s),
    of the names read both times (a process gone at either reading is left out)."""
    return {n: (b - a) / seconds for n, a in first.items() if a is not None and (b := last.get(n)) is not None}


@dataclass
class WaitSince:
    """A process's time runnable but waiting for a CPU from a mark on (a node's first tick: its start-up's
    imports are not in it), thread by thread: a thread's wait since the mark (all of it for a thread started
    after the mark), summed over the threads alive at the end. A thread that ended in between is not
    counted, so the figure is at most the process's wait, never below zero (the process's total, read twice,
    went down when threads had ended: -0.36 s in a kill test's run)."""

    pid: int
    clock: Callable[[], float] = time.monotonic
    read: Callable[[int], dict[int, float] | None] = run_queue_wait_by_thread
    _mark: tuple[float, dict[int, float] | None] | None = None

    def mark(self) -> None:
        """Start counting here (later calls keep the first mark)."""
        if self._mark is None:
            self._mark = (self.clock(), self.read(self.pid))

    def since(self) -> tuple[float | None, float | None]:
        """(s waited, s of wall time) since :meth:`mark`; (None, None) before it or where /proc has no
        schedstat."""
        if self._mark is None or self._mark[1] is None:
            return None, None
        now = self.read(self.pid)
        if now is None:
            return None, None
        first = self._mark[1]
        # a thread id the kernel gave again to a new thread reads less than its mark: that one counts 0
        waited = sum(max(0.0, wait - first.get(tid, 0.0)) for tid, wait in now.items())
        return waited, self.clock() - self._mark[0]
