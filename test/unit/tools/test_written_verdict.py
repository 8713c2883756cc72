"""A run's written verdict (sap_leg.tools.graph.summary.written_verdict, RUN_DIR/summary.json): what
``sapleg bench graph``'s held column and the realtime tests read."""

from __future__ import annotations

import json
from pathlib import Path

from sap_leg.core.realtime import Verdict
from sap_leg.tools.bench.graph import _held
from sap_leg.tools.graph.summary import SUMMARY_FILE, written_verdict


def _run_dir(tmp_path: Path, verdict: Verdict | None) -> Path:
    if verdict is not None:
        summary = {"nodes": {}, "restarts": {}, "bag": None, **verdict.as_dict()}
        (tmp_path / SUMMARY_FILE).write_text(json.dumps(summary), encoding="utf-8")
    return tmp_path


def _read(run_dir: Path) -> tuple[bool | None, list[str]]:
    verdict = written_verdict(run_dir)
    assert _held({"verdict": verdict}) == (None if verdict is None else verdict.held)
    return (None, []) if verdict is None else (verdict.held, list(verdict.reasons))


def test_a_run_that_did_not_hold_gives_its_reasons(tmp_path: Path) -> None:
    reasons = ("valve_loop: 61 of 6803 ticks (0.9%) without its normal output in time (bound 0.5%)",)
    assert _read(_run_dir(tmp_path, Verdict(False, reasons))) == (False, list(reasons))


def test_a_run_that_held_has_no_reasons(tmp_path: Path) -> None:
    assert _read(_run_dir(tmp_path, Verdict(True, ()))) == (True, [])


def test_a_revision_without_a_verdict_is_not_judged(tmp_path: Path) -> None:
    assert _read(_run_dir(tmp_path, None)) == (None, [])
