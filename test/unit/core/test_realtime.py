"""The realtime verdict (sap_leg.core.realtime): each bound breaks one over its value and holds at it, the
live counter and the recording's arrays give the same figures for the same events, and the plant's limp
ticks, latency and lateness from receive times match closed forms."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from sap_leg.core.config import ConfigError, SafetyParams, load_scenario, with_settings
from sap_leg.core.realtime import (
    NodeTiming,
    TimingCounter,
    Verdict,
    consumer_timing,
    judge,
    judged_ticks,
    not_judged,
    output_timeouts,
    limp_ticks,
    plant_timing,
)
from sap_leg.core.wiring import LEG_GRAPH, ROBOT_GRAPH

TICK_S = 1e-3
BOUNDS = load_scenario("stage12").realtime


def test_the_config_bounds_are_the_documented_ones() -> None:
    assert (BOUNDS.limp_ticks_max, BOUNDS.missed_share_max) == (20, 0.005)
    assert (BOUNDS.latency_p99_max_s, BOUNDS.lateness_p99_max_s) == (0.010, 0.005)


@pytest.mark.parametrize(
    ("field", "at", "over", "words"),
    [
        ("limp", 20, 21, "21 ticks integrated with zero current of 14000 (bound 20)"),
        ("latency_p99_s", 0.010, 0.0101, "sample->current p99 10.1 ms (bound 10 ms)"),
        ("lateness_p99_s", 0.005, 0.0052, "p99 5.2 ms after their deadline (bound 5 ms)"),
    ],
)
def test_each_plant_bound_holds_at_its_value_and_breaks_above(field: str, at: float, over: float, words: str) -> None:
    fine = NodeTiming("plant", ticks=14000, latency_p99_s=0.001, lateness_p99_s=0.001)
    assert dataclasses.replace(fine, **{field: at}).problems(BOUNDS) == []
    (problem,) = dataclasses.replace(fine, **{field: over}).problems(BOUNDS)
    assert problem.startswith("plant: ") and words in problem


@pytest.mark.parametrize("kind", ["late", "safe", "unanswered"])
def test_a_consumer_breaks_its_share_by_any_kind_of_miss(kind: str) -> None:
    ticks = 10000  # 0.5%: 50 ticks may miss
    for missed, broken in ((50, False), (51, True)):
        answered = ticks - missed if kind == "unanswered" else ticks
        timing = NodeTiming(
            "valve_loop",
            ticks=ticks,
            answered=answered,
            safe=missed if kind == "safe" else 0,
            late=missed if kind == "late" else 0,
        )
        assert timing.missed == missed
        problems = timing.problems(BOUNDS)
        assert bool(problems) == broken
    assert problems == [
        f"valve_loop: 51 of 10000 ticks (0.5%) without its normal output in time: {51 if kind == 'late' else 0} late, "
        f"{51 if kind == 'safe' else 0} in its safe state, {51 if kind == 'unanswered' else 0} unanswered (bound 0.5%)"
    ]


def test_a_consumer_with_no_ticks_breaks_nothing() -> None:
    assert NodeTiming("controller").problems(BOUNDS) == []


def test_the_verdict_names_every_broken_bound_and_every_missing_node() -> None:
    plant = NodeTiming("plant", ticks=100, limp=30, latency_p99_s=0.001, lateness_p99_s=0.001)
    valve = NodeTiming("valve_loop", ticks=100, answered=100)
    verdict = judge([plant, valve], BOUNDS, missing=["controller"])
    assert verdict.held is False
    assert verdict.reasons == (
        "controller: no figures (it did not finish the run)",
        "plant: 30 ticks integrated with zero current of 100 (bound 20)",
    )
    assert verdict.lines()[0] == "realtime_held: false"
    held = judge([dataclasses.replace(plant, limp=0), valve], BOUNDS)
    assert held.held is True and held.reasons == ()
    assert held.lines() == ["realtime_held: true (every bound of config/realtime.yaml held)"]
    assert not_judged("lockstep run").lines() == ["realtime_held: n/a (lockstep run)"]


def test_a_verdict_survives_its_json_form() -> None:
    verdict = judge([NodeTiming("plant", ticks=5, limp=1, latency_p99_s=0.002)], BOUNDS)
    again = Verdict.from_dict(verdict.as_dict())
    assert again.held == verdict.held and again.reasons == verdict.reasons
    assert again.nodes[0].latency_p99_s == 0.002 and math.isnan(again.nodes[0].lateness_p99_s)
    assert verdict.as_dict()["timing"]["plant"]["lateness_p99_s"] is None  # NaN is null in JSON


def test_the_judged_span_leaves_out_the_start_up_and_the_stop() -> None:
    assert judged_ticks(BOUNDS, TICK_S, 14000) == (250, 13980)  # 0.25 s and 0.02 s
    assert judged_ticks(BOUNDS, TICK_S, None) == (250, None)
    assert judged_ticks(BOUNDS, TICK_S, 100) == (250, 250)  # shorter than the start-up: nothing judged


def test_output_timeouts_are_the_watchdogs_of_each_blocks_consumers() -> None:
    safety = dataclasses.replace(
        load_scenario("stage12").safety,
        current_timeout_s=0.011,
        torque_command_timeout_s=0.012,
        reference_timeout_s=0.013,
    )
    assert isinstance(safety, SafetyParams)
    assert output_timeouts(LEG_GRAPH, safety) == {"valve_loop": 0.011, "controller": 0.012, "coordinator": 0.013}
    assert output_timeouts(ROBOT_GRAPH, safety) == {"valve_loop": 0.011, "controller": 0.012, "coordinator": 0.013}


def _events(period: int) -> list[tuple[int, str]]:
    """A consumer's run of 1000 ticks: answered normally, but its ticks 400-419 in its safe state, 600-609
    late, 800-804 unanswered; its first safe tick's output sent twice."""
    out = []
    for tick in range(0, 1000, period):
        if 400 <= tick < 420:
            out.append((tick, "safe"))
        elif 600 <= tick < 610:
            out.append((tick, "late"))
        elif not 800 <= tick < 805:
            out.append((tick, "normal"))
    first_safe = next(event for event in out if event[1] == "safe")
    out.insert(out.index(first_safe), first_safe)
    return out


@pytest.mark.parametrize("period", [1, 3])
def test_the_live_counter_and_the_recording_count_a_consumer_alike(period: int) -> None:
    bounds = dataclasses.replace(BOUNDS, startup_s=0.1, end_margin_s=0.0)
    live = TimingCounter("valve_loop", period, bounds, TICK_S, 1000)
    for tick in range(1000):
        live.seen(tick)
    for tick, kind in _events(period):
        live.output(tick, safe=kind == "safe", late=kind == "late")
    js_ticks = np.arange(1000)
    js_times = 5.0 + js_ticks * TICK_S + 2e-4  # the least delayed sample fixes the grid: 2e-4 s after it
    events = _events(period)
    out_ticks = np.array([t for t, _ in events])
    out_times = np.array([5.0 + t * TICK_S + (0.0105 if k == "late" else 0.0008) for t, k in events]) + 2e-4
    out_safe = np.array([k == "safe" for _, k in events])
    recorded = consumer_timing(
        "valve_loop",
        period,
        (js_ticks, js_times),
        (out_ticks, out_times, out_safe),
        span=(100, 1000),
        tick_s=TICK_S,
        timeout_s=0.010,
    )
    expected = {
        1: NodeTiming("valve_loop", ticks=900, answered=895, safe=20, late=10),
        3: NodeTiming("valve_loop", ticks=300, answered=298, safe=6, late=4),  # 402, ..., 417; 600, ..., 609; 801, 804
    }[period]
    assert live.total() == expected
    assert recorded == expected


def test_the_live_counter_judges_each_period_on_its_own() -> None:
    live = TimingCounter("controller", 3, dataclasses.replace(BOUNDS, startup_s=0.0), TICK_S, None)
    for tick in range(0, 300, 3):
        live.seen(tick)
        live.output(tick, safe=tick >= 150)
    first = live.period()
    assert (first.ticks, first.answered, first.safe) == (100, 100, 50)
    for tick in range(300, 600, 3):
        live.seen(tick)
        live.output(tick, safe=False)
    second = live.period()
    assert (second.ticks, second.answered, second.safe) == (100, 100, 0)
    assert second.problems(BOUNDS) == [] and first.problems(BOUNDS) != []
    assert live.total().safe == 50 and live.total().ticks == 200


def test_the_live_plant_counts_its_judged_ticks_and_percentiles() -> None:
    live = TimingCounter("plant", 1, dataclasses.replace(BOUNDS, startup_s=0.01, end_margin_s=0.01), TICK_S, 1000)
    rng = np.random.default_rng(1)
    latency = rng.uniform(0.0003, 0.003, 1000)
    for tick in range(1000):
        live.integrated(tick, limp=tick % 100 == 0)
        live.latency(tick, float(latency[tick]))
        live.lateness(tick, 1e-5 * tick)
    timing = live.total()
    assert (timing.ticks, timing.limp) == (980, 9)  # ticks 10..989; 100, 200, ..., 900
    assert timing.latency_p99_s == pytest.approx(np.percentile(latency[10:990], 99), rel=1e-12)
    assert timing.lateness_p99_s == pytest.approx(np.percentile(1e-5 * np.arange(10, 990), 99), rel=1e-12)
    assert math.isnan(live.total(percentiles=False).latency_p99_s)


def _plant_streams(gap: tuple[int, int] | None = None, zero: tuple[int, int] | None = None) -> tuple:
    """1000 ticks: sample k received at 10 + k ms (tick 500: 3 ms late), its currents 0.6 ms after; none
    stamped in ``gap``, all zero in ``zero``."""
    js_ticks = np.arange(1000)
    js_times = 10.0 + js_ticks * TICK_S
    js_times[500] += 0.003
    keep = np.ones(1000, dtype=bool) if gap is None else ~((js_ticks >= gap[0]) & (js_ticks < gap[1]))
    vc_ticks = js_ticks[keep]
    vc_times = js_times[keep] + 0.0006
    vc_zero = np.zeros(vc_ticks.size, dtype=bool) if zero is None else (vc_ticks >= zero[0]) & (vc_ticks < zero[1])
    return js_ticks, js_times, (vc_ticks, vc_times, vc_zero)


def test_the_plant_from_a_recording_nominal() -> None:
    js_ticks, js_times, currents = _plant_streams()
    timing = plant_timing(js_ticks, js_times, [currents], span=(100, 990), tick_s=TICK_S, current_timeout_s=0.010)
    assert (timing.ticks, timing.limp) == (890, 0)
    assert timing.latency_p99_s == pytest.approx(0.0006, abs=1e-9)  # tick 500's sample is late with its answer
    assert timing.lateness_p99_s == pytest.approx(0.0, abs=1e-9)  # one late sample in 890 is under the 1%


def test_the_plant_from_a_recording_counts_a_stall_of_its_currents_as_the_plant_does() -> None:
    """No currents stamped 300-349: the plant holds tick 299's (received at 299.6 ms) until they are older
    than 10 ms, at the moments it integrates ticks 309 ... (sample k + 1's receive time): tick k is limp when
    (k + 1) - 299.6 > 10 ms, i.e. k >= 309, until tick 350's currents, received at 350.6 ms, before tick
    350's moment (351 ms): ticks 309-349 limp, 41 of them."""
    js_ticks, js_times, currents = _plant_streams(gap=(300, 350))
    timing = plant_timing(js_ticks, js_times, [currents], span=(100, 990), tick_s=TICK_S, current_timeout_s=0.010)
    assert timing.limp == 41


def test_the_plant_from_a_recording_counts_zero_currents_as_limp_and_any_legs() -> None:
    js_ticks, js_times, currents = _plant_streams(zero=(200, 230))
    one = plant_timing(js_ticks, js_times, [currents], span=(100, 990), tick_s=TICK_S, current_timeout_s=0.010)
    # tick k integrates the currents of k: zero for k in 200..229
    assert one.limp == 30
    _, _, fine = _plant_streams()
    two = plant_timing(js_ticks, js_times, [fine, currents], span=(100, 990), tick_s=TICK_S, current_timeout_s=0.010)
    assert two.limp == 30  # a tick with any leg's currents at zero


def test_a_bad_bound_is_refused_naming_its_key() -> None:
    scenario = load_scenario("stage12")
    with pytest.raises(ConfigError, match=r"key 'limp_ticks_max': value -1 is not allowed"):
        with_settings(scenario, ["realtime.limp_ticks_max=-1"])
    with pytest.raises(ConfigError, match=r"key 'latency_p99_max_s': value 'fast' is not allowed"):
        with_settings(scenario, ["realtime.latency_p99_max_s=fast"])
    with pytest.raises(ConfigError, match=r"key 'missed_share_max': value 1.5 is not allowed"):
        with_settings(scenario, ["realtime.missed_share_max=1.5"])
    with pytest.raises(
        ConfigError, match=r"key 'lateness_p99_max_s': value \.nan is not allowed|key 'lateness_p99_max_s'"
    ):
        with_settings(scenario, ["realtime.lateness_p99_max_s=.nan"])


def test_a_period_judges_the_ticks_whose_answers_can_have_come() -> None:
    """At a period's end the consumer has seen samples whose answers are still on their way: a period judges
    the ticks up to settle_ticks before the newest sample, with their answers (so none counts more answers
    than ticks); an answer later than that is missing in its period and stays so."""
    periods = {}
    for settle in (2, 0):
        live = TimingCounter("valve_loop", 1, dataclasses.replace(BOUNDS, startup_s=0.0), TICK_S, None, settle)
        periods[settle] = []
        for tick in range(3000):
            live.seen(tick)
            if tick >= 2:
                live.output(tick - 2, safe=False)  # answers two samples behind
            if tick % 1000 == 999:
                periods[settle].append(live.period())
        assert live.total().answered == 2998
    assert [(p.ticks, p.answered) for p in periods[2]] == [(998, 998), (1000, 1000), (1000, 1000)]
    assert [(p.ticks, p.answered) for p in periods[0]] == [(1000, 998), (1000, 998), (1000, 998)]


def test_late_answers_are_refused_as_the_plant_refuses_them() -> None:
    """A valve loop stopped from tick 300 to 900 answers samples 300-320 when it runs again (received at
    0.90 s, stamped 0.30-0.32 s): the plant refused them (more than 10 ms older than its tick), so the
    recording says limp from tick 309 (10 ms after the last currents it took) to the first fresh answer."""
    js_ticks = np.arange(1000)
    js_times = 10.0 + js_ticks * TICK_S
    on_time = np.arange(300)
    late = np.arange(300, 321)
    fresh = np.arange(901, 1000)
    vc_ticks = np.concatenate([on_time, late, fresh])
    vc_times = np.concatenate([10.0 + on_time * TICK_S + 6e-4, np.full(late.size, 10.9), 10.0 + fresh * TICK_S + 6e-4])
    flags = limp_ticks(
        js_ticks, js_times, vc_ticks, vc_times, np.zeros(vc_ticks.size, bool), current_timeout_s=0.010, tick_s=TICK_S
    )
    limp = sorted(k for k, f in flags.items() if f)
    assert limp == list(range(309, 901))  # tick 901's answer, received at 901.6 ms, is there before 902's sample
