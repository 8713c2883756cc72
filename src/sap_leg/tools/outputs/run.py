"""Writing a run's outputs: metrics.json, trace.npz and the figures, from a trace and its scenario."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np

from sap_leg.core.config import Scenario
from sap_leg.core.metrics import scenario_metrics
from sap_leg.core.plant import theta_true
from sap_leg.tools.outputs.figures import write_figures

__all__ = ["write_run_outputs"]


def write_run_outputs(
    out_dir: Path,
    trace: dict[str, np.ndarray],
    scenario: Scenario,
    *,
    duration_s: float,
    wall_s: float,
    title: str,
    gain_changes: list[dict[str, Any]] | None = None,
    extra: dict[str, Any] | None = None,
) -> dict[str, Any]:
    """Write metrics.json, trace.npz and the PNG figures into ``out_dir``; returns the metrics.
    ``gain_changes``: live parameter changes of a recorded run ({t_s, node, parameters}), listed in the
    metrics and marked in the figures; ``extra``: more keys of metrics.json (a recording's realtime verdict)."""
    out_dir.mkdir(parents=True, exist_ok=True)
    metrics = scenario_metrics(trace, scenario, duration_s=duration_s, wall_s=wall_s)
    metrics["gain_changes"] = list(gain_changes or [])  # the reference run: none
    metrics.update(extra or {})
    (out_dir / "metrics.json").write_text(json.dumps(metrics, indent=2) + "\n", encoding="utf-8")
    np.savez_compressed(out_dir / "trace.npz", **trace)  # type: ignore[arg-type]  # numpy's stub reads **kwds as allow_pickle
    p = scenario.plant
    write_figures(
        trace,
        out_dir,
        title=title,
        truth={
            "theta": theta_true(p),
            "K_e_eff": metrics["ground_true"]["K_e_eff"],
            "y_e": p.ground_height_m,
            "current_limit_A": scenario.valve_loop.current_limit_a,
        },
        marks=[
            (c["t_s"], f"{c['node'].rsplit('/', 1)[-1]}: " + ", ".join(c["parameters"])) for c in gain_changes or []
        ],
    )
    return metrics
