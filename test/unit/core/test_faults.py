"""A scenario's faults in the reference run (sap_leg.core.reference_run): each block stopped for a window
acts on its consumers through their watchdogs as on a realtime graph, judged by the age in ticks of their
newest input; a restarted block starts from its configured start; the leg comes back onto the gait and
section 4.2's claim holds again after it. A run without faults is the nominal run."""

from __future__ import annotations

import numpy as np
import pytest

from sap_leg.core.config import ConfigError, load_scenario, with_settings
from sap_leg.core.metrics import fault_windows, scenario_metrics
from sap_leg.core.reference_run import simulate
from sap_leg.core.signals import Phase

TICK = 1e-3


def _run(stage12, fault: str, duration_s: float):
    scenario = with_settings(stage12, [f"faults=[{fault}]"])
    trace = simulate(scenario=scenario, duration_s=duration_s).trace
    return scenario, trace, scenario_metrics(trace, scenario, duration_s=duration_s, wall_s=0.0)


def _ticks(mask: np.ndarray) -> np.ndarray:
    return np.flatnonzero(mask)


def test_a_frozen_valve_loop_leaves_the_plant_its_last_currents_for_its_timeout_then_zero(stage12) -> None:
    first, after = 2300, 2800
    _, trace, _ = _run(stage12, f"{{block: valve_loop, from_s: {first * TICK}, for_s: {(after - first) * TICK}}}", 3.0)
    timeout = round(stage12.safety.current_timeout_s / TICK)
    safe = _ticks(trace["safe_state"])
    # its last currents (tick first - 1) are applied while at most `timeout` ticks old
    assert safe[0] == first - 1 + timeout + 1 and safe[-1] == after - 1 and len(safe) == safe[-1] - safe[0] + 1
    np.testing.assert_array_equal(trace["i"][first:after], np.repeat(trace["i"][first - 1 : first], after - first, 0))


def test_a_frozen_controller_puts_the_valve_loop_in_its_safe_state_after_its_timeout(stage12) -> None:
    first, after = 2301, 2799  # control ticks every 3: its last command is of tick 2298
    _, trace, _ = _run(stage12, f"{{block: controller, from_s: {first * TICK}, for_s: {(after - first) * TICK}}}", 3.0)
    timeout = round(stage12.safety.torque_command_timeout_s / TICK)
    safe = _ticks(trace["safe_state"])
    resumed = after + (-after % 3)  # its first run: the first control tick after the window
    assert safe[0] == 2298 + timeout + 1 and safe[-1] == resumed - 1
    np.testing.assert_array_equal(trace["i"][safe], 0.0)  # the valve loop's safe output: zero currents
    np.testing.assert_array_equal(
        trace["theta_hat"][first:resumed], np.repeat(trace["theta_hat"][first : first + 1], resumed - first, 0)
    )


def test_a_frozen_coordinator_makes_the_controller_command_zero_torque_and_then_re_enters(stage12) -> None:
    first, after = 2301, 2601
    _, trace, _ = _run(stage12, f"{{block: coordinator, from_s: {first * TICK}, for_s: {(after - first) * TICK}}}", 3.0)
    timeout = round(stage12.safety.reference_timeout_s / TICK)
    zero_torque = _ticks(np.all(trace["tau_d"] == 0.0, axis=1) & (trace["t"] > 1.0))
    # its last reference is of tick 2298; the controller's first zero command is the first control tick
    # beyond the timeout, its last one the control tick before the coordinator runs again
    assert zero_torque[0] == 2298 + 3 * -(-(timeout + 1) // 3)
    assert zero_torque[-1] == after + (-after % 3) - 1
    theta = trace["theta_hat"][zero_torque[0] : zero_torque[-1] + 1]
    np.testing.assert_array_equal(theta, np.repeat(theta[:1], len(theta), 0))  # no adaptation in its safe state
    assert trace["phase"][after + (-after % 3)] == Phase.RECOVERY  # a gap in its runs: it re-enters


def test_a_restarted_controller_starts_from_its_configured_estimate(stage12) -> None:
    first, after = 2301, 2601
    _, trace, _ = _run(
        stage12, f"{{block: controller, from_s: {first * TICK}, for_s: {(after - first) * TICK}, kind: restart}}", 3.0
    )
    resumed = after + (-after % 3)
    assert not np.allclose(trace["theta_hat"][resumed - 1], stage12.controller.theta_hat_0)
    np.testing.assert_array_equal(trace["theta_hat"][resumed], stage12.controller.theta_hat_0)


@pytest.mark.parametrize("block", ["valve_loop", "controller", "coordinator"])
@pytest.mark.parametrize("kind", ["freeze", "restart"])
def test_after_a_two_second_fault_the_leg_is_back_on_the_gait_and_the_force_claim_holds(
    stage12, block: str, kind: str
) -> None:
    """Section 4.2's claim after the fault: the last contact's force error under 0.5 N, no safe state
    after the fault, and back on the gait through at most one recovery window."""
    scenario, trace, metrics = _run(stage12, f"{{block: {block}, from_s: 4.3, for_s: 2.0, kind: {kind}}}", 14.0)
    assert metrics["force_err_last_N"] < 0.5
    assert not np.any(trace["safe_state"][trace["t"] >= 6.3 + 0.011])
    back = metrics["back_on_gait_s"]
    assert back is not None and back < 10.0 + 1e-9 and not np.any(trace["phase"][trace["t"] >= back] == Phase.RECOVERY)
    kinds = [kind for kind, _, _ in fault_windows(trace)]
    assert kinds.count("safe_state") == (0 if block == "coordinator" else 1)


def test_a_run_without_faults_has_no_fault_window(paper_runs) -> None:
    for run in paper_runs.values():
        assert fault_windows(run["trace"]) == []
        assert run["metrics"]["back_on_gait_s"] is None and run["metrics"]["recoveries"] == 0


@pytest.mark.parametrize(
    ("setting", "message"),
    [
        ("faults=[{block: plant, from_s: 5.0, for_s: 1.0}]", r"faults\[0\]\): key 'block': value 'plant'"),
        ("faults=[{block: controller, from_s: 0.0, for_s: 1.0}]", r"faults\[0\]\): key 'from_s': value 0.0"),
        ("faults=[{block: controller, from_s: 5.0, for_s: -1.0}]", r"faults\[0\]\): key 'for_s': value -1.0"),
        ("faults=[{block: controller, from_s: 5.0, for_s: 1.0, kind: reboot}]", r"key 'kind': value 'reboot'"),
        ("faults=[{block: controller, from_s: 5.0}]", r"faults\[0\]\): missing key 'for_s'"),
        ("faults=[{block: controller, from_s: 5.0, for_s: 1.0, when: 3}]", r"faults\[0\]\): unknown key 'when'"),
        ("faults=[controller]", r"faults\[0\]': expected a mapping"),
        ("faults=7", r"expected faults=\["),
        ("faults.0.for_s=2.0", r"the scenario has 0 faults; faults.0 does not exist"),
        ("faults.x.for_s=2.0", r"expected faults.N.key=VALUE"),
    ],
)
def test_a_bad_fault_is_refused_naming_it(stage12, setting: str, message: str) -> None:
    with pytest.raises(ConfigError, match=message):
        with_settings(stage12, [setting])


def test_a_bad_fault_in_a_scenario_file_names_the_file_and_the_entry(tmp_path) -> None:
    path = tmp_path / "bad_fault.yaml"
    path.write_text(
        "faults:\n  - {block: valve_loop, from_s: 5.0, for_s: 2.0}\n  - {block: plant, from_s: 1.0, for_s: 1.0}\n"
    )
    with pytest.raises(ConfigError, match=rf"{path} \(faults\[1\]\): key 'block': value 'plant' is not allowed"):
        load_scenario(str(path))
    path.write_text("faults: {block: valve_loop}\n")
    with pytest.raises(ConfigError, match=rf"{path}: key 'faults': expected a list"):
        load_scenario(str(path))


def test_a_torque_limit_beyond_what_the_actuator_delivers_is_refused(stage12) -> None:
    with pytest.raises(
        ConfigError, match=r"key 'controller.torque_limit_n_m': value \[15.0, 16.0\].*G/B_hat x i_max = 15 N m"
    ):
        with_settings(stage12, ["controller.torque_limit_n_m=[15.0, 16.0]"])
    assert with_settings(stage12, ["controller.torque_limit_n_m=[10.0, 15.0]"]).controller.torque_limit_n_m == (
        10.0,
        15.0,
    )
