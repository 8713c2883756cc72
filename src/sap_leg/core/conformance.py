"""Judging a node of yours against ours (``sapleg conform``): the rows of its report and their PASS/FAIL.

Three kinds of rows, each against a stated tolerance (``config/conform.yaml``, :class:`ConformTolerances`):

- the paper's section-4 metrics of the run (pos_rms_free, force_err_last, slip, peak current) beside our
  node's run of the same scenario (the reference run: the lockstep graph equals it bit for bit);
- the per-tick difference of the node's outputs against our node replayed on the same inputs;
- the contract: the node joined and lived to the end, each output stamped with one of the node's ticks,
  every tick answered (once, in lockstep), every value finite and within the actuator's range, and in
  realtime the run's verdict.

No ROS import: the tool (sap_leg.tools.conform) reads the bag and the processes, this judges."""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from sap_leg.core.config.schema import spec as _spec

__all__ = [
    "PASS",
    "FAIL",
    "NOT_JUDGED",
    "ConformTolerances",
    "OutputStamps",
    "Row",
    "metric_rows",
    "output_rows",
    "replay_rows",
    "verdict_of",
]

PASS, FAIL, NOT_JUDGED = "PASS", "FAIL", "n/a"


@dataclass(frozen=True)
class ConformTolerances:
    """How far a node's run may be from ours and still PASS (``config/conform.yaml``)."""

    lockstep_pos_rms_free_m: float = _spec(unit="m", doc="lockstep: largest |pos_rms_free - ours|", low=0.0, high=1.0)
    lockstep_force_err_last_n: float = _spec(
        unit="N", doc="lockstep: largest |force_err_last - ours|", low=0.0, high=100.0
    )
    lockstep_slip_fraction: float = _spec(unit="-", doc="lockstep: largest |slip fraction - ours|", low=0.0, high=1.0)
    lockstep_current_peak_a: float = _spec(
        unit="A", doc="lockstep: largest |peak valve current - ours|", low=0.0, high=0.02
    )
    realtime_pos_rms_free_rel: float = _spec(
        unit="-", doc="realtime: largest |pos_rms_free - ours| / ours", low=0.0, high=10.0
    )
    realtime_force_err_last_n: float = _spec(
        unit="N", doc="realtime: largest |force_err_last - ours|", low=0.0, high=100.0
    )
    realtime_slip_fraction: float = _spec(unit="-", doc="realtime: largest |slip fraction - ours|", low=0.0, high=1.0)
    realtime_current_peak_a: float = _spec(
        unit="A", doc="realtime: largest |peak valve current - ours|", low=0.0, high=0.02
    )
    replay_abs: float = _spec(
        unit="the output's unit (N m, A, m, N)",
        doc="largest |output - ours replayed on the same inputs| of an output another node takes",
        low=0.0,
        high=1.0e3,
    )

    def check(self) -> tuple[str, Any, str] | None:
        return None


@dataclass(frozen=True)
class Row:
    """One line of the report: what is judged, the node's figure, ours (or the bound), the result."""

    what: str
    mine: str
    ours: str
    tolerance: str
    result: str
    detail: str = ""

    def as_dict(self) -> dict[str, str]:
        return {
            "what": self.what,
            "mine": self.mine,
            "ours": self.ours,
            "tolerance": self.tolerance,
            "result": self.result,
            "detail": self.detail,
        }


_METRICS = (
    # key of metrics.json, label, unit shown, scale to that unit
    ("pos_rms_free_m", "pos_rms_free", "mm", 1e3),
    ("force_err_last_N", "force_err_last", "N", 1.0),
    ("slip_fraction", "slip fraction", "", 1.0),
    ("current_peak_A", "peak valve current", "mA", 1e3),
)


def _number(value: Any) -> float:
    return float("nan") if value is None else float(value)


def metric_rows(
    mine: Mapping[str, Any], ours: Mapping[str, Any], tol: ConformTolerances, mode: str, held: bool | None
) -> list[Row]:
    """The section-4 metrics of the node's run beside ours; in realtime not judged (n/a) when the run's
    verdict says realtime did not hold (the machine's timing, not the node, would be judged)."""
    lockstep = mode == "lockstep"
    bounds = {
        "pos_rms_free_m": (tol.lockstep_pos_rms_free_m, 0.0) if lockstep else (0.0, tol.realtime_pos_rms_free_rel),
        "force_err_last_N": (tol.lockstep_force_err_last_n if lockstep else tol.realtime_force_err_last_n, 0.0),
        "slip_fraction": (tol.lockstep_slip_fraction if lockstep else tol.realtime_slip_fraction, 0.0),
        "current_peak_A": (tol.lockstep_current_peak_a if lockstep else tol.realtime_current_peak_a, 0.0),
    }
    rows = []
    for key, label, unit, scale in _METRICS:
        a, b = _number(mine.get(key)), _number(ours.get(key))
        absolute, relative = bounds[key]
        allowed = absolute + relative * abs(b)
        tolerance = f"{relative:g} of ours" if relative else f"{scale * absolute:.3g} {unit}".strip()
        if not lockstep and held is not True:
            result, detail = NOT_JUDGED, "realtime did not hold: the machine's timing would be judged"
        elif math.isfinite(a) and math.isfinite(b) and abs(a - b) <= allowed:
            result, detail = PASS, ""
        elif not math.isfinite(a):
            result, detail = FAIL, "not a number in your run"
        elif not math.isfinite(b):
            result, detail = FAIL, "not a number in ours"
        else:
            result, detail = FAIL, f"off by {scale * abs(a - b):.4g} {unit}".strip()
        rows.append(Row(label, _shown(a, scale, unit), _shown(b, scale, unit), "<= " + tolerance, result, detail))
    return rows


def _shown(value: float, scale: float, unit: str) -> str:
    return f"{scale * value:.4f} {unit}".strip()


def replay_rows(
    report: Mapping[str, Any] | None, judged: Sequence[str], tol: ConformTolerances, why: str = ""
) -> list[Row]:
    """Per output topic of ``report`` (sap_leg.tools.ros.replay's replay.json): the node's outputs against
    ours replayed on the same inputs, largest |difference| over every field; judged for the ``judged``
    topics (those another node takes), shown for the rest. ``report`` None: the replay could not run
    (``why``)."""
    if report is None:
        return [Row("outputs against ours replayed", "-", "-", f"<= {tol.replay_abs:g}", FAIL, why)]
    rows = []
    for topic, t in report["topics"].items():
        diffs = [f["max_abs_diff"] for f in t["fields"].values() if f["max_abs_diff"] is not None]
        worst = max(diffs) if diffs else float("nan")
        where = {name: f["first_differing_tick"] for name, f in t["fields"].items()}
        counted = f"{t['matched']} of {t['expected']} recorded ticks matched"
        if topic not in judged:
            result, detail = NOT_JUDGED, f"{counted}; no node of the graph takes it"
        elif diffs and worst <= tol.replay_abs and t["matched"] == t["expected"]:
            result, detail = PASS, counted
        else:
            first = {n: k for n, k in where.items() if k is not None}
            at = ", ".join(f"{n} from tick {k}" for n, k in sorted(first.items(), key=lambda kv: kv[1])[:3])
            result, detail = FAIL, f"{counted}" + (f"; differs: {at}" if at else "")
        rows.append(
            Row(
                f"{topic} against ours replayed",
                f"max |diff| {worst:.3g}",
                "0",
                f"<= {tol.replay_abs:g}",
                result,
                detail,
            )
        )
    return rows


@dataclass(frozen=True)
class OutputStamps:
    """What the node published on one output topic, from the recording.

    Attributes:
        topic: the topic's name in the wiring table.
        period_ticks: the node publishes it every this many ticks (from tick 0).
        stamps_ns: the header stamps of every message recorded.
        values: one row of the message's numbers per message (torques, currents, ...), same order.
        limit: the largest |value| the actuator takes (N m, A), or None for no bound but finiteness.
        unit: the values' unit, for the report.
    """

    topic: str
    period_ticks: int
    stamps_ns: np.ndarray
    values: np.ndarray
    limit: float | None
    unit: str


def output_rows(
    outputs: Sequence[OutputStamps],
    tick_ns: int,
    last_tick: int,
    mode: str,
    missed_share_max: float,
    judged: tuple[int, int] | None = None,
    held: bool | None = True,
) -> list[Row]:
    """The contract checks of each output: stamps on the node's own ticks within the run, each of its
    ticks answered (exactly once in lockstep; in realtime at least 1 - ``missed_share_max`` of those in
    ``judged``, the first and last tick the realtime verdict judges, and not judged (n/a) where the run's
    verdict ``held`` is not true: the machine's timing would be), every value finite and within its limit.
    ``last_tick``: the run's last tick (the plant's last sample)."""
    rows = []
    lockstep = mode == "lockstep"
    for out in outputs:
        stamps = np.asarray(out.stamps_ns, dtype=np.int64)
        on_tick = stamps % tick_ns == 0
        ticks = stamps // tick_ns
        own = on_tick & (ticks % out.period_ticks == 0) & (ticks >= 0) & (ticks <= last_tick)
        answered_all = np.unique(ticks[own])
        twice = int(own.sum() - answered_all.size)
        off = int((~own).sum())
        first, last = (0, last_tick) if judged is None or mode == "lockstep" else judged
        due = np.arange(-(-first // out.period_ticks) * out.period_ticks, last + 1, out.period_ticks)
        answered = np.intersect1d(answered_all, due)
        expected = int(due.size)
        missed = expected - int(answered.size)
        detail = []
        if off:
            first = int(np.flatnonzero(~own)[0])
            at = f"first {stamps[first] / 1e9:.6f} s"
            detail.append(f"{off} stamped off its ticks ({at}; its ticks are every {out.period_ticks} ticks)")
        stamp_result = FAIL if off else PASS
        rows.append(Row(f"{out.topic}: stamps on its ticks", f"{off} off", "0", "0", stamp_result, "; ".join(detail)))
        if lockstep:
            ok = missed == 0 and twice == 0
            tolerance = "every tick once"
        else:
            ok = missed <= missed_share_max * expected
            tolerance = f"<= {missed_share_max:.2%} missed (ticks {first}-{last})"
        result, why = (PASS if ok else FAIL), (f"{missed} missed" if missed else "")
        if not lockstep and held is not True:
            result, why = NOT_JUDGED, f"{missed} missed; realtime did not hold: the machine's timing would be judged"
        rows.append(
            Row(
                f"{out.topic}: its ticks answered",
                f"{answered.size} of {expected}" + (f", {twice} twice" if twice else ""),
                f"{expected}",
                tolerance,
                result,
                why,
            )
        )
        values = np.asarray(out.values, dtype=np.float64)
        finite = bool(np.isfinite(values).all())
        peak = float(np.nanmax(np.abs(values))) if values.size else 0.0
        within = finite and (out.limit is None or peak <= out.limit * (1.0 + 1e-12))
        bound = "finite" if out.limit is None else f"|value| <= {out.limit:g} {out.unit}"
        rows.append(
            Row(
                f"{out.topic}: values in range",
                f"peak {peak:.4g} {out.unit}" if finite else "not finite",
                "-",
                bound,
                PASS if within else FAIL,
            )
        )
    return rows


def verdict_of(rows: Sequence[Row]) -> str:
    """FAIL when a row failed, else PASS (rows not judged do not count)."""
    return FAIL if any(r.result == FAIL for r in rows) else PASS
