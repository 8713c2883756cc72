"""``sapleg sweep-report DIR``: the maps of a sweep's ``results.parquet``.

- For every pair of varied keys (grid keys with two or more values, and drawn keys, binned): heat maps of
  force_err_last_N and pos_rms_free_m, the mean over seeds (and over the other keys), with the 1.5 N
  contour on the force map, and, for runs with faults, of recovery_time_s (from the fault's end to the
  first tick back on the gait);
- the failure share per value of each key (a run fails with an error, or with |force_err_last| >= 1.5 N);
- the spread over seeds (standard deviation of force_err_last of the runs that differ only by seed);
- for a robot scenario's sweep (columns ``body.*`` and ``lf.*`` ...): force_err_last_N is the worst leg's,
  and the maps are of it, the trunk's worst pitch and its worst height error (the body's bounds);
- PNGs and ``DIR/report.html`` (self-contained, in the style of ``sapleg report``).
"""

from __future__ import annotations

import base64
import html
import io
import itertools
from pathlib import Path
from typing import Any

import numpy as np

__all__ = ["write_sweep_report"]

BINS = 6
"""Bins of a drawn (random) key on a map."""


def _varied(frame: Any) -> list[str]:
    """The scenario keys (block.key and faults.N.key columns) that take more than one value."""
    from sap_leg.core.config import Scenario

    blocks = {*Scenario.SCENARIO_KEYS, "robot"}  # a robot scenario's sweep varies robot.KEY too
    keys = [c for c in frame.columns if "." in c and not c.startswith("theta_hat_final") and c.split(".")[0] in blocks]
    return [k for k in keys if frame[k].nunique() > 1]


def _with_worst_leg(frame: Any) -> Any:
    """A robot's rows (each leg's ``LEG.force_err_last_N``) with ``force_err_last_N``: the worst leg's
    (largest magnitude, its sign kept); a leg's sweep as it is."""
    from sap_leg.core.config.robot import LEGS

    columns = [f"{leg}.force_err_last_N" for leg in LEGS]
    if "force_err_last_N" in frame or not all(c in frame for c in columns):
        return frame
    values = frame[columns].to_numpy(dtype=float)
    worst = np.full(len(frame), np.nan)
    rows = ~np.all(np.isnan(values), axis=1)
    picked = np.nanargmax(np.abs(np.where(np.isnan(values), -np.inf, values))[rows], axis=1)
    worst[rows] = values[rows][np.arange(int(rows.sum())), picked]
    return frame.assign(force_err_last_N=worst)


def _levels(frame: Any, key: str) -> tuple[Any, list[str]]:
    """A column of level indices for ``key`` and their labels (distinct values, or bins of a drawn key)."""
    import pandas as pd

    values = frame[key]
    distinct = sorted(values.unique())
    if len(distinct) <= 12:
        return values.map({v: i for i, v in enumerate(distinct)}), [
            f"{v:g}" if isinstance(v, float) else str(v) for v in distinct
        ]
    cut = pd.cut(values, BINS)
    return cut.cat.codes, [f"{c.left:.3g}..{c.right:.3g}" for c in cut.cat.categories]


def _png(fig: Any) -> bytes:
    buffer = io.BytesIO()
    fig.savefig(buffer, format="png", dpi=90)
    return buffer.getvalue()


def write_sweep_report(out: Path) -> Path:
    """Read ``out/results.parquet``, write the maps and ``out/report.html``; returns the page's path."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import pandas as pd

    from sap_leg.tools.sweep.run import FORCE_LIMIT_N

    frame = _with_worst_leg(pd.read_parquet(out / "results.parquet"))
    robot = "body.pitch_max_abs_deg" in frame
    ok = frame[frame["error"] == ""]
    frame = frame.assign(
        failed=(frame["error"] != "")
        | ~(frame.get("force_err_last_N", pd.Series(np.nan, index=frame.index)).abs() < FORCE_LIMIT_N)
    )
    keys = _varied(frame)
    images: list[tuple[str, bytes]] = []
    for a, b in itertools.combinations(keys, 2):
        ia, la = _levels(ok, a)
        ib, lb = _levels(ok, b)
        panels = [("force_err_last_N", 1.0, "N"), ("pos_rms_free_m", 1e3, "mm")]
        if robot:
            panels = [("force_err_last_N", 1.0, "N"), ("body.pitch_max_abs_deg", 1.0, "deg")]
            panels.append(("body.height_max_abs_error_m", 1e3, "mm"))
        if "recovery_time_s" in ok and np.isfinite(ok["recovery_time_s"].to_numpy(dtype=float)).any():
            panels.append(("recovery_time_s", 1.0, "s"))
        fig, axes = plt.subplots(1, len(panels), figsize=(6 * len(panels), 4.6))
        for ax, (metric, scale, unit) in zip(axes, panels):
            grid = np.full((len(lb), len(la)), np.nan)
            means = ok.assign(_a=ia, _b=ib).groupby(["_b", "_a"])[metric].mean()
            for (j, i), value in means.items():
                grid[int(j), int(i)] = value * scale
            shown = np.abs(grid) if metric.startswith("force") else grid
            image = ax.imshow(shown, origin="lower", aspect="auto", cmap="viridis")
            fig.colorbar(image, ax=ax, label=f"{'|mean| ' if metric.startswith('force') else 'mean '}{metric} ({unit})")
            if metric.startswith("force") and np.isfinite(shown).sum() >= 4 and len(la) > 1 and len(lb) > 1:
                ax.contour(shown, levels=[FORCE_LIMIT_N], colors="w", linewidths=1.5)
            ax.set_xticks(range(len(la)), la, rotation=30, fontsize=7)
            ax.set_yticks(range(len(lb)), lb, fontsize=7)
            ax.set_xlabel(a)
            ax.set_ylabel(b)
            ax.set_title(
                f"{metric}{' (worst leg)' if robot and metric.startswith('force') else ''}: mean over seeds"
                + (f" (white: {FORCE_LIMIT_N} N)" if metric.startswith("force") else ""),
                fontsize=9,
            )
        fig.tight_layout()
        name = f"map_{a}__{b}.png".replace("/", "_")
        data = _png(fig)
        (out / name).write_bytes(data)
        images.append((f"{a} x {b}", data))
        plt.close(fig)
    if keys:
        fig, axes = plt.subplots(1, len(keys), figsize=(4.2 * len(keys), 3.4), squeeze=False)
        for ax, key in zip(axes[0], keys):
            idx, labels = _levels(frame, key)
            share = frame.assign(_k=idx).groupby("_k")["failed"].mean()
            ax.bar([labels[int(i)] for i in share.index], 100 * share.to_numpy(), color="C3")
            ax.set_ylim(0, 100)
            ax.set_ylabel("failed runs (%)")
            ax.set_xlabel(key)
            ax.tick_params(axis="x", rotation=30, labelsize=7)
        fig.suptitle(f"failure share per key (an error, or |force_err_last| >= {FORCE_LIMIT_N} N)", fontsize=10)
        fig.tight_layout()
        data = _png(fig)
        (out / "failure_share.png").write_bytes(data)
        images.append(("failure share per key", data))
        plt.close(fig)
    spread = None
    if "seed" in ok and ok["seed"].nunique() > 1 and "force_err_last_N" in ok:
        groups = ok.groupby(keys)["force_err_last_N"] if keys else None
        if groups is not None:
            spread = groups.std().dropna()
            fig, ax = plt.subplots(figsize=(6, 3.4))
            ax.hist(spread.to_numpy(), bins=20, color="C0")
            ax.set_xlabel("std of force_err_last over seeds (N)")
            ax.set_ylabel("settings")
            ax.set_title("spread over seeds", fontsize=10)
            fig.tight_layout()
            data = _png(fig)
            (out / "seed_spread.png").write_bytes(data)
            images.append(("spread over seeds", data))
            plt.close(fig)
    page = out / "report.html"
    page.write_text(_html(frame, keys, images, spread, robot), encoding="utf-8")
    return page


def _html(frame: Any, keys: list[str], images: list[tuple[str, bytes]], spread: Any, robot: bool = False) -> str:
    rows = len(frame)
    errors = int((frame["error"] != "").sum())
    failed = int(frame["failed"].sum())
    which = " of the worst leg" if robot else ""
    head = (
        f"<p>{rows} runs; {errors} with an error; {failed} failed (an error, or |force_err_last|{which} &ge; 1.5 N); "
        f"varied: {', '.join(html.escape(k) for k in keys) or 'nothing'}; seeds: {frame['seed'].nunique()}; "
        f"wall time per run: median {frame['wall_s'].median():.3f} s</p>"
    )
    if spread is not None and len(spread):
        head += f"<p>spread over seeds of force_err_last: median {spread.median():.3f} N, max {spread.max():.3f} N</p>"
    figures = "".join(
        f"<h2>{html.escape(title)}</h2><img src='data:image/png;base64,{base64.b64encode(data).decode()}'>"
        for title, data in images
    )
    return (
        "<!doctype html><html><head><meta "
        "charset='utf-8'><title>sweep</title><style>body{font-family:sans-serif;margin:2em;max-width:1200px}"
        "img{max-width:100%}h2{font-size:1.05em;margin-top:1.6em}</style></head><body><h1>Sweep of the "
        "reference run</h1>"
        f"{head}{figures}</body></html>\n"
    )
