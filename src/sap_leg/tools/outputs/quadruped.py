"""Writing a quadruped run's outputs: metrics.json (body and legs), each leg's bench outputs (its
metrics.json, trace.npz and figures under ``<leg>/``), body.png (trunk height and pitch, each leg's
force against its reference), motion.png (stick figures of the robot on the belt), report.html
(the four legs side by side, sap_leg.tools.outputs.report) and robot_bag/ (the robot's URDF and /tf, for
a 3D view: sap_leg.tools.outputs.robot_bag)."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from sap_leg.core.config.robot import LEGS, RobotScenario  # noqa: E402
from sap_leg.core.quadruped import BODY_SETTLE_S, QuadrupedResult, quadruped_metrics  # noqa: E402
from sap_leg.tools.outputs.report import write_report  # noqa: E402
from sap_leg.tools.outputs.robot_bag import write_robot_bag  # noqa: E402
from sap_leg.tools.outputs.run import write_run_outputs  # noqa: E402

__all__ = ["MOTION_FRAMES", "write_quadruped_outputs"]

MOTION_FRAMES = 8  # stick figures in motion.png, evenly over the last gait cycle
LEG_COLOURS = {"lf": "tab:blue", "rf": "tab:orange", "lh": "tab:green", "rh": "tab:red"}


def write_quadruped_outputs(
    out_dir: Path, result: QuadrupedResult, scenario: RobotScenario, *, duration_s: float, title: str
) -> dict[str, Any]:
    """Write everything into ``out_dir``; returns the metrics."""
    out_dir.mkdir(parents=True, exist_ok=True)
    metrics = quadruped_metrics(result, scenario, duration_s=duration_s)
    (out_dir / "metrics.json").write_text(json.dumps(metrics, indent=2) + "\n", encoding="utf-8")
    body = {k: v for k, v in result.body.items() if k != "frames"}
    np.savez_compressed(out_dir / "body.npz", **body)  # type: ignore[arg-type]
    for leg in LEGS:
        write_run_outputs(
            out_dir / leg,
            result.legs[leg],
            scenario.leg,
            duration_s=duration_s,
            wall_s=result.wall_s,
            title=f"{title}, leg {leg.upper()}",
        )
    _body_figure(result, scenario, out_dir / "body.png", title)
    if "frames" in result.body:
        _motion_figure(result.body["frames"], result.body["frame_t"], scenario, out_dir / "motion.png", title)
    write_report([(leg.upper(), out_dir / leg) for leg in LEGS], out_dir)
    bag = out_dir / "robot_bag"
    if bag.exists():  # a second run into the same directory replaces its outputs, this one too
        import shutil

        shutil.rmtree(bag)
    write_robot_bag(bag, result, scenario)
    return metrics


def _body_figure(result: QuadrupedResult, scenario: RobotScenario, path: Path, title: str) -> None:
    body, r = result.body, scenario.robot
    t = body["t"]
    fig, axes = plt.subplots(2 + len(LEGS), 1, figsize=(10, 3 + 1.6 * (2 + len(LEGS))), sharex=True)
    axes[0].plot(t, 1e3 * (body["height"] - r.trunk_height_m), color="k")
    axes[0].axhspan(-10.0, 10.0, color="tab:green", alpha=0.08, label="+-1 cm")
    axes[0].set_ylabel("height - target (mm)")
    axes[0].legend(loc="upper right", fontsize=8)
    axes[1].plot(t, np.degrees(body["pitch"]), color="k")
    axes[1].axhspan(-2.0, 2.0, color="tab:green", alpha=0.08, label="+-2 deg")
    axes[1].set_ylabel("pitch (deg)")
    axes[1].legend(loc="upper right", fontsize=8)
    for ax, leg in zip(axes[2:], LEGS):
        trace = result.legs[leg]
        ax.plot(t, trace["F_e"][:, 1], color=LEG_COLOURS[leg], lw=1.0, label=f"{leg.upper()} F_ey")
        ax.plot(t, trace["F_d"][:, 1], color="k", lw=0.8, ls="--", label="F_dy")
        ax.set_ylabel("N")
        ax.legend(loc="upper right", fontsize=8)
    for ax in axes:
        ax.axvline(BODY_SETTLE_S, color="0.6", lw=0.6, ls=":")
    axes[-1].set_xlabel("t (s)")
    fig.suptitle(f"{title}: the trunk and each leg's contact force")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def _motion_figure(frames: np.ndarray, frame_t: np.ndarray, scenario: RobotScenario, path: Path, title: str) -> None:
    """Stick figures over the last gait cycle, side by side (each shifted along x so they do not overlap)."""
    cycle = scenario.robot.cycle_s
    last = frame_t >= frame_t[-1] - cycle + 1e-9
    picks = np.flatnonzero(last)[np.linspace(0, int(np.count_nonzero(last)) - 1, MOTION_FRAMES).astype(int)]
    fig, ax = plt.subplots(figsize=(14, 3.2))
    spacing = 1.0
    for n, k in enumerate(picks):
        dx = n * spacing
        f = frames[k]
        trunk = f[0:4].reshape(2, 2)
        ax.plot(trunk[:, 0] + dx, trunk[:, 1], color="k", lw=3)
        for i, leg in enumerate(LEGS):
            pts = f[4 + 6 * i : 10 + 6 * i].reshape(3, 2)  # hip, knee, pad
            ax.plot(pts[:, 0] + dx, pts[:, 1], "-o", color=LEG_COLOURS[leg], lw=1.5, ms=2.5)
        ax.text(dx, -0.06, f"t = {frame_t[k]:.2f} s", ha="center", fontsize=8)
    ax.axhline(0.0, color="0.4", lw=1.0)
    ax.set_aspect("equal")
    ax.set_ylim(-0.1, 0.65)
    ax.set_yticks([0.0, 0.24, 0.48])
    ax.set_xticks([])
    ax.set_ylabel("height (m)")
    ax.set_title(
        f"{title}: one gait cycle (belt at y = 0, moving left; "
        + ", ".join(f"{leg.upper()} {c.split(':')[1]}" for leg, c in LEG_COLOURS.items())
        + ")"
    )
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
