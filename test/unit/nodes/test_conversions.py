"""Messages <-> core signals: exact round trips (float64 travels unchanged) and stamp <-> tick."""

from __future__ import annotations

import numpy as np
import pytest
from builtin_interfaces.msg import Time

from sap_leg.core.signals import (
    GroundEstimate,
    ParameterEstimate,
    Phase,
    Reference,
    SensorSample,
    TorqueCommand,
    ValveCommand,
)
from sap_leg.nodes import conversions as cv
from sap_leg.nodes import decode

TICK_NS = 1_000_000


def test_stamp_of_tick_and_back() -> None:
    for tick in (0, 1, 999, 1000, 8000, 123_456_789):
        stamp = cv.stamp_of_tick(tick, TICK_NS)
        assert stamp.sec * 1_000_000_000 + stamp.nanosec == tick * TICK_NS
        assert decode.tick_of_stamp(stamp, TICK_NS) == tick


def test_tick_of_a_slightly_early_stamp_rounds_to_the_nearest_tick() -> None:
    assert decode.tick_of_stamp(Time(sec=0, nanosec=2 * TICK_NS - 1), TICK_NS) == 2
    assert decode.tick_of_stamp(Time(sec=1, nanosec=400_000), TICK_NS) == 1000


def test_sensor_sample_round_trip() -> None:
    sample = SensorSample(
        tick=4321,
        q_rad=np.array([-2.4812345678901234, 1.5771]),
        qd_rad_s=np.array([0.1, -0.2]),
        tau_n_m=np.array([1.25, -3.5]),
        pressure_pa=np.array([39808.9, -111464.9]),
        wrench_raw_n=np.array([-2.1, 37.26731]),
        in_contact=True,
        slipping=False,
        belt_position_m=-0.4321,
    )
    js, fw, act, contact = cv.sample_to_msgs(sample, TICK_NS)
    assert js.name == ["hip", "knee"] and fw.header.frame_id == cv.PLATFORM_FRAME
    back = decode.sample_from_msgs(js, fw, act, contact, tick_ns=TICK_NS)
    assert back.tick == sample.tick and back.in_contact and not back.slipping
    for name in ("q_rad", "qd_rad_s", "tau_n_m", "pressure_pa", "wrench_raw_n"):
        np.testing.assert_array_equal(getattr(back, name), getattr(sample, name), err_msg=name)
    assert back.belt_position_m == sample.belt_position_m


def test_reference_round_trip() -> None:
    ref = Reference(
        tick=3003,
        x_d_m=np.array([0.05, -0.4801]),
        xd_d_m_s=np.array([-0.1, 1e-4]),
        xdd_d_m_s2=np.array([0.0, -3e-3]),
        f_d_n=np.array([0.1, 5.0]),
        phase=Phase.CONTACT,
        step_index=2,
        phase_start_s=7.0,
    )
    back = decode.reference_from_msg(cv.reference_to_msg(ref, TICK_NS), TICK_NS)
    assert (back.tick, back.phase, back.step_index, back.phase_start_s) == (3003, Phase.CONTACT, 2, 7.0)
    for name in ("x_d_m", "xd_d_m_s", "xdd_d_m_s2", "f_d_n"):
        np.testing.assert_array_equal(getattr(back, name), getattr(ref, name))


def test_estimates_commands_and_currents_round_trip() -> None:
    ground = GroundEstimate(
        tick=9,
        stiffness_hat_n_per_m=33590.4,
        height_hat_m=-0.47998,
        force_hat_n=12.5,
        prediction_error_n=-0.25,
        active=True,
    )
    assert decode.ground_estimate_from_msg(cv.ground_estimate_to_msg(ground, TICK_NS), TICK_NS) == ground
    est = ParameterEstimate(tick=6, theta_hat=np.array([0.001, 1.2, 0.007, 0.92]), s_m_s=np.array([1e-3, -2e-3]))
    back = decode.parameter_estimate_from_msg(cv.parameter_estimate_to_msg(est, TICK_NS), TICK_NS)
    np.testing.assert_array_equal(back.theta_hat, est.theta_hat)
    np.testing.assert_array_equal(back.s_m_s, est.s_m_s)
    cmd = TorqueCommand(tick=3, tau_d_n_m=np.array([-3.3, 1.4]))
    np.testing.assert_array_equal(
        decode.torque_command_from_msg(cv.torque_command_to_msg(cmd, TICK_NS), TICK_NS).tau_d_n_m, cmd.tau_d_n_m
    )
    valve = ValveCommand(tick=11, current_a=np.array([0.02, -0.0031]), saturated=np.array([True, False]))
    back_v = decode.valve_command_from_msg(cv.valve_command_to_msg(valve, TICK_NS), TICK_NS)
    np.testing.assert_array_equal(back_v.current_a, valve.current_a)
    assert back_v.saturated.tolist() == [True, False] and back_v.tick == 11


def test_sample_without_the_optional_parts_has_zeros() -> None:
    sample = SensorSample(
        tick=1,
        q_rad=np.ones(2),
        qd_rad_s=np.ones(2),
        tau_n_m=np.ones(2),
        pressure_pa=np.ones(2),
        wrench_raw_n=np.ones(2),
        in_contact=True,
        slipping=True,
        belt_position_m=1.0,
    )
    js, _, _, _ = cv.sample_to_msgs(sample, TICK_NS)
    back = decode.sample_from_msgs(js, tick_ns=TICK_NS)
    np.testing.assert_array_equal(back.pressure_pa, np.zeros(2))
    np.testing.assert_array_equal(back.wrench_raw_n, np.zeros(2))
    assert not back.in_contact


@pytest.mark.parametrize("tick", [0, 7999])
def test_clock_stamp_matches_the_samples(tick: int) -> None:
    assert (
        cv.stamp_of_tick(tick, TICK_NS)
        == cv.sample_to_msgs(
            SensorSample(tick, np.zeros(2), np.zeros(2), np.zeros(2), np.zeros(2), np.zeros(2), False, False, 0.0),
            TICK_NS,
        )[0].header.stamp
    )
