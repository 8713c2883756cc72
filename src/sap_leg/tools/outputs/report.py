"""``sapleg report RUN... --out DIR``: several runs side by side in one self-contained HTML page: the
metrics table and overlaid figures (e.g. fixed law vs stage I vs stages I+II, the paper's Figs 8, 11, 14
on one axis set). A RUN is a ``simulate``/``analyze`` output directory or a bag (analysed first)."""

from __future__ import annotations

import base64
import html
import io
import json
from pathlib import Path
from typing import Any

import numpy as np

from sap_leg.tools.outputs.summary import ROWS as SUMMARY_ROWS

__all__ = ["write_report"]

ROWS = (*SUMMARY_ROWS, ("no_contact_fraction", "planned contact in the air", "%", 100.0))


def _figure(
    runs: list[tuple[str, dict[str, np.ndarray]]],
    title: str,
    panels: list[tuple[str, str, str, int | None, str | None]],
) -> str:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(len(panels), 1, figsize=(10, 2.8 * len(panels)), sharex=True, squeeze=False)
    for ax, (field, label, unit, column, reference) in zip(axes[:, 0], panels):
        if reference == "F_d":  # the force profile is the same in every run
            t, data = runs[0][1]["t"], runs[0][1][reference]
            ax.plot(t, data if column is None else data[:, column], "k--", lw=1, label="reference")
        for name, trace in runs:
            data = trace[field]
            line = ax.plot(trace["t"], (data if column is None else data[:, column]).astype(float), lw=1, label=name)[0]
            if reference is not None and reference != "F_d":  # each run's own reference (stage II moves it)
                ref = trace[reference]
                ax.plot(
                    trace["t"],
                    ref if column is None else ref[:, column],
                    "--",
                    lw=0.8,
                    color=line.get_color(),
                    label=f"{name} reference",
                )
        ax.set_ylabel(f"{label} ({unit})")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8, loc="upper right")
    axes[-1, 0].set_xlabel("t (s)")
    fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=100)
    plt.close(fig)
    return "data:image/png;base64," + base64.b64encode(buf.getvalue()).decode("ascii")


def _realtime_mark(metrics: dict[str, Any]) -> str:
    """The column heading's mark of a realtime recording that did not hold realtime (analyze's verdict)."""
    held = metrics.get("realtime", {}).get("realtime_held")
    return "<br>(realtime NOT held)" if held is False else ""


def write_report(runs: list[tuple[str, Path]], out_dir: Path) -> Path:
    """Write ``out_dir/report.html`` for ``(name, run directory)`` pairs; returns its path."""
    loaded: list[tuple[str, dict[str, Any], dict[str, np.ndarray]]] = []
    for name, run in runs:
        metrics = json.loads((run / "metrics.json").read_text(encoding="utf-8"))
        with np.load(run / "trace.npz") as npz:
            trace = {k: npz[k] for k in npz.files}
        loaded.append((name, metrics, trace))
    traces = [(name, trace) for name, _, trace in loaded]
    figures = [
        _figure(traces, "contact force F_ey vs the reference F_dy (Figs 8, 11, 14)", [("F_e", "F_ey", "N", 1, "F_d")]),
        _figure(
            traces,
            "foot position vs reference (Figs 7, 10, 13)",
            [("x", "x", "m", 0, "x_d"), ("x", "y", "m", 1, "x_d")],
        ),
        _figure(traces, "contact and slip (Figs 9, 12, 15)", [("slip", "slip", "1 = yes", None, None)]),
        _figure(traces, "ground height estimate (Fig. 18)", [("ground_hat", "y_e_hat", "m", 1, None)]),
        _figure(
            traces,
            "mass estimates (Fig. 17)",
            [("theta_hat", "m1_hat", "kg", 1, None), ("theta_hat", "m2_hat", "kg", 3, None)],
        ),
    ]
    head = "".join(f"<th>{html.escape(name)}{_realtime_mark(metrics)}</th>" for name, metrics, _ in loaded)
    not_held = [name for name, metrics, _ in loaded if _realtime_mark(metrics)]
    warning = (
        f"<p><strong>Realtime not held in {html.escape(', '.join(not_held))}</strong>: those runs' figures are not the"
        " hardware's (their metrics.json holds the verdict's reasons).</p>"
        if not_held
        else ""
    )
    body = []
    for key, label, unit, scale in ROWS:
        cells = []
        for _, metrics, _ in loaded:
            value = metrics.get(key)
            cells.append(f"<td>{value * scale:.2f}</td>" if isinstance(value, (int, float)) else "<td>-</td>")
        body.append(f"<tr><th>{html.escape(label)} ({unit})</th>{''.join(cells)}</tr>")
    body.append(
        "<tr><th>y_e_hat at the end (m)</th>"
        + "".join(f"<td>{m['ground_hat_final']['y_e']:.5f}</td>" for _, m, _ in loaded)
        + "</tr>"
    )
    body.append(
        "<tr><th>theta_hat at the end [I1, m1, I2, m2]</th>"
        + "".join("<td>" + ", ".join(f"{v:.4f}" for v in m["theta_hat_final"]) + "</td>" for _, m, _ in loaded)
        + "</tr>"
    )
    page = f"""<!doctype html>
<html lang="en"><head><meta charset="utf-8"><title>SAP leg: runs side by side</title>
<style>body{{font-family:sans-serif;margin:2em;max-width:1100px}} table{{border-collapse:collapse}}
td,th{{border:1px solid #ccc;padding:4px 10px;text-align:right}} th{{background:#f4f4f4}}
img{{max-width:100%}}</style></head>
<body><h1>SAP leg: runs side by side</h1>
<p>Tzafestas, M'Sirdi, Manamani (1997), section 4. Runs: {html.escape(", ".join(f"{n} ({p})" for n, p in runs))}.</p>
{warning}<h2>Metrics</h2><table><tr><th></th>{head}</tr>{"".join(body)}</table>
<h2>Figures</h2>{"".join(f'<p><img alt="figure" src="{src}"></p>' for src in figures)}
</body></html>
"""
    out_dir.mkdir(parents=True, exist_ok=True)
    path = out_dir / "report.html"
    path.write_text(page, encoding="utf-8")
    return path
