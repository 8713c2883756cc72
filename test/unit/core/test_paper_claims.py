"""Section 4's claims from the four reference runs (8 s each), as issue 2 states them.

The thresholds are the paper's qualitative claims made numeric, and eq (6)'s closed form; they are
not fitted to this model's output.
"""

from __future__ import annotations

import numpy as np
import pytest

K_R, K_EF = 225.0, 1.0 / (1.0 / 2.0e5 + 1.0 / 4.0e4)
GROUND_ERROR_M = 0.02
EQ6_GROUND_FORCE_N = K_R * K_EF / (K_R + K_EF) * GROUND_ERROR_M  # 4.44 N


def test_every_run_measured_each_planned_contact(paper_runs: dict, stage12) -> None:
    """The loops over force_err_contact_N below are not vacuous: each 8 s run holds every contact phase
    planned in it (touchdowns at T0 + T_sw + k (T_sw + T_c) before 8 s: 3, 5 and 7 s)."""
    p = stage12.coordinator
    planned = sum(1 for k in range(10) if p.initial_phase_s + p.swing_s + k * (p.swing_s + p.contact_s) < 8.0)
    assert planned == 3
    for name, run in paper_runs.items():
        assert len(run["metrics"]["force_err_contact_N"]) == planned, name


def test_exact_knowledge_tracks_position_and_force(paper_runs: dict) -> None:
    m = paper_runs["exact"]["metrics"]
    assert m["pos_rms_free_m"] < 1.5e-3
    assert all(abs(e) < 0.5 for e in m["force_err_contact_N"])


def test_fixed_law_keeps_a_position_error_and_a_ground_force_error(paper_runs: dict) -> None:
    fixed, exact = paper_runs["fixed"]["metrics"], paper_runs["exact"]["metrics"]
    assert fixed["pos_rms_free_m"] > 3 * exact["pos_rms_free_m"]
    # eq (6)'s ground term less the gravity over-compensation (DESIGN.md measured +2.4 N): positive, below eq (6)
    assert all(1.0 < e < EQ6_GROUND_FORCE_N for e in fixed["force_err_contact_N"])


def test_stage1_cuts_position_error_and_keeps_the_ground_force_error_of_eq6(paper_runs: dict) -> None:
    stage1, fixed = paper_runs["stage1"]["metrics"], paper_runs["fixed"]["metrics"]
    assert stage1["pos_rms_free_m"] <= (2.0 / 3.0) * fixed["pos_rms_free_m"]
    for err in stage1["force_err_contact_N"]:
        assert err == pytest.approx(EQ6_GROUND_FORCE_N, abs=0.5)


def test_stage2_removes_the_force_error_and_finds_the_ground(paper_runs: dict) -> None:
    m12, m1 = paper_runs["stage12"]["metrics"], paper_runs["stage1"]["metrics"]
    assert m12["force_err_last_N"] < 1.0
    assert m12["force_err_last_N"] < m1["force_err_last_N"] / 5.0
    assert m12["ground_hat_final"]["y_e"] == pytest.approx(m12["ground_true"]["y_e"], abs=2e-3)


def test_stage2_slips_clearly_less(paper_runs: dict) -> None:
    m = {name: paper_runs[name]["metrics"]["slip_fraction"] for name in ("fixed", "stage1", "stage12")}
    assert m["stage12"] < 0.75 * m["fixed"]
    assert m["stage12"] < 0.75 * m["stage1"]


def test_stage1_estimates_the_masses(paper_runs: dict) -> None:
    """m1 converges; m2 within 25% (it drifts up in contact, DESIGN.md section 5); I1 does not converge."""
    theta = np.asarray(paper_runs["stage12"]["metrics"]["theta_hat_final"])
    truth = np.asarray(paper_runs["stage12"]["metrics"]["theta_true"])
    assert theta[1] == pytest.approx(truth[1], rel=0.05)
    assert theta[3] == pytest.approx(truth[3], rel=0.25)


def test_runs_are_deterministic(paper_runs: dict) -> None:
    from sap_leg.core.config import load_scenario
    from sap_leg.core.reference_run import simulate

    again = simulate(scenario=load_scenario("stage12"), duration_s=8.0).trace
    for name, values in paper_runs["stage12"]["trace"].items():
        np.testing.assert_array_equal(values, again[name], err_msg=name)


def test_trace_has_the_issues_fields_at_1_khz(paper_runs: dict) -> None:
    trace = paper_runs["stage12"]["trace"]
    assert trace["t"].shape == (8000,)
    np.testing.assert_allclose(np.diff(trace["t"]), 1e-3, atol=1e-12)
    for name in ("q", "qd", "x", "x_d", "F_e", "F_d", "tau", "i"):
        assert trace[name].shape == (8000, 2), name
    assert trace["theta_hat"].shape == (8000, 4) and trace["ground_hat"].shape == (8000, 2)
    assert trace["contact"].dtype == bool and trace["slip"].dtype == bool and trace["phase"].dtype.kind == "i"
