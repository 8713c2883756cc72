"""The cross-check of the two plant backends on the paper's bench: ``sapleg crosscheck``.

The four paper scenarios (exact, fixed, stage1, stage12) run in process on ``plant.backend: numba`` and
``mujoco``, everything else the same; one table compares what the paper's figures show: the free-motion
position error, the force error of the last contact, the slip fraction, the touchdown instants and the
peak valve current. Each row has its tolerance (issue 20's for the first three; the last two chosen
here, see TOLERANCES) and says whether the two agree within it.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

__all__ = ["PAPER_SCENARIOS", "Row", "TOLERANCES", "crosscheck", "main", "touchdowns", "write_crosscheck"]

PAPER_SCENARIOS = ("exact", "fixed", "stage1", "stage12")
TOUCHDOWN_AIR_S = 0.05  # s: a touchdown comes from the air (a swing), not from a bounce
TOUCHDOWN_HOLD_S = 0.005  # s: and carries the pad for 5 ticks at least (not a grazing blip)

# metric -> (absolute tolerance, relative tolerance, unit of the printed value, scale to that unit);
# a row agrees when |numba - mujoco| <= max(absolute, relative x |numba|)
TOLERANCES: dict[str, tuple[float, float, str, float]] = {
    "pos_rms_free_m": (0.0, 0.25, "mm", 1e3),  # issue 20: 25%
    "force_err_last_N": (0.2, 0.20, "N", 1.0),  # issue 20: 0.2 N, 20% where it is larger
    "slip_fraction": (0.05, 0.0, "%", 1e2),  # issue 20: 5 points
    # the touchdown instants (see touchdowns); two control periods (2 x 3 ms): a touchdown that the
    # controller sees one sample apart is the same touchdown
    "touchdown_max_dt_s": (0.006, 0.0, "ms", 1e3),
    "current_peak_A": (0.0, 0.10, "mA", 1e3),  # 10%: 2 mA of the 20 mA limit at the paper's peaks
}


@dataclass(frozen=True)
class Row:
    """One metric of one scenario on both backends."""

    scenario: str
    metric: str
    numba: float  # for touchdown_max_dt_s: the number of numba's touchdowns
    mujoco: float  # for touchdown_max_dt_s: the largest difference of matched touchdown instants (s)

    @property
    def is_instants(self) -> bool:
        return self.metric == "touchdown_max_dt_s"

    @property
    def difference(self) -> float:
        return self.mujoco if self.is_instants else abs(self.numba - self.mujoco)

    @property
    def tolerance(self) -> float:
        absolute, relative, _, _ = TOLERANCES[self.metric]
        return max(absolute, relative * abs(self.numba))

    @property
    def agrees(self) -> bool:
        return math.isfinite(self.difference) and self.difference <= self.tolerance


def touchdowns(trace: dict[str, np.ndarray], after_s: float) -> np.ndarray:
    """The touchdown instants (s) from ``after_s`` on: contact onsets after at least TOUCHDOWN_AIR_S in the
    air that last at least TOUCHDOWN_HOLD_S (a bounce or a grazing blip of a tick or two is not one)."""
    t, contact = trace["t"], trace["contact"].astype(bool)
    edges = np.flatnonzero(np.diff(contact.astype(np.int8))) + 1  # every change of contact
    changes = np.concatenate(([0], edges, [t.size]))
    instants = []
    for i in range(1, changes.size - 1):
        start, end = changes[i], changes[i + 1]
        if not contact[start]:
            continue
        air = t[start] - t[changes[i - 1]] if not contact[changes[i - 1]] else 0.0
        held = t[end - 1] - t[start]
        if air >= TOUCHDOWN_AIR_S and held >= TOUCHDOWN_HOLD_S and t[start] >= after_s - 1e-9:
            instants.append(t[start])
    return np.asarray(instants, dtype=np.float64)


def _touchdown_gap(numba: np.ndarray, mujoco: np.ndarray) -> float:
    """The largest difference (s) of matched touchdowns (inf: the backends have different numbers of them)."""
    if numba.size != mujoco.size:
        return math.inf
    return float(np.max(np.abs(numba - mujoco))) if numba.size else 0.0


def crosscheck(scenarios: tuple[str, ...] = PAPER_SCENARIOS, duration_s: float = 8.0) -> list[Row]:
    """Run each scenario on both backends (in process) and compare them."""
    from sap_leg.core.config import load_scenario, with_settings
    from sap_leg.core.metrics import scenario_metrics
    from sap_leg.core.reference_run import simulate

    rows: list[Row] = []
    for name in scenarios:
        metrics: dict[str, dict[str, Any]] = {}
        downs: dict[str, np.ndarray] = {}
        for backend in ("numba", "mujoco"):
            scenario = with_settings(load_scenario(name), [f"plant.backend={backend}"])
            result = simulate(scenario=scenario, duration_s=duration_s)
            metrics[backend] = scenario_metrics(result.trace, scenario, duration_s=duration_s, wall_s=result.wall_s)
            downs[backend] = touchdowns(result.trace, scenario.coordinator.initial_phase_s)
        for metric in TOLERANCES:
            if metric == "touchdown_max_dt_s":
                gap = _touchdown_gap(downs["numba"], downs["mujoco"])
                rows.append(Row(name, metric, float(downs["numba"].size), gap))
                continue
            values = [metrics[b][metric] for b in ("numba", "mujoco")]
            rows.append(Row(name, metric, *(math.nan if v is None else float(v) for v in values)))
    return rows


def table(rows: list[Row]) -> str:
    """The rows as a Markdown table (values in the unit of TOLERANCES)."""
    lines = [
        "| scenario | metric | numba | mujoco | difference | tolerance | agrees |",
        "|---|---|---:|---:|---:|---:|---|",
    ]
    for r in rows:
        _, _, unit, scale = TOLERANCES[r.metric]
        name = r.metric.removesuffix("_m").removesuffix("_N").removesuffix("_A").removesuffix("_s")
        if r.is_instants:  # the values are the instants themselves: counts and the largest gap
            numba, mujoco = f"{r.numba:.0f} touchdowns", "-"
        else:
            numba, mujoco = f"{r.numba * scale:.3f}", f"{r.mujoco * scale:.3f}"
        lines.append(
            f"| {r.scenario} | {name} ({unit}) | {numba} | {mujoco} | {r.difference * scale:.3f} | "
            f"{r.tolerance * scale:.3f} | {'yes' if r.agrees else 'NO'} |"
        )
    return "\n".join(lines)


def write_crosscheck(rows: list[Row], out_dir: Path) -> None:
    """``crosscheck.md`` (the table) and ``crosscheck.json`` (the values, SI units) into ``out_dir``."""
    out_dir.mkdir(parents=True, exist_ok=True)
    (out_dir / "crosscheck.md").write_text(table(rows) + "\n")
    entries = [
        {
            "scenario": r.scenario,
            "metric": r.metric,
            "numba": None if math.isnan(r.numba) else r.numba,
            "mujoco": None if math.isnan(r.mujoco) else r.mujoco,
            "difference": r.difference if math.isfinite(r.difference) else None,
            "tolerance": r.tolerance,
            "agrees": r.agrees,
        }
        for r in rows
    ]
    (out_dir / "crosscheck.json").write_text(json.dumps(entries, indent=1) + "\n")


def main(argv: list[str] | None = None, prog: str | None = None) -> int:
    """Print the table, write it; exit 0 when every row agrees, 1 when one does not, 2 on bad input."""
    parser = argparse.ArgumentParser(
        prog=prog, description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument(
        "--scenario",
        action="append",
        help=f"a scenario to compare (repeatable; default the paper's: {', '.join(PAPER_SCENARIOS)})",
    )
    parser.add_argument("--duration", type=float, default=8.0, help="simulated time per run in s (default 8)")
    parser.add_argument("--out", default="out/crosscheck", help="output directory (default out/crosscheck/)")
    args = parser.parse_args(argv)
    if not args.duration > 0.0:
        parser.error(f"--duration must be > 0 s, got {args.duration:g}")
    from sap_leg.core.config import ConfigError

    try:
        rows = crosscheck(tuple(args.scenario or PAPER_SCENARIOS), args.duration)
    except ConfigError as exc:
        print(f"{prog or 'crosscheck'}: error: {exc}", file=sys.stderr)
        return 2
    write_crosscheck(rows, Path(args.out))
    print(table(rows))
    failed = [f"{r.scenario} {r.metric}" for r in rows if not r.agrees]
    print(f"{len(rows) - len(failed)} of {len(rows)} rows agree; wrote {args.out}/crosscheck.md, crosscheck.json")
    if failed:
        print("outside the tolerance: " + ", ".join(failed))
    return 1 if failed else 0
