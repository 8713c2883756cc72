"""Shared fixtures: the project's scenarios, loaded once per test session."""

from __future__ import annotations

import numpy as np
import pytest

from sap_leg.core.config import Scenario, load_scenario
from sap_leg.core.plant import plant_parameter_vector
from sap_leg.core.reference_run import simulate


@pytest.fixture(scope="session")
def stage12() -> Scenario:
    return load_scenario("stage12")


@pytest.fixture(scope="session")
def plant_vector(stage12: Scenario) -> np.ndarray:
    return plant_parameter_vector(stage12.plant)


@pytest.fixture(scope="session")
def paper_runs() -> dict[str, dict]:
    """The four scenarios of section 4, 8 s each, with their metrics."""
    from sap_leg.core.metrics import scenario_metrics

    out = {}
    for name in ("exact", "fixed", "stage1", "stage12"):
        scenario = load_scenario(name)
        result = simulate(scenario=scenario, duration_s=8.0)
        out[name] = {"trace": result.trace, "metrics": scenario_metrics(result.trace, scenario, duration_s=8.0, wall_s=result.wall_s)}
    return out
