"""What the kernel says of a process's scheduling (sap_leg.procstat): its time runnable but waiting for a
CPU, and the hypervisor's steal, read from /proc."""

from __future__ import annotations

import os
import subprocess
import sys
import time

import pytest

from sap_leg.procstat import TCK, run_queue_wait_s, stolen_s
from sap_leg.tools.bench.common import cpu_s

BUSY_CPU_S = 0.2
"""How much CPU time each busy process spins for (s)."""
SPIN = """
import os, sys, time
os.sched_setaffinity(0, {int(sys.argv[1])})
while time.process_time() < float(sys.argv[2]):
    pass
print("spun", flush=True)
time.sleep(60)
"""
"""A process pinned to one CPU that spins for some CPU time, says so, then sleeps (its figures stay)."""


def test_processes_sharing_one_cpu_wait_for_it_longer_than_they_run() -> None:
    """Four processes pinned to one CPU spin BUSY_CPU_S each: while the four spin, each runs about a
    quarter of the time and waits the rest, so each one's wait is more than its CPU time (a reader of
    schedstat's first field, the time run, would find them about equal; anything else on that CPU only
    adds to the wait)."""
    cpu = str(sorted(os.sched_getaffinity(0))[0])
    procs = [
        subprocess.Popen([sys.executable, "-c", SPIN, cpu, str(BUSY_CPU_S)], stdout=subprocess.PIPE, text=True)
        for _ in range(4)
    ]
    try:
        for p in procs:
            assert p.stdout is not None and p.stdout.readline() == "spun\n"  # each one's line: it has spun
        figures = [(run_queue_wait_s(p.pid), cpu_s(p.pid)) for p in procs]
    finally:
        for p in procs:
            p.kill()
            p.wait()
    # /proc/PID/stat counts clock ticks: up to two short of the process_time it spun to
    assert all(w is not None and c is not None and c >= BUSY_CPU_S - 2 / TCK for w, c in figures), figures
    assert all(w > 1.5 * c for w, c in figures), figures  # about 3x: three others beside each on one CPU


def test_a_process_that_sleeps_waits_for_no_cpu() -> None:
    proc = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(30)"])
    try:
        first = run_queue_wait_s(proc.pid)
        time.sleep(0.5)
        last = run_queue_wait_s(proc.pid)
    finally:
        proc.kill()
        proc.wait()
    assert first is not None and last is not None
    assert last - first < 0.05, last - first


def test_a_process_that_is_gone_has_no_wait() -> None:
    proc = subprocess.Popen([sys.executable, "-c", "pass"])
    proc.wait()
    assert run_queue_wait_s(proc.pid) is None


def test_the_steal_is_the_eighth_figure_of_the_cpu_line() -> None:
    stat = "cpu  4705 356 584 3699176 23060 0 277 350 0 0\ncpu0 1393 280 290 1848596 12346 0 93 175 0 0\n"
    assert stolen_s(stat) == pytest.approx(350 / TCK)
    assert stolen_s() >= 0.0  # this machine's, since boot


def test_a_text_that_is_not_proc_stat_is_refused() -> None:
    with pytest.raises(ValueError, match="not /proc/stat's cpu line: 'intr 12 3'"):
        stolen_s("intr 12 3\n")
