"""The summary's line of how long each process waited for a CPU (sap_leg.tools.graph.summary.waiting_line),
from the nodes' summaries."""

from __future__ import annotations

from sap_leg.tools.graph.summary import waiting_line

ORDER = ("plant", "valve_loop", "controller", "coordinator")


def test_each_process_its_wait_over_its_life() -> None:
    summaries = {
        "plant": {"pid": 11, "cpu_wait_s": 2.35, "running_s": 15.0},
        "valve_loop": {"pid": 12, "cpu_wait_s": 1.2, "running_s": 16.0},
    }
    assert waiting_line(summaries, ORDER) == (
        "waiting for a CPU while runnable (the scheduler's, from each node's first tick): "
        "plant 2.35 s in 15.0 s (0.16 s/s), valve_loop 1.20 s in 16.0 s (0.07 s/s)"
    )


def test_the_nodes_of_one_process_are_counted_once() -> None:
    one = {"pid": 7, "cpu_wait_s": 0.03, "running_s": 10.0}
    summaries = {node: dict(one) for node in ORDER}
    assert waiting_line(summaries, ORDER).endswith(
        ": plant+valve_loop+controller+coordinator 0.03 s in 10.0 s (0.00 s/s)"
    )


def test_no_line_without_the_figure() -> None:
    """Summaries of a revision before it, a node that never ran or a machine without schedstat (None)."""
    summaries = {"plant": {"running_s": 15.0}, "valve_loop": {"pid": 3, "cpu_wait_s": None, "running_s": 15.0}}
    assert waiting_line(summaries, ORDER) == ""
