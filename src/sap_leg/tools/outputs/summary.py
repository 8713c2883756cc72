"""Print a table of several runs' metrics.json side by side: ``sapleg summary DIR...``."""

from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import Any

__all__ = ["format_summary", "main"]

ROWS = (
    ("pos_rms_free_m", "free-motion position RMS", "mm", 1e3),
    ("force_err_last_N", "last contact force error", "N", 1.0),
    ("slip_fraction", "slip / in-contact time after 2 s", "%", 100.0),
    ("swing_contact_fraction", "swing time on the belt", "%", 100.0),
    ("current_peak_A", "peak valve current", "mA", 1e3),
    ("current_saturation_fraction", "time at the current limit", "%", 100.0),
    ("wall_s", "wall time of the run", "s", 1.0),
)
"""(metrics.json key, label, unit, scale to the unit) of the rows runs are compared by."""


def format_summary(metrics: list[dict[str, Any]]) -> str:
    """A plain-text table: one column per run, one row per metric."""
    names = [str(m.get("label") or m.get("scenario", "?")) for m in metrics]
    labels = [f"{label} ({unit})" for _, label, unit, _ in ROWS]
    width = max(len(label) for label in labels)
    col = max(12, *(len(n) + 2 for n in names))
    lines = [" " * width + "".join(f"{n:>{col}}" for n in names)]
    for (key, _, _, scale), label in zip(ROWS, labels):
        cells = []
        for m in metrics:
            value = m.get(key)
            cells.append(f"{float(value) * scale:{col}.2f}" if isinstance(value, (int, float)) else f"{'-':>{col}}")
        lines.append(f"{label:<{width}}" + "".join(cells))
    lines.append(
        f"{'y_e_hat final (m)':<{width}}" + "".join(f"{m['ground_hat_final']['y_e']:{col}.4f}" for m in metrics)
    )
    return "\n".join(lines)


def main(argv: list[str] | None = None, prog: str | None = None) -> int:
    """Print the table of the run directories named in ``argv``; exit 2 naming one without metrics.json."""
    parser = argparse.ArgumentParser(prog=prog, description=__doc__)
    parser.add_argument(
        "runs", nargs="+", type=Path, help="simulate/analyze output directories (each with metrics.json)"
    )
    args = parser.parse_args(argv)
    metrics = []
    for d in args.runs:
        try:
            m = json.loads((d / "metrics.json").read_text(encoding="utf-8"))
        except (OSError, ValueError) as exc:
            parser.exit(2, f"{parser.prog}: error: {d}: no readable metrics.json ({exc.__class__.__name__})\n")
        m["label"] = d.name
        metrics.append(m)
    print(format_summary(metrics))
    return 0
