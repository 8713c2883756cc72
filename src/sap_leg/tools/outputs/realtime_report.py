"""What ``sapleg analyze`` says of a recording's timing: the realtime verdict from the bag alone
(sap_leg.tools.bag.timing.bag_verdict; a lockstep recording is not judged), in metrics.json under
``realtime``, and ``report.md``: a heading that says whether the run held realtime (one that did not is
marked: its figures are not the hardware's), the verdict's reasons, and the run's metrics beside the
in-process reference run's of the same scenario and length."""

from __future__ import annotations

import dataclasses
from pathlib import Path
from typing import Any

from sap_leg.core.realtime import Verdict, not_judged
from sap_leg.tools.outputs.summary import ROWS

__all__ = ["recording_verdict", "write_report"]


def recording_verdict(bag: Path, graph: Any, scenario: Any, mode: str, namespace: str) -> Verdict:
    """The verdict of a recording made in ``mode`` (its custom data's), its graph in ``namespace``."""
    from sap_leg.tools.bag.timing import bag_verdict

    if mode != "realtime":
        return not_judged(f"{mode} recording: graph time waits for every input, nothing to hold")
    return bag_verdict(bag, dataclasses.replace(graph, namespace=namespace), scenario)


def _heading(title: str, verdict: Verdict) -> str:
    if verdict.held is None:
        return f"# {title}"
    if verdict.held:
        return f"# {title}: realtime held"
    return f"# {title}: REALTIME NOT HELD (its figures are not the hardware's)"


def _cell(value: Any, scale: float) -> str:
    return f"{float(value) * scale:.2f}" if isinstance(value, (int, float)) else "-"


def write_report(
    out_dir: Path, title: str, verdict: Verdict, metrics: dict[str, Any], reference: dict[str, Any]
) -> Path:
    """Write ``out_dir/report.md``; returns its path. ``reference``: the in-process run's metrics."""
    lines = [_heading(title, verdict), "", *(f"    {line}" for line in verdict.lines()), ""]
    lines += ["| metric | this recording | reference run (in process) |", "| --- | ---: | ---: |"]
    for key, label, unit, scale in ROWS:
        if key == "wall_s":
            continue
        lines.append(f"| {label} ({unit}) | {_cell(metrics.get(key), scale)} | {_cell(reference.get(key), scale)} |")
    lines.append(
        f"| y_e_hat final (m) | {metrics['ground_hat_final']['y_e']:.5f} | {reference['ground_hat_final']['y_e']:.5f} |"
    )
    path = out_dir / "report.md"
    path.write_text("\n".join(lines) + "\n", encoding="utf-8")
    return path
