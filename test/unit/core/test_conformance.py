"""sapleg conform's judging (sap_leg.core.conformance): each row PASSes inside its tolerance and FAILs outside,
the realtime metrics are not judged when realtime did not hold, and the contract checks count what a
recording's stamps say."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from sap_leg.core.config.loading import config_dir, read_yaml_mapping
from sap_leg.core.config.schema import ConfigError, block_from_mapping
from sap_leg.core.conformance import (
    FAIL,
    NOT_JUDGED,
    PASS,
    ConformTolerances,
    OutputStamps,
    metric_rows,
    output_rows,
    replay_rows,
    verdict_of,
)
from sap_leg.tools.conform import load_tolerances

TICK_NS = 1_000_000
OURS = {"pos_rms_free_m": 2.0e-3, "force_err_last_N": 0.3, "slip_fraction": 0.2, "current_peak_A": 0.009}


@pytest.fixture(scope="module")
def tol() -> ConformTolerances:
    return load_tolerances()


def test_the_tolerances_are_the_files(tol: ConformTolerances) -> None:
    raw = read_yaml_mapping(config_dir() / "conform.yaml")
    assert dataclasses.asdict(tol) == pytest.approx(raw)


@pytest.mark.parametrize("key", [f.name for f in dataclasses.fields(ConformTolerances)])
@pytest.mark.parametrize("bad", [-1.0, "half"])
def test_a_tolerance_negative_or_not_a_number_is_refused_naming_it(key: str, bad: object) -> None:
    raw = read_yaml_mapping(config_dir() / "conform.yaml")
    with pytest.raises(ConfigError, match=f"'{key}'"):
        block_from_mapping(ConformTolerances, {**raw, key: bad}, "conform.yaml")


@pytest.mark.parametrize("key", list(OURS))
def test_lockstep_metrics_pass_inside_their_tolerance_and_fail_just_outside(tol: ConformTolerances, key: str) -> None:
    allowed = {
        "pos_rms_free_m": tol.lockstep_pos_rms_free_m,
        "force_err_last_N": tol.lockstep_force_err_last_n,
        "slip_fraction": tol.lockstep_slip_fraction,
        "current_peak_A": tol.lockstep_current_peak_a,
    }[key]
    inside = metric_rows({**OURS, key: OURS[key] + 0.9 * allowed}, OURS, tol, "lockstep", None)
    outside = metric_rows({**OURS, key: OURS[key] + 1.1 * allowed}, OURS, tol, "lockstep", None)
    assert [r.result for r in inside] == [PASS] * 4
    assert [r.result for r in outside].count(FAIL) == 1 and verdict_of(outside) == FAIL
    (broken,) = [r for r in outside if r.result == FAIL]
    assert broken.detail.startswith("off by")


def test_realtime_position_is_judged_relative_to_ours(tol: ConformTolerances) -> None:
    rel = tol.realtime_pos_rms_free_rel
    mine = {**OURS, "pos_rms_free_m": OURS["pos_rms_free_m"] * (1 + 0.9 * rel)}
    assert metric_rows(mine, OURS, tol, "realtime", True)[0].result == PASS
    mine["pos_rms_free_m"] = OURS["pos_rms_free_m"] * (1 + 1.1 * rel)
    assert metric_rows(mine, OURS, tol, "realtime", True)[0].result == FAIL


@pytest.mark.parametrize("held", [False, None])
def test_realtime_metrics_are_not_judged_when_realtime_did_not_hold(tol: ConformTolerances, held: bool | None) -> None:
    far = {k: 10 * v for k, v in OURS.items()}
    rows = metric_rows(far, OURS, tol, "realtime", held)
    assert {r.result for r in rows} == {NOT_JUDGED} and verdict_of(rows) == PASS


def test_a_missing_metric_fails(tol: ConformTolerances) -> None:
    rows = metric_rows({**OURS, "force_err_last_N": None}, OURS, tol, "lockstep", None)
    assert rows[1].result == FAIL and rows[1].detail == "not a number in your run"


def _output(
    stamps_ticks: list[int] | np.ndarray, values: list[list[float]] | None = None, **kw: object
) -> OutputStamps:
    stamps = np.asarray(stamps_ticks, dtype=np.int64) * TICK_NS
    vals = np.zeros((stamps.size, 2)) if values is None else np.array(values, dtype=float)
    args = {"topic": "torque_command", "period_ticks": 3, "limit": 15.0, "unit": "N m", **kw}
    return OutputStamps(stamps_ns=stamps, values=vals, **args)  # type: ignore[arg-type]


def test_every_control_tick_answered_once_passes() -> None:
    rows = output_rows([_output(np.arange(0, 7999, 3))], TICK_NS, 7999, "lockstep", 0.005)
    assert [r.result for r in rows] == [PASS, PASS, PASS]
    assert rows[1].mine == "2667 of 2667"


def test_a_stamp_one_tick_late_is_named_off_its_ticks() -> None:
    rows = output_rows([_output(np.arange(0, 7999, 3) + 1)], TICK_NS, 7999, "lockstep", 0.005)
    assert rows[0].result == FAIL and rows[0].mine == "2667 off"
    assert "first 0.001000 s" in rows[0].detail and "every 3 ticks" in rows[0].detail
    assert rows[1].result == FAIL and rows[1].detail == "2667 missed"


def test_a_stamp_between_ticks_is_off_its_ticks() -> None:
    out = _output(np.arange(0, 7999, 3))
    out.stamps_ns[5] += 500_000  # half a tick
    rows = output_rows([out], TICK_NS, 7999, "lockstep", 0.005)
    assert rows[0].mine == "1 off" and rows[1].detail == "1 missed"


def test_lockstep_wants_each_tick_once_realtime_a_share() -> None:
    ticks = np.arange(0, 7999, 3)
    twice = np.concatenate([ticks, ticks[:1]])
    assert output_rows([_output(twice)], TICK_NS, 7999, "lockstep", 0.005)[1].result == FAIL
    few_missed = np.delete(ticks, [100, 200])  # 2 of 2667: 0.07%
    assert output_rows([_output(few_missed)], TICK_NS, 7999, "lockstep", 0.005)[1].result == FAIL
    assert output_rows([_output(few_missed)], TICK_NS, 7999, "realtime", 0.005, (250, 7979))[1].result == PASS
    many_missed = ticks[ticks < 6000]  # the node stopped at 6 s
    assert output_rows([_output(many_missed)], TICK_NS, 7999, "realtime", 0.005, (250, 7979))[1].result == FAIL


@pytest.mark.parametrize("held", [False, None])
def test_realtime_ticks_answered_are_not_judged_when_realtime_did_not_hold(held: bool | None) -> None:
    """The node stalled by the machine misses ticks: its timing is not judged; its stamps and values are."""
    ticks = np.arange(0, 7999, 3)
    few = ticks[ticks < 6000]
    few[5] += 1  # one stamp off its tick: the node's own error, judged whatever the timing
    rows = output_rows([_output(few)], TICK_NS, 7999, "realtime", 0.005, (250, 7979), held)
    assert [r.result for r in rows] == [FAIL, NOT_JUDGED, PASS]
    assert "realtime did not hold" in rows[1].detail


def test_realtime_counts_only_the_judged_ticks() -> None:
    ticks = np.arange(300, 7999, 3)  # the first 0.3 s unanswered: before the judged span (from 0.3 s)
    row = output_rows([_output(ticks)], TICK_NS, 7999, "realtime", 0.0, (300, 7979))[1]
    assert row.result == PASS and row.mine == f"{len(range(300, 7980, 3))} of {len(range(300, 7980, 3))}"


def test_values_beyond_the_actuators_range_or_not_finite_fail() -> None:
    ticks = np.arange(0, 30, 3)
    values = [[1.0, -2.0]] * ticks.size
    assert output_rows([_output(ticks, values)], TICK_NS, 29, "lockstep", 0.0)[2].result == PASS
    values[4] = [15.5, 0.0]
    row = output_rows([_output(ticks, values)], TICK_NS, 29, "lockstep", 0.0)[2]
    assert row.result == FAIL and row.mine == "peak 15.5 N m"
    values[4] = [float("nan"), 0.0]
    assert output_rows([_output(ticks, values)], TICK_NS, 29, "lockstep", 0.0)[2].mine == "not finite"
    values[4] = [1e9, 0.0]
    unbounded = output_rows([_output(ticks, values, limit=None)], TICK_NS, 29, "lockstep", 0.0)[2]
    assert unbounded.result == PASS and unbounded.tolerance == "finite"


def _replayed(diff: float, matched: int = 10, expected: int = 10) -> dict:
    field = {"max_abs_diff": diff, "first_differing_tick": 42 if diff > 1e-9 else None}
    topic = {"expected": expected, "replayed": matched, "matched": matched, "fields": {"torque[0]": field}}
    return {"topics": {"torque_command": topic}}


def test_replay_rows_judge_against_the_tolerance_and_name_the_first_tick(tol: ConformTolerances) -> None:
    assert replay_rows(_replayed(0.5 * tol.replay_abs), ["torque_command"], tol)[0].result == PASS
    row = replay_rows(_replayed(10 * tol.replay_abs), ["torque_command"], tol)[0]
    assert row.result == FAIL and "torque[0] from tick 42" in row.detail
    short = replay_rows(_replayed(0.0, matched=9), ["torque_command"], tol)[0]  # a recorded tick not replayed
    assert short.result == FAIL and short.detail == "9 of 10 recorded ticks matched"
    assert replay_rows(_replayed(1.0), [], tol)[0].result == NOT_JUDGED


def test_a_replay_that_did_not_run_fails_with_its_reason(tol: ConformTolerances) -> None:
    (row,) = replay_rows(None, ["torque_command"], tol, "no output of the controller")
    assert row.result == FAIL and row.detail == "no output of the controller"
