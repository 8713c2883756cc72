"""What the kernel says of a process's scheduling (sap_leg.procstat): its CPU time, its time runnable but
waiting for a CPU (read twice: per second; from a mark: a node's), and the hypervisor's steal."""

from __future__ import annotations

import os
import subprocess
import sys
import threading
import time

import pytest

from sap_leg.procstat import TCK, WaitSince, cpu_s, per_second, run_queue_wait_by_thread, run_queue_wait_s, stolen_s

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


def test_counters_read_twice_grow_per_second_and_a_gone_process_is_left_out() -> None:
    first = {"plant": 1.0, "valve_loop": 2.0, "gone": 3.0, "late": None}
    last = {"plant": 1.5, "valve_loop": 2.2, "gone": None, "late": 9.0}
    assert per_second(first, last, 2.0) == pytest.approx({"plant": 0.25, "valve_loop": 0.1})


class _Fake:
    """A clock and a run-queue reader a test sets (s)."""

    def __init__(self) -> None:
        self.now, self.waited = 0.0, 0.0

    def clock(self) -> float:
        return self.now

    def read(self, pid: int) -> dict[int, float] | None:
        return {1: self.waited}


def test_a_wait_counts_from_its_first_mark() -> None:
    fake = _Fake()
    waits = WaitSince(7, clock=fake.clock, read=fake.read)
    assert waits.since() == (None, None)  # a node that never ran
    fake.now, fake.waited = 1.0, 0.5
    waits.mark()
    fake.now, fake.waited = 2.0, 0.6
    waits.mark()  # a second mark keeps the first
    fake.now, fake.waited = 3.0, 0.9
    assert waits.since() == pytest.approx((0.4, 2.0))


def test_no_wait_where_proc_has_no_schedstat() -> None:
    fake = _Fake()
    waits = WaitSince(7, clock=fake.clock, read=lambda pid: None)
    waits.mark()
    assert waits.since() == (None, None)
    late = WaitSince(7, clock=fake.clock, read=fake.read)
    late.mark()
    late.read = lambda pid: None  # the process's schedstat gone by its summary
    assert late.since() == (None, None)


def test_a_thread_that_ended_is_not_counted_and_the_wait_never_goes_below_zero() -> None:
    """Thread 1 waited 0.2 s after the mark, thread 2 ended after waiting 5 s in all, thread 3 started after
    the mark and waited 0.1 s, thread 4's id was given again to a new thread (it reads less than its mark):
    0.2 + 0.1 s; the process's total read twice would have said 5.3 - 9.0 < 0."""
    readings = [{1: 1.0, 2: 5.0, 4: 3.0}, {1: 1.2, 3: 0.1, 4: 0.0}]
    clock = iter([10.0, 12.0])
    waits = WaitSince(7, clock=lambda: next(clock), read=lambda pid: readings.pop(0))
    waits.mark()
    assert waits.since() == pytest.approx((0.3, 2.0))


def test_each_thread_of_this_process_is_read_by_its_id() -> None:
    waits = run_queue_wait_by_thread(os.getpid())
    assert waits is not None and threading.get_native_id() in waits and all(w >= 0.0 for w in waits.values())
    total = run_queue_wait_s(os.getpid())
    assert total is not None and total >= sum(waits.values()) - 0.01  # read a moment later: only more
