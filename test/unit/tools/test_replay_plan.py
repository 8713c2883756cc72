"""What sapleg replay sends a node before each of its runs (sap_leg.tools.ros.replay.feed_plan): the
schedule's inputs of that tick, the recorded bytes, each once; a missing one restamped from the last."""

from __future__ import annotations

import pytest
from bagfactory import reference_messages

from sap_leg.core.schedule import Schedule
from sap_leg.nodes import wire
from sap_leg.tools.ros.replay import ReplayError, feed_plan

TICK_NS = 1_000_000


@pytest.fixture(scope="module")
def recorded() -> dict[str, dict[int, bytes]]:
    """The stage12 reference run's first 30 ticks as the graph publishes them: topic -> tick -> bytes."""
    _, messages = reference_messages(0.03)
    out: dict[str, dict[int, bytes]] = {}
    for name, tick, data in messages:
        out.setdefault(name, {})[tick] = data
    return out


@pytest.mark.parametrize("lag", [0, 1, 4])
def test_the_valve_loop_gets_each_tick_s_sample_and_each_command_once_when_first_needed(
    recorded: dict, lag: int
) -> None:
    schedule = Schedule(tick_s=1e-3, control_period_ticks=3, torque_command_lag_ticks=lag)
    plan, substituted = feed_plan(schedule, "valve_loop", list(range(lag, 30)), recorded, TICK_NS)
    assert substituted == {}
    assert [t for t, _ in plan] == list(range(lag, 30))  # every tick asked for, in order
    for tick, messages in plan:
        expected = [("actuator_state", recorded["actuator_state"][tick])]
        source = schedule.torque_command_source(tick)
        if tick == lag or (tick - lag) % 3 == 0:  # a new command becomes due
            expected.append(("torque_command", recorded["torque_command"][source]))
        assert messages == expected, tick


def test_the_controller_gets_its_sample_and_reference_on_control_ticks(recorded: dict) -> None:
    schedule = Schedule(tick_s=1e-3, control_period_ticks=3, torque_command_lag_ticks=0)
    ticks = list(range(0, 30, 3))
    plan, _ = feed_plan(schedule, "controller", ticks, recorded, TICK_NS)
    assert [t for t, _ in plan] == ticks
    for tick, messages in plan:
        assert messages == [(topic, recorded[topic][tick]) for topic in ("leg_state", "reference")]


def test_a_missing_input_is_the_last_one_restamped_and_counted(recorded: dict) -> None:
    schedule = Schedule(tick_s=1e-3, control_period_ticks=3, torque_command_lag_ticks=0)
    lacking = {**recorded, "reference": {k: v for k, v in recorded["reference"].items() if k != 6}}
    plan, substituted = feed_plan(schedule, "controller", [0, 3, 6, 9], lacking, TICK_NS)
    assert substituted == {"reference": 1}
    sent = dict(plan[2][1])["reference"]
    assert (
        wire.tick_of_bytes(sent, TICK_NS) == 6
        and sent[:4] == recorded["reference"][3][:4]
        and sent[12:] == recorded["reference"][3][12:]
    )
    assert dict(plan[3][1])["reference"] == recorded["reference"][9]


def test_a_topic_without_any_message_stops_the_replay(recorded: dict) -> None:
    schedule = Schedule(tick_s=1e-3, control_period_ticks=3, torque_command_lag_ticks=0)
    with pytest.raises(ReplayError, match="no reference message at all"):
        feed_plan(schedule, "controller", [0, 3], {**recorded, "reference": {}}, TICK_NS)
