"""Metrics on a synthetic trace whose answers are known in closed form."""

from __future__ import annotations

import numpy as np
import pytest

from sap_leg.core.metrics import compute_metrics
from sap_leg.core.signals import Phase
from sap_leg.core.trace import TRACE_FIELDS


def synthetic_trace() -> dict[str, np.ndarray]:
    """6 s at 1 kHz: initial 0-2 s, swing 2-3, contact 3-4, swing 4-5, contact 5-6."""
    n = 6000
    t = np.arange(n) * 1e-3
    trace = {name: np.zeros((n, *shape), dtype=kind) for name, (shape, kind) in TRACE_FIELDS.items()}
    trace["t"] = t
    start = np.where(t < 2.0, 0.0, 2.0 + np.floor(t - 2.0))
    phase = np.where(t < 2.0, Phase.INITIAL, np.where(((t - 2.0) // 1.0) % 2 == 0, Phase.SWING, Phase.CONTACT))
    trace["phase"], trace["phase_start"] = phase, start
    swing, contact = phase == Phase.SWING, phase == Phase.CONTACT
    trace["x_d"][swing, 0] = 0.003  # 3 mm error in every swing sample
    trace["contact"] = contact.copy()
    trace["contact"][(t >= 4.5) & (t < 4.6)] = True  # 100 ms of the second swing on the belt
    trace["contact"][(t >= 3.0) & (t < 3.05)] = False  # 50 ms of the first contact in the air
    trace["slip"] = trace["contact"] & (t >= 5.9)  # the last 100 ms of contact slip
    trace["F_d"][contact, 1] = 20.0
    trace["F_e"][contact, 1] = np.where(t[contact] < 5.0, 22.0, 19.5)  # errors +2 and -0.5 N
    trace["saturated"][:60, 0] = True
    trace["ground_hat"][:] = (3.3e4, -0.49)
    return trace


@pytest.fixture(scope="module")
def metrics() -> dict:
    return compute_metrics(
        synthetic_trace(),
        scenario="synthetic",
        duration_s=6.0,
        wall_s=0.5,
        initial_phase_s=2.0,
        contact_s=1.0,
        theta_true=np.array([0.009, 1.2, 0.006, 0.8]),
        ground_true={"K_e": 2e5, "K_e_eff": 3.33e4, "y_e": -0.48},
    )


def test_force_error_per_contact_phase(metrics: dict) -> None:
    assert metrics["force_err_contact_N"] == pytest.approx([2.0, -0.5])
    assert metrics["force_err_last_N"] == pytest.approx(0.5)


def test_free_motion_rms_leaves_out_settling_and_contact(metrics: dict) -> None:
    assert metrics["pos_rms_free_m"] == pytest.approx(0.003)


def test_fractions(metrics: dict) -> None:
    in_contact_after_2s = 2000 - 50 + 100
    assert metrics["slip_fraction"] == pytest.approx(100 / in_contact_after_2s)
    assert metrics["no_contact_fraction"] == pytest.approx(50 / 2000)
    assert metrics["swing_contact_fraction"] == pytest.approx(100 / 2000)
    assert metrics["current_saturation_fraction"] == pytest.approx(60 / 6000)
    assert metrics["real_time_factor"] == pytest.approx(12.0)


def test_a_piece_of_a_run_counts_only_the_phases_it_holds() -> None:
    trace = {k: v[3500:] for k, v in synthetic_trace().items()}  # starts mid first contact
    m = compute_metrics(
        trace,
        scenario="piece",
        duration_s=2.5,
        wall_s=0.1,
        initial_phase_s=2.0,
        contact_s=1.0,
        theta_true=np.zeros(4),
        ground_true={"K_e": 1.0, "K_e_eff": 1.0, "y_e": 0.0},
    )
    assert m["force_err_contact_N"] == pytest.approx([-0.5])


def test_a_contact_phase_with_a_hole_in_the_recording_is_not_judged() -> None:
    trace = synthetic_trace()
    keep = ~((trace["t"] >= 5.1) & (trace["t"] < 5.9))  # the second contact's middle lost
    trace = {k: v[keep] for k, v in trace.items()}
    m = compute_metrics(
        trace,
        scenario="holes",
        duration_s=6.0,
        wall_s=0.5,
        initial_phase_s=2.0,
        contact_s=1.0,
        theta_true=np.zeros(4),
        ground_true={"K_e": 1.0, "K_e_eff": 1.0, "y_e": 0.0},
    )
    assert m["force_err_contact_N"] == pytest.approx([2.0])
    import json

    json.dumps(m, allow_nan=False)  # nothing NaN left in the file


def test_recovery_ends_with_the_windows_the_fault_caused_not_a_later_one() -> None:
    from sap_leg.core.metrics import RECOVERY_FOLLOW_S, recovery_end_s

    windows = [("safe_state", 4.3, 5.3), ("recovery", 5.1, 8.0), ("safe_state", 12.0, 12.01)]
    assert recovery_end_s(windows, 4.3, 5.3) == 8.0  # the step the stall led to, not the trip at 12 s
    assert recovery_end_s([("recovery", 5.3 + RECOVERY_FOLLOW_S - 0.1, 8.0)], 4.3, 5.3) == 8.0
    assert recovery_end_s([("recovery", 5.3 + RECOVERY_FOLLOW_S + 0.1, 8.0)], 4.3, 5.3) == 5.3
    assert recovery_end_s([], 4.3, 5.3) == 5.3
