"""PNG figures of a run, the equivalents of the paper's Figs 7-18, from a trace (sap_leg.core.trace)."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from sap_leg.core.metrics import fault_windows  # noqa: E402
from sap_leg.core.signals import Phase  # noqa: E402

__all__ = ["FIGURES", "write_figures"]

FIGURES = {
    "position": "foot position vs reference (Figs 7, 10, 13)",
    "force": "contact force vs reference (Figs 8, 11, 14)",
    "slip": "contact and slip (Figs 9, 12, 15)",
    "actuators": "actuator torques and valve currents (Fig. 16)",
    "robot_parameters": "stage I estimates of [I1, m1, I2, m2] (Fig. 17)",
    "ground_parameters": "stage II estimates of K_e and y_e (Fig. 18)",
    "path": "foot path in the platform frame",
}


def _shade_contact_phases(ax: plt.Axes, trace: dict[str, np.ndarray]) -> None:
    t = trace["t"]
    planned = trace["phase"] == Phase.CONTACT
    if not np.any(planned):
        return
    edges = np.flatnonzero(np.diff(np.concatenate(([0], planned.astype(int), [0]))))
    for start, stop in zip(edges[::2], edges[1::2]):
        ax.axvspan(t[start], t[stop - 1], color="0.9", zorder=0, lw=0)


FAULT_COLOURS = {"safe_state": "tab:red", "recovery": "tab:orange"}
"""How the fault windows are marked: the plant in its safe state (zero current), a recovery step."""


def _shade(
    ax: plt.Axes, trace: dict[str, np.ndarray], windows: list[tuple[str, float, float]], *, contact: bool = True
) -> None:
    """Grey planned contacts, and the run's fault windows (sap_leg.core.metrics.fault_windows)."""
    if contact:
        _shade_contact_phases(ax, trace)
    for kind, start, end in windows:
        ax.axvspan(start, end, color=FAULT_COLOURS[kind], alpha=0.18, zorder=0, lw=0)


def _time_label(windows: list[tuple[str, float, float]], text: str) -> str:
    """The time axis' label, with the fault windows' colours when there are any."""
    if windows:
        text += "; red: safe state (zero current), orange: recovery step"
    return text


def write_figures(
    trace: dict[str, np.ndarray],
    out_dir: Path,
    *,
    title: str,
    truth: dict[str, object],
    marks: list[tuple[float, str]] | None = None,
) -> list[Path]:
    """Write the figures of FIGURES into ``out_dir`` as PNG; returns their paths; ``marks``: (graph time,
    label) of live gain changes, a dotted magenta line in every panel, labelled in the top one.

    Args:
        trace: the run's trace.
        out_dir: output directory (exists).
        title: run title for the figure headers.
        truth: {"theta": [I1, m1, I2, m2], "K_e_eff": N/m, "y_e": m, "current_limit_A": A}.
    """
    t = trace["t"]
    windows = fault_windows(trace)
    paths = []

    def save(fig: plt.Figure, name: str) -> None:
        for i, ax in enumerate(fig.axes):
            for t_s, label in marks or []:
                ax.axvline(t_s, color="m", ls=":", lw=1.2, zorder=3)
                if i == 0:
                    ax.annotate(
                        label,
                        (t_s, 1.0),
                        xycoords=("data", "axes fraction"),
                        fontsize=7,
                        color="m",
                        rotation=90,
                        va="top",
                        ha="right",
                    )
        fig.suptitle(f"{title}: {FIGURES[name]}", fontsize=10)
        fig.tight_layout()
        path = out_dir / f"{name}.png"
        fig.savefig(path, dpi=110)
        plt.close(fig)
        paths.append(path)

    fig, axes = plt.subplots(2, 1, figsize=(9, 6), sharex=True)
    for j, (ax, label) in enumerate(zip(axes, ("x", "y"))):
        _shade(ax, trace, windows)
        ax.plot(t, trace["x_d"][:, j], "k--", lw=1, label=f"{label}_d")
        ax.plot(t, trace["x"][:, j], lw=1.2, label=label)
        ax.set_ylabel(f"{label} (m)")
        ax.legend(loc="upper right", fontsize=8)
        ax.grid(alpha=0.3)
    axes[-1].set_xlabel(_time_label(windows, "t (s); grey: planned contact"))
    save(fig, "position")

    fig, axes = plt.subplots(2, 1, figsize=(9, 6), sharex=True)
    for j, (ax, label) in enumerate(zip(axes, ("F_ex", "F_ey"))):
        _shade(ax, trace, windows)
        ax.plot(t, trace["F_d"][:, j], "k--", lw=1, label=label.replace("e", "d", 1))
        ax.plot(t, trace["F_e"][:, j], lw=1.0, label=f"{label} (tared)")
        ax.set_ylabel(f"{label} (N)")
        ax.legend(loc="upper right", fontsize=8)
        ax.grid(alpha=0.3)
    axes[-1].set_xlabel(_time_label(windows, "t (s)"))
    save(fig, "force")

    fig, ax = plt.subplots(figsize=(9, 3))
    _shade(ax, trace, windows)
    ax.fill_between(t, 0, trace["contact"].astype(float), step="post", alpha=0.3, label="in contact")
    ax.plot(t, trace["slip"].astype(float), "r", lw=0.8, drawstyle="steps-post", label="slip")
    ax.set_ylim(-0.05, 1.15)
    ax.set_yticks([0, 1])
    ax.set_xlabel(_time_label(windows, "t (s)"))
    ax.set_ylabel("flag (1 = yes)")
    ax.legend(loc="upper right", fontsize=8)
    save(fig, "slip")

    fig, axes = plt.subplots(2, 1, figsize=(9, 6), sharex=True)
    for j in range(2):
        axes[0].plot(t, trace["tau"][:, j], lw=1, label=f"tau_{j + 1}")
        axes[0].plot(t, trace["tau_d"][:, j], "--", lw=0.8, label=f"tau_d{j + 1}")
        axes[1].plot(t, 1e3 * trace["i"][:, j], lw=1, label=f"i_{j + 1}")
    limit = float(truth.get("current_limit_A", 0.02))  # type: ignore[arg-type]
    for sign in (-1, 1):
        axes[1].axhline(sign * 1e3 * limit, color="r", lw=0.8, ls=":")
    axes[0].set_ylabel("torque (N m)")
    axes[1].set_ylabel("current (mA); red: limit")
    axes[1].set_xlabel(_time_label(windows, "t (s)"))
    for ax in axes:
        _shade(ax, trace, windows, contact=False)
        ax.legend(loc="upper right", fontsize=8, ncol=2)
        ax.grid(alpha=0.3)
    save(fig, "actuators")

    fig, axes = plt.subplots(2, 1, figsize=(9, 6), sharex=True)
    names = ("I1", "m1", "I2", "m2")
    theta = np.asarray(truth["theta"])
    for j in (1, 3):
        line = axes[0].plot(t, trace["theta_hat"][:, j], lw=1.2, label=f"{names[j]}_hat")[0]
        axes[0].axhline(theta[j], color=line.get_color(), ls=":", lw=0.8, label=f"{names[j]} true")
    for j in (0, 2):
        line = axes[1].plot(t, trace["theta_hat"][:, j], lw=1.2, label=f"{names[j]}_hat")[0]
        axes[1].axhline(theta[j], color=line.get_color(), ls=":", lw=0.8, label=f"{names[j]} true")
    axes[0].set_ylabel("mass (kg)")
    axes[1].set_ylabel("inertia (kg m^2)")
    axes[1].set_xlabel(_time_label(windows, "t (s)"))
    for ax in axes:
        _shade(ax, trace, windows, contact=False)
        ax.legend(loc="lower right", fontsize=8, ncol=2)
        ax.grid(alpha=0.3)
    save(fig, "robot_parameters")

    fig, axes = plt.subplots(2, 1, figsize=(9, 6), sharex=True)
    axes[0].plot(t, trace["ground_hat"][:, 0], lw=1.2, label="K_e_hat")
    axes[0].axhline(float(truth["K_e_eff"]), color="k", ls=":", lw=0.8, label="K_ef true (sensor + ground)")  # type: ignore[arg-type]
    axes[1].plot(t, trace["ground_hat"][:, 1], lw=1.2, label="y_e_hat")
    axes[1].axhline(float(truth["y_e"]), color="k", ls=":", lw=0.8, label="y_e true")  # type: ignore[arg-type]
    axes[0].set_ylabel("stiffness (N/m)")
    axes[1].set_ylabel("ground height (m)")
    axes[1].set_xlabel(_time_label(windows, "t (s)"))
    for ax in axes:
        _shade(ax, trace, windows, contact=False)
        ax.legend(loc="lower right", fontsize=8)
        ax.grid(alpha=0.3)
    save(fig, "ground_parameters")

    fig, ax = plt.subplots(figsize=(7, 4))
    ax.plot(trace["x_d"][:, 0], trace["x_d"][:, 1], "k--", lw=0.8, label="reference")
    ax.plot(trace["x"][:, 0], trace["x"][:, 1], lw=1.0, label="foot tip")
    ax.axhline(float(truth["y_e"]), color="brown", lw=1, label="true ground")  # type: ignore[arg-type]
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_aspect("equal", adjustable="datalim")
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3)
    save(fig, "path")
    return paths
