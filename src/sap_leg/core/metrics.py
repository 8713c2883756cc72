"""The run's numbers (metrics.json), computed from a trace (sap_leg.core.trace) the same way whether
it came from the reference run or from a recorded bag.

Windows: "after the initial phase" means t >= initial_phase_s. Planned phases are read from the trace's
``phase`` / ``phase_start`` (the coordinator's references), so a piece of a run gives the metrics of the
phases it holds; a contact phase counts when the middle 60% of its planned duration is in the trace.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from sap_leg.core.signals import Phase

__all__ = [
    "FREE_SETTLE_S",
    "RECOVERY_FOLLOW_S",
    "compute_metrics",
    "contact_phases",
    "fault_windows",
    "flag_spans",
    "recovery_end_s",
    "scenario_metrics",
]

FREE_SETTLE_S = 0.2
"""Samples this soon after a planned lift-off are left out of the free-motion error (s)."""


def contact_phases(trace: dict[str, np.ndarray], *, contact_s: float, after_s: float) -> list[tuple[float, np.ndarray]]:
    """Planned contact phases starting at or after ``after_s`` whose middle 60% lies in the trace (with
    at least half of its samples: a recording with holes there is not judged).

    Returns:
        (phase start (s), boolean mask of the middle-60% samples) per phase, in time order.
    """
    t = trace["t"]
    in_contact_phase = trace["phase"] == Phase.CONTACT
    starts = np.unique(trace["phase_start"][in_contact_phase])
    out = []
    eps = 1e-9
    for start in starts:
        if start < after_s - eps:
            continue
        lo, hi = start + 0.2 * contact_s, start + 0.8 * contact_s
        if t.size == 0 or t[0] > lo + eps or t[-1] < hi - 2e-3:
            continue
        mask = in_contact_phase & (trace["phase_start"] == start) & (t >= lo - eps) & (t < hi - eps)
        expected = (hi - lo) / tick_s if (tick_s := _tick(t)) > 0 else 0.0
        if np.count_nonzero(mask) < 0.5 * expected:
            continue  # a recording with holes there: too few samples to judge the phase
        out.append((float(start), mask))
    return out


def flag_spans(mask: np.ndarray) -> list[tuple[int, int]]:
    """The runs of true in ``mask`` (one a tick), as (first index, index after the last), in order."""
    edges = np.diff(np.concatenate(([0], np.asarray(mask, dtype=np.int8), [0])))
    return [(int(a), int(b)) for a, b in zip(np.flatnonzero(edges == 1), np.flatnonzero(edges == -1))]


def fault_windows(trace: dict[str, np.ndarray]) -> list[tuple[str, float, float]]:
    """The stretches of a run off its normal control, in time order: ``("safe_state", start, end)`` where
    the plant applied the safe zero current, ``("recovery", start, end)`` where the coordinator ran a
    recovery step (phase RECOVERY); times in s, the end one tick after the last sample of the window."""
    t = trace["t"]
    tick = _tick(t)
    out: list[tuple[str, float, float]] = []
    for kind, mask in (("safe_state", trace["safe_state"]), ("recovery", trace["phase"] == Phase.RECOVERY)):
        for first, after in flag_spans(mask):
            out.append((kind, float(t[first]), float(t[after - 1] + tick)))
    return sorted(out, key=lambda w: (w[1], w[0]))


RECOVERY_FOLLOW_S = 1.0
"""A fault window that begins this soon after a fault's end (s) is still the fault's (a recovery step the
leg needs once its loop closes again); one later is another event (a watchdog trip of a busy machine)."""


def recovery_end_s(windows: list[tuple[str, float, float]], start_s: float, end_s: float) -> float:
    """When the leg is back on the gait after a fault from ``start_s`` to ``end_s`` (s): the end of the
    fault windows (:func:`fault_windows`) the fault caused, those that overlap it or begin within
    RECOVERY_FOLLOW_S of its end, each chained to the next one it reaches; ``end_s`` when none goes beyond."""
    back = end_s
    for _, first, after in sorted(windows, key=lambda w: w[1]):
        if first <= max(back, end_s + RECOVERY_FOLLOW_S) and after >= start_s:
            back = max(back, after)
    return back


def _contact_force_errors(trace: dict[str, np.ndarray], *, contact_s: float, after_s: float) -> list[float]:
    """Mean tared F_ey - F_dy (N) over the middle 60% of each planned contact from ``after_s`` (s) on."""
    return [
        float(np.mean(trace["F_e"][mask, 1] - trace["F_d"][mask, 1]))
        for _, mask in contact_phases(trace, contact_s=contact_s, after_s=after_s)
    ]


def _tick(t: np.ndarray) -> float:
    """The sample period of a trace (s): the median spacing."""
    return float(np.median(np.diff(t))) if t.size > 1 else 0.0


def _fraction(mask: np.ndarray, of: np.ndarray) -> float:
    n = int(np.count_nonzero(of))
    return float(np.count_nonzero(mask & of)) / n if n else float("nan")


def compute_metrics(
    trace: dict[str, np.ndarray],
    *,
    scenario: str,
    duration_s: float,
    wall_s: float,
    initial_phase_s: float,
    contact_s: float,
    theta_true: np.ndarray,
    ground_true: dict[str, float],
    fault_s: tuple[float, float] | None = None,
) -> dict[str, Any]:
    """The metrics of a run (the keys of issue 2; NaN where a window holds no sample).

    Args:
        trace: sap_leg.core.trace fields.
        scenario: scenario name.
        duration_s: simulated duration (s).
        wall_s: wall time of the simulation loop (s).
        initial_phase_s: end of the gait's initial phase (s).
        contact_s: planned contact duration (s).
        theta_true: the plant's [I1, m1, I2, m2].
        ground_true: {"K_e", "K_e_eff", "y_e"} of the plant (N/m, N/m, m).
        fault_s: start and end of the run's last known fault (s; a scenario's faults), for recovery_time_s.
    """
    t = trace["t"]
    after = t >= initial_phase_s - 1e-9
    phase = trace["phase"]
    contact = trace["contact"]
    swing = (phase == Phase.SWING) & after
    planned_contact = (phase == Phase.CONTACT) & after
    settled = (t - trace["phase_start"]) >= FREE_SETTLE_S - 1e-9
    free = swing & ~contact & settled
    pos_err = np.linalg.norm(trace["x_d"] - trace["x"], axis=1)
    force_err = _contact_force_errors(trace, contact_s=contact_s, after_s=initial_phase_s)
    saturated = np.any(trace["saturated"], axis=1)
    final = -1 if t.size else None
    windows = fault_windows(trace)
    back = max(end for _, _, end in windows) if windows else None  # on the gait again from here
    after_recovery = [] if back is None else _contact_force_errors(trace, contact_s=contact_s, after_s=back)
    free_after = free & (t >= (back if back is not None else math.inf) - 1e-9)
    metrics: dict[str, Any] = {
        "scenario": scenario,
        "duration_s": float(duration_s),
        "wall_s": float(wall_s),
        "real_time_factor": float(duration_s / wall_s) if wall_s > 0 else float("nan"),
        "samples": int(t.size),
        "pos_rms_free_m": float(np.sqrt(np.mean(pos_err[free] ** 2))) if np.any(free) else float("nan"),
        "pos_max_free_m": float(np.max(pos_err[free])) if np.any(free) else float("nan"),
        "force_err_contact_N": force_err,
        "force_err_last_N": abs(force_err[-1]) if force_err else float("nan"),
        "slip_fraction": _fraction(trace["slip"], contact & after),
        "slip_fraction_planned_contact": _fraction(trace["slip"], contact & planned_contact),
        "no_contact_fraction": _fraction(~contact, planned_contact),
        "swing_contact_fraction": _fraction(contact, swing),
        "current_saturation_fraction": float(np.mean(saturated)) if t.size else float("nan"),
        "current_peak_A": float(np.max(np.abs(trace["i"]))) if t.size else float("nan"),
        "torque_peak_N_m": float(np.max(np.abs(trace["tau"]))) if t.size else float("nan"),
        "force_peak_N": float(np.max(trace["F_e"][:, 1])) if t.size else float("nan"),
        "theta_hat_final": [float(v) for v in trace["theta_hat"][final]] if final is not None else [],
        "theta_true": [float(v) for v in theta_true],
        "ground_hat_final": (
            {"K_e": float(trace["ground_hat"][final, 0]), "y_e": float(trace["ground_hat"][final, 1])}
            if final is not None
            else {}
        ),
        "ground_true": {k: float(v) for k, v in ground_true.items()},
        "safe_state_s": float(np.count_nonzero(trace["safe_state"]) * _tick(t)),
        "safe_state_periods": sum(1 for kind, _, _ in windows if kind == "safe_state"),
        "recovery_s": float(np.count_nonzero(phase == Phase.RECOVERY) * _tick(t)),
        "recoveries": int(np.unique(trace["phase_start"][phase == Phase.RECOVERY]).size),
        "fault_windows": [[kind, start, end] for kind, start, end in windows],
        "back_on_gait_s": back if back is not None else float("nan"),
        "recovery_time_s": (
            recovery_end_s(windows, *fault_s) - fault_s[1] if fault_s is not None and windows else float("nan")
        ),
        "pos_rms_free_after_recovery_m": (
            float(np.sqrt(np.mean(pos_err[free_after] ** 2))) if np.any(free_after) else float("nan")
        ),
        "force_err_contact_after_recovery_N": after_recovery,
        "force_err_last_after_recovery_N": abs(after_recovery[-1]) if after_recovery else float("nan"),
    }
    return {k: _json_safe(v) for k, v in metrics.items()}


def _json_safe(value: Any) -> Any:
    """NaN (a window without samples) as None, also inside lists and dicts: metrics.json stays JSON."""
    if isinstance(value, float) and math.isnan(value):
        return None
    if isinstance(value, list):
        return [_json_safe(v) for v in value]
    if isinstance(value, dict):
        return {k: _json_safe(v) for k, v in value.items()}
    return value


def scenario_metrics(
    trace: dict[str, np.ndarray], scenario: Any, *, duration_s: float, wall_s: float
) -> dict[str, Any]:
    """:func:`compute_metrics` with the windows and the truths taken from a loaded Scenario."""
    from sap_leg.core.plant import theta_true

    p = scenario.plant
    k_e, k_f = p.ground_stiffness_n_per_m, p.sensor_stiffness_n_per_m
    return compute_metrics(
        trace,
        scenario=scenario.name,
        duration_s=duration_s,
        wall_s=wall_s,
        initial_phase_s=scenario.coordinator.initial_phase_s,
        contact_s=scenario.coordinator.contact_s,
        theta_true=theta_true(p),
        ground_true={"K_e": k_e, "K_e_eff": k_e * k_f / (k_e + k_f), "y_e": p.ground_height_m},
        fault_s=_last_fault_s(scenario),
    )


def _last_fault_s(scenario: Any) -> tuple[float, float] | None:
    """Start and end (s) of the scenario's fault that ends last (None: no fault)."""
    if not scenario.faults:
        return None
    last = max(scenario.faults, key=lambda f: f.from_s + f.for_s)
    return last.from_s, last.from_s + last.for_s
