"""sap_leg.core.stamps and the lockstep stamp rules of sap_leg.core.block_runner: a message is used only
for a tick it can belong to."""

from __future__ import annotations

import pytest

from sap_leg.core.block_runner import BlockRunner
from sap_leg.core.schedule import Schedule
from sap_leg.core.stamps import SampleClock, realtime_stamp_problem

TICK_S = 0.001


@pytest.mark.parametrize(
    ("tick", "graph_tick", "ahead_limit", "timeout_s", "problem"),
    [
        (20, 20, 20.0, 0.010, None),
        (21, 20, 20.0, 0.010, None),  # a tick ahead: a message may come before its sample
        (22, 20, 20.5, 0.010, "stamped 1.5 ticks ahead of the graph's time"),
        (9000, 20, 20.0, None, "stamped 8980.0 ticks ahead of the graph's time"),
        (10, 20, 20.0, 0.010, None),  # 10 ms old: at the timeout, not beyond
        (9, 20, 20.0, 0.010, "stamped 11.0 ms before the graph's time (its timeout: 10 ms)"),
        (0, 20, 20.0, None, None),  # no age limit on an unwatched input
    ],
)
def test_realtime_stamps_ahead_or_older_than_the_timeout_are_rejected(
    tick, graph_tick, ahead_limit, timeout_s, problem
) -> None:
    assert realtime_stamp_problem(tick, graph_tick, ahead_limit, TICK_S, timeout_s) == problem


def test_the_sample_clock_judges_age_by_the_newest_sample_and_ahead_by_the_plant_s_grid() -> None:
    clock = SampleClock(TICK_S)
    assert clock.problem(9000, 5.0, 0.010) is None  # no sample yet: nothing to judge by
    clock.note(10, 5.000)
    clock.note(8, 5.001)  # an older sample does not move the clock back
    assert clock.newest_tick == 10 and clock.origin_s == pytest.approx(4.990, abs=1e-12)
    assert clock.problem(15, 5.0045, 0.010) is None  # lost samples: 4.5 ms later tick 15 may come
    assert clock.problem(17, 5.0045, 0.010) == "stamped 2.5 ticks ahead of the graph's time"
    # a stalled plant catching up: 200 ms later its overdue ticks come in order, faster than the wall
    # clock, each the newest, many lost on the way: none old, none ahead
    for tick in [*range(11, 20), *range(150, 211)]:
        clock.note(tick, 5.2)  # a sample updates the clock before it is judged
        assert clock.problem(tick, 5.2, 0.010) is None
    assert clock.problem(199, 5.2, 0.010) == "stamped 11.0 ms before the graph's time (its timeout: 10 ms)"
    assert clock.problem(212, 5.2, 0.010) == "stamped 2.0 ticks ahead of the graph's time"  # due at 5.202 s
    late = SampleClock(TICK_S)
    late.note(0, 7.111)  # a first sample 111 ms late: the next on-time one moves the origin back
    late.note(1, 7.001)
    assert late.problem(2, 7.002, 0.010) is None and late.origin_s == pytest.approx(7.0, abs=1e-12)


def test_lockstep_a_processed_tick_or_a_second_message_for_a_held_tick_is_rejected() -> None:
    schedule = Schedule(tick_s=TICK_S, control_period_ticks=3, torque_command_lag_ticks=0)
    runner = BlockRunner(schedule, "controller", realtime=False)
    assert runner.lockstep_stamp_problem("leg_state", 0) is None
    assert runner.wants("leg_state", 0)  # as the node asks: the first sample sets the first tick
    runner.put("leg_state", 0, "q0", 0.0)
    assert runner.lockstep_stamp_problem("leg_state", 0) == "a second message for tick 0"
    runner.put("reference", 0, "reference", 0.0)
    assert [d.tick for d in runner.due(0.0)] == [0]
    assert runner.lockstep_stamp_problem("reference", 0) == "for tick 0, already processed (the block is at tick 3)"
    assert runner.lockstep_stamp_problem("reference", 1) is None  # between control ticks: not consumed, not judged
    assert runner.lockstep_stamp_problem("leg_state", 3) is None
