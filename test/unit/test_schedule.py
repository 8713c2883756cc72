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
