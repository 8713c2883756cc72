"""The compiled reference run against the block objects stepped one call at a time, as the nodes step
them: the same trace bit for bit, on every path of the loop (noise, command lag, a stiffness step, the
fixed law, the trapezoidal s, the projection, a frozen, a restarted block and the recovery they lead
to), and the same errors."""

from __future__ import annotations

import numpy as np
import pytest

from sap_leg.core.config import load_scenario, with_settings
from sap_leg.core.reference_run import simulate, simulate_blocks


@pytest.mark.parametrize(
    ("name", "settings", "duration_s"),
    [
        ("stage12", [], 3.0),
        ("stage12_noise", [], 3.0),
        ("stage12_lag", [], 3.0),
        ("stage12_soft_ground", [], 5.0),  # the stiffness steps at 4.5 s
        ("fixed", [], 2.0),
        ("stage12", ["controller.s_integration=trapezoid"], 2.0),
        ("stage12_noise", ["controller.projection_enabled=true", "plant.velocity_noise_rad_s=0.5"], 3.0),
        ("stage12", ["faults=[{block: valve_loop, from_s: 2.3, for_s: 0.5}]"], 4.2),
        ("stage12", ["faults=[{block: controller, from_s: 2.3, for_s: 0.4, kind: restart}]"], 4.2),
        ("stage12_lag", ["faults=[{block: coordinator, from_s: 2.3, for_s: 0.3}]"], 4.2),
    ],
)
def test_compiled_loop_equals_the_blocks_stepped_as_the_nodes_step_them(
    name: str, settings: list[str], duration_s: float
) -> None:
    scenario = with_settings(load_scenario(name), settings)
    compiled = simulate(scenario=scenario, duration_s=duration_s).trace
    blocks = simulate_blocks(scenario=scenario, duration_s=duration_s).trace
    assert compiled.keys() == blocks.keys()
    for field, values in blocks.items():
        assert compiled[field].dtype == values.dtype, field
        np.testing.assert_array_equal(compiled[field], values, err_msg=field)
    assert len(compiled["t"]) == round(duration_s / scenario.schedule.tick_s)


def test_a_diverging_run_fails_alike_in_both() -> None:
    # RK4 at 1 ms on a 1e7 N/m sensor (omega dt ~ 6, beyond RK4's ~2.8): the plant's state blows up (with RK4
    # at 1 ms alone the run stays finite since tau_d is saturated: the limp-in-thrashing leg is bounded)
    scenario = with_settings(
        load_scenario("stage12"), ["plant.integration_substeps=1", "plant.sensor_stiffness_n_per_m=1.0e+7"]
    )
    for run in (simulate, simulate_blocks):
        with pytest.raises(ValueError, match=r"valve currents must be finite, got \[nan nan\]"):
            run(scenario=scenario, duration_s=2.0)


@pytest.mark.parametrize("duration_s", [0.0, -1.0, float("nan")])
def test_a_duration_that_is_not_positive_is_refused(duration_s: float) -> None:
    for run in (simulate, simulate_blocks):
        with pytest.raises(ValueError, match="duration must be > 0 s"):
            run(scenario=load_scenario("stage12"), duration_s=duration_s)
