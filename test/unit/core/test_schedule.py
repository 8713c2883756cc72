"""The tick schedule: control ticks and the torque command each valve-loop tick consumes."""

from __future__ import annotations

import pytest

from sap_leg.core.schedule import Schedule


def test_control_ticks_every_h() -> None:
    s = Schedule(1e-3, 3, 0)
    assert [k for k in range(10) if s.is_control_tick(k)] == [0, 3, 6, 9]
    assert s.control_period_s == pytest.approx(3e-3)


def test_same_tick_command_without_lag() -> None:
    s = Schedule(1e-3, 3, 0)
    assert [s.torque_command_source(k) for k in range(7)] == [0, 0, 0, 3, 3, 3, 6]


def test_one_tick_lag_delays_each_command_by_one_tick() -> None:
    s = Schedule(1e-3, 3, 1)
    assert [s.torque_command_source(k) for k in range(8)] == [None, 0, 0, 0, 3, 3, 3, 6]


def test_ticks_for_duration() -> None:
    assert Schedule(1e-3, 3, 0).ticks_for(8.0) == 8000


def test_oldest_tick_needed_keeps_the_torque_command_in_use() -> None:
    s = Schedule(1e-3, 3, 0)
    assert [s.oldest_tick_needed("torque_command", k) for k in range(7)] == [0, 0, 0, 3, 3, 3, 6]
    assert s.oldest_tick_needed("joint_states", 5) == 5
    assert Schedule(1e-3, 3, 1).oldest_tick_needed("torque_command", 0) == 0  # none yet: keep everything


def test_wall_schedule_counts_periods_begun_on_a_fixed_grid() -> None:
    from sap_leg.core.schedule import WallSchedule

    grid = WallSchedule(period_s=1e-3, origin_s=10.0)
    assert grid.advance(10.0002) == 1  # period 0 begins
    assert grid.advance(10.0007) == 0  # still period 0
    assert grid.advance(10.0013) == 1  # a late wake does not move the grid...
    assert grid.advance(10.0020) == 1  # ...period 2 still begins at 2 ms
    assert grid.advance(10.0051) == 3  # periods 3, 4 skipped, 5 begun
    assert grid.done == 5
    assert grid.advance(10.0049) == 0  # time never runs the grid backwards


def test_wall_schedule_started_after_a_handled_period() -> None:
    from sap_leg.core.schedule import WallSchedule

    grid = WallSchedule(period_s=1e-3, origin_s=0.0, done=0)
    assert grid.advance(0.0005) == 0
    assert grid.advance(0.0010) == 1
