"""When a block runs (sap_leg.core.block_runner): the schedule's inputs joined by tick, each tick once;
in realtime the freshest of a late input once a newer sample is in, skips, the watchdog, what to wait on."""

from __future__ import annotations

import pytest

from sap_leg.core.block_runner import MIN_CHECK_S, BlockRunner
from sap_leg.core.schedule import Schedule
from sap_leg.core.watchdog import Watchdog

SCHEDULE = Schedule(tick_s=1e-3, control_period_ticks=3, torque_command_lag_ticks=0)


def _offer(runner: BlockRunner, topic: str, tick: int, arrival: float = 0.0) -> bool:
    """What a node does with a message: ask, then hand it in (the value names topic and tick)."""
    if not runner.wants(topic, tick):
        return False
    runner.put(topic, tick, f"{topic}@{tick}", arrival)
    return True


def test_lockstep_valve_loop_runs_each_tick_once_when_sample_and_command_are_in() -> None:
    runner = BlockRunner(SCHEDULE, "valve_loop", realtime=False)
    _offer(runner, "actuator_state", 0)
    assert runner.due(0.0) == []  # tick 0 also needs the command of tick 0
    assert runner.wait_topics() == ("torque_command",)
    _offer(runner, "torque_command", 0)
    (run,) = runner.due(0.0)
    assert run.tick == 0 and run.values == {
        "actuator_state": "actuator_state@0",
        "torque_command": "torque_command@0",
    }
    for tick in (1, 2):  # the command of tick 0 serves ticks 1 and 2
        _offer(runner, "actuator_state", tick)
    assert [(r.tick, r.values["torque_command"]) for r in runner.due(0.0)] == [
        (1, "torque_command@0"),
        (2, "torque_command@0"),
    ]
    assert runner.due(0.0) == [] and runner.pending == 3 and runner.runs == 3


def test_a_controller_consumes_control_ticks_only_and_waits_on_its_reference() -> None:
    runner = BlockRunner(SCHEDULE, "controller", realtime=False)
    assert runner.wait_topics() == ("leg_state",)  # before the first sample: the sample (it sets the first tick)
    assert _offer(runner, "leg_state", 0)
    assert runner.wait_topics() == ("reference",)  # the last input the graph produces for a control tick
    assert not _offer(runner, "leg_state", 1) and not _offer(runner, "reference", 2)  # no control tick: not decoded
    assert runner.due(0.0) == []
    _offer(runner, "reference", 0)
    assert [r.tick for r in runner.due(0.0)] == [0] and runner.pending == 3
    assert not _offer(runner, "reference", 0)  # a replay of a consumed tick is not wanted


def test_the_robots_coordinator_waits_on_the_last_of_its_inputs_still_missing() -> None:
    """The gait coordinator reads every leg's leg_state and the trunk's odometry of a control tick, in the
    order the plant publishes them: it waits on the last one missing."""
    from sap_leg.core.wiring import ROBOT_GRAPH

    inputs = ROBOT_GRAPH.inputs_of("coordinator")
    runner = BlockRunner(SCHEDULE, "coordinator", realtime=False, inputs=inputs)
    for name in inputs[:-1]:
        _offer(runner, name, 0)
    assert runner.wait_topics() == ("body/odometry",)
    runner = BlockRunner(SCHEDULE, "coordinator", realtime=False, inputs=inputs)
    _offer(runner, "body/odometry", 0)
    _offer(runner, inputs[0], 0)
    assert runner.wait_topics() == (inputs[-2],)  # the last one still missing
    assert runner.sample_topic == "lf/leg_state"


def test_realtime_starts_at_the_first_sample_it_sees() -> None:
    runner = BlockRunner(SCHEDULE, "controller", realtime=True, watchdog=Watchdog({"reference": 0.01}))
    _offer(runner, "reference", 6)  # before any sample: kept for the tick that sample starts
    _offer(runner, "leg_state", 4)
    assert runner.pending == 6  # the first control tick at or after the first sample
    _offer(runner, "leg_state", 6)
    assert [r.tick for r in runner.due(0.0)] == [6]


def test_realtime_late_command_is_replaced_by_the_freshest_once_the_next_sample_is_in() -> None:
    runner = BlockRunner(
        SCHEDULE, "valve_loop", realtime=True, watchdog=Watchdog({"torque_command": 0.01}), optional=("torque_command",)
    )
    for tick in (0, 1, 2):
        _offer(runner, "actuator_state", tick)
    _offer(runner, "torque_command", 0)
    assert [r.tick for r in runner.due(0.0)] == [0, 1, 2]
    _offer(runner, "actuator_state", 3)
    assert runner.due(0.0) == []  # tick 3 waits for its command...
    assert runner.wait_topics() == ("torque_command", "actuator_state")  # ...or for the next sample
    _offer(runner, "actuator_state", 4)
    assert [(r.tick, r.values["torque_command"], r.substituted) for r in runner.due(0.0)] == [
        (3, "torque_command@0", ("torque_command",))
    ]
    assert runner.due(0.0) == []  # tick 4's sample is the newest: it waits for the command of tick 3
    _offer(runner, "torque_command", 3)
    assert [(r.tick, r.values["torque_command"], r.substituted) for r in runner.due(0.0)] == [
        (4, "torque_command@3", ())
    ]
    assert runner.substituted == 1 and runner.skipped == 0


def test_realtime_a_tick_whose_sample_never_came_is_skipped_not_answered() -> None:
    runner = BlockRunner(SCHEDULE, "valve_loop", realtime=True, optional=("torque_command",))
    for tick in (0, 2):  # sample 1 was lost or rejected
        _offer(runner, "actuator_state", tick)
    _offer(runner, "torque_command", 0)
    assert [r.tick for r in runner.due(0.0)] == [0, 2] and runner.skipped == 1


def test_realtime_a_required_input_never_received_skips_the_tick() -> None:
    runner = BlockRunner(SCHEDULE, "controller", realtime=True)
    for tick in (0, 1):
        _offer(runner, "leg_state", tick)
    assert runner.due(0.0) == [] and runner.skipped == 1 and runner.pending == 3


def test_an_optional_input_never_received_runs_as_none() -> None:
    runner = BlockRunner(SCHEDULE, "valve_loop", realtime=True, optional=("torque_command",))
    for tick in (0, 1):
        _offer(runner, "actuator_state", tick)
    (run,) = runner.due(0.0)
    assert run.tick == 0 and run.values["torque_command"] is None


def test_lockstep_starts_at_the_first_sample_and_waits_for_every_input_from_there() -> None:
    """A replay starts a controller at tick 3, the first its realtime recording answered."""
    runner = BlockRunner(SCHEDULE, "controller", realtime=False)
    assert not _offer(runner, "leg_state", 4)  # sets the first tick to 6; 4 is no control tick
    assert runner.pending == 6
    _offer(runner, "leg_state", 6)
    assert not _offer(runner, "reference", 3)  # before the first tick
    _offer(runner, "reference", 6)
    assert [r.tick for r in runner.due(0.0)] == [6] and runner.pending == 9


def test_lockstep_never_substitutes() -> None:
    runner = BlockRunner(SCHEDULE, "valve_loop", realtime=False)
    for tick in range(5):
        _offer(runner, "actuator_state", tick)
    assert runner.due(0.0) == [] and runner.pending == 0  # all wait for the command of tick 0


def test_the_watchdog_judges_each_run_by_the_inputs_arrival_times() -> None:
    runner = BlockRunner(
        SCHEDULE, "valve_loop", realtime=True, watchdog=Watchdog({"torque_command": 0.010, "actuator_state": 0.010})
    )
    _offer(runner, "torque_command", 0, arrival=100.0)
    _offer(runner, "actuator_state", 0, arrival=100.0)
    (run,) = runner.due(100.0)
    assert run.stale == {}
    for tick, now in ((1, 100.0099), (2, 100.0101)):
        _offer(runner, "actuator_state", tick, arrival=now)
        (run,) = runner.due(now)
        assert (set(run.stale) == {"torque_command"}) == (tick == 2)
    assert runner.watchdog.trips == 1


def test_a_command_is_stale_by_its_stamp_even_when_it_arrived_just_now() -> None:
    """A burst after a stall: the command of tick 0 arrives with the samples of ticks 0..12 at once; by
    arrival it is fresh, by its stamp against the newest sample it is 12 ms old (the start-up burst hole)."""
    timeout = 0.010
    runner = BlockRunner(
        SCHEDULE, "valve_loop", realtime=True, watchdog=Watchdog({"torque_command": timeout, "actuator_state": timeout})
    )
    now = 100.0
    _offer(runner, "torque_command", 0, arrival=now)
    for tick in range(13):
        _offer(runner, "actuator_state", tick, arrival=now)
    runs = runner.due(now)
    # ticks 0 and 1 are more than the sample's 10 ms behind the newest: skipped; tick 12 waits for its command
    assert [r.tick for r in runs] == list(range(2, 12)) and runner.skipped == 2
    # every run is judged with the newest sample seen (tick 12): 12 ms > 10 ms, whatever the arrival
    assert all(set(r.stale) == {"torque_command"} for r in runs)
    assert runner.watchdog.stale["torque_command"] == pytest.approx(0.012)
    _offer(runner, "torque_command", 12, arrival=now)  # the command of the newest sample: fresh again
    (run,) = runner.due(now)
    assert run.tick == 12 and run.stale == {}


def test_a_command_as_old_by_its_stamp_as_the_timeout_is_still_fresh() -> None:
    runner = BlockRunner(SCHEDULE, "valve_loop", realtime=True, watchdog=Watchdog({"torque_command": 0.010}))
    _offer(runner, "torque_command", 0, arrival=1.0)
    for tick in range(11):
        _offer(runner, "actuator_state", tick, arrival=1.0)
    assert all(r.stale == {} for r in runner.due(1.0))  # 10 ms: at the limit, not beyond


def test_the_watchdog_is_armed_by_the_first_run_not_before() -> None:
    runner = BlockRunner(SCHEDULE, "controller", realtime=True, watchdog=Watchdog({"reference": 0.010}))
    assert runner.check(5.0) == {} and runner.watchdog.armed_s is None
    assert runner.next_check_s(5.0, 0.1) == 0.1


def test_next_check_is_when_the_first_watched_input_turns_stale() -> None:
    runner = BlockRunner(
        SCHEDULE, "valve_loop", realtime=True, watchdog=Watchdog({"torque_command": 0.010, "actuator_state": 0.020})
    )
    _offer(runner, "torque_command", 0, arrival=10.000)
    _offer(runner, "actuator_state", 0, arrival=10.004)
    runner.due(10.004)
    assert runner.next_check_s(10.004, 0.1) == pytest.approx(0.006 + MIN_CHECK_S)
    assert runner.next_check_s(10.0105, 0.1) == MIN_CHECK_S  # past due: never a zero wait that spins
    runner.check(10.0105)
    assert runner.watchdog.stale and runner.next_check_s(10.0105, 0.1) == 0.1  # stale: look again at the idle pace


def test_inputs_older_than_the_pending_tick_are_forgotten() -> None:
    runner = BlockRunner(SCHEDULE, "valve_loop", realtime=False)
    for tick in range(3):
        _offer(runner, "actuator_state", tick)
    _offer(runner, "torque_command", 0)
    _offer(runner, "torque_command", 3)
    runner.due(0.0)
    assert runner.pending == 3 and runner.inbox.values["actuator_state"] == {}
    assert set(runner.inbox.values["torque_command"]) == {3}  # the command of tick 0 can serve no later tick


def test_an_unknown_block_is_refused() -> None:
    with pytest.raises(ValueError, match="unknown block 'plant'"):
        SCHEDULE.inputs("plant", 0)


def test_realtime_a_backlog_older_than_the_samples_timeout_is_skipped_to_the_newest() -> None:
    """A valve loop stopped for 50 ms finds 50 samples held for it: it answers none of those more than the
    sample's 10 ms behind the newest (the plant refuses currents that old), and goes on from there; within
    the timeout a burst is answered tick by tick (a late plant's catch-up)."""
    runner = BlockRunner(
        SCHEDULE,
        "valve_loop",
        realtime=True,
        watchdog=Watchdog({"actuator_state": 0.010, "torque_command": 0.010}),
        optional=("torque_command",),
    )
    _offer(runner, "torque_command", 0)
    for tick in range(11):  # a burst of 11: the first 10 ms behind the newest, not beyond
        _offer(runner, "actuator_state", tick)
    assert [r.tick for r in runner.due(0.0)] == list(range(10)) and runner.skipped == 0  # 10: its command awaited
    for tick in range(11, 61):  # 50 held samples at once
        _offer(runner, "actuator_state", tick)
    runs = runner.due(0.0)
    assert [r.tick for r in runs] == list(range(50, 60))  # 10 ticks behind the newest at most (60 awaits its own)
    assert runner.skipped == 40 and runner.pending == 60


def test_a_lockstep_block_answers_every_tick_however_far_behind() -> None:
    runner = BlockRunner(SCHEDULE, "valve_loop", realtime=False)
    _offer(runner, "torque_command", 0)
    for tick in range(60):
        _offer(runner, "actuator_state", tick)
    assert len(runner.due(0.0)) == 3 and runner.skipped == 0  # ticks 0-2: then it waits for tick 3's command
