"""``sapleg bench graph``'s held column: each realtime run's own verdict, read from its summary.json."""

from __future__ import annotations

import json
from pathlib import Path

from sap_leg.core.realtime import Verdict
from sap_leg.tools.bench.graph import _held


def _run_dir(tmp_path: Path, verdict: Verdict | None) -> dict[str, Path]:
    if verdict is not None:
        summary = {"nodes": {}, "restarts": {}, "bag": None, **verdict.as_dict()}
        (tmp_path / "summary.json").write_text(json.dumps(summary), encoding="utf-8")
    return {"run_dir": tmp_path}


def test_a_run_that_did_not_hold_gives_its_reasons(tmp_path: Path) -> None:
    reasons = ("valve_loop: 61 of 6803 ticks (0.9%) without its normal output in time (bound 0.5%)",)
    assert _held(_run_dir(tmp_path, Verdict(False, reasons))) == (False, list(reasons))


def test_a_run_that_held_has_no_reasons(tmp_path: Path) -> None:
    assert _held(_run_dir(tmp_path, Verdict(True, ()))) == (True, [])


def test_a_revision_without_a_verdict_is_not_judged(tmp_path: Path) -> None:
    assert _held(_run_dir(tmp_path, None)) == (None, [])
