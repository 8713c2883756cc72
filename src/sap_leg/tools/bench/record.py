"""A benchmark's output file: what ``sapleg bench NAME`` printed, with when, at which revision, how long it
took and the machine's phase beside it, as ``DIR/NAME.json`` (default ``out/bench/``).

The documentation's benchmarks page is generated from such files (``docs/bench-results/``, the figures of
record: ``sapleg bench --save docs/bench-results NAME ...`` writes one there), never from prose. The phase:
this shared 2-core VM runs fast and slow by 10-50%; a pure-Python loop of 10 million iterations timed just
before the benchmark (the smaller, the faster the phase: compare files by it) and the load average say
which phase the figures are of."""

from __future__ import annotations

import contextlib
import io
import json
import os
import subprocess
import sys
import time
from collections.abc import Callable
from datetime import datetime, timezone
from pathlib import Path
from typing import Any

__all__ = ["FIELDS", "phase", "read_result", "run_saved"]

FIELDS = ("benchmark", "command", "started_utc", "revision", "exit_code", "wall_s", "phase", "output")
"""Every key of an output file (read_result refuses a file without one)."""
LOOP_ITERATIONS = 10_000_000


def phase() -> dict[str, Any]:
    """The machine's phase now: a pure-Python loop's time (s), the 1-minute load average, the cores."""
    start = time.perf_counter()
    total = 0
    for i in range(LOOP_ITERATIONS):
        total += i
    loop_s = time.perf_counter() - start
    return {"python_loop_10M_s": round(loop_s, 3), "load_1min": round(os.getloadavg()[0], 2), "cores": os.cpu_count()}


def _revision() -> str:
    from sap_leg.resources import checkout_root

    try:
        done = subprocess.run(
            ["git", "-C", str(checkout_root()), "describe", "--always", "--dirty"],
            capture_output=True,
            text=True,
            timeout=10,
        )
    except (OSError, subprocess.TimeoutExpired):
        return "unknown"
    return done.stdout.strip() or "unknown"


class _Tee(io.TextIOBase):
    """Writes go to ``stream`` and are kept."""

    def __init__(self, stream: Any) -> None:
        self.stream = stream
        self.kept = io.StringIO()

    def write(self, text: str) -> int:
        self.kept.write(text)
        return int(self.stream.write(text))

    def flush(self) -> None:
        self.stream.flush()


def run_saved(name: str, argv: list[str], out_dir: Path, run: Callable[[list[str]], int]) -> int:
    """``run(argv)`` (the benchmark's main) with what it prints kept, then ``out_dir/NAME.json`` written;
    its exit code."""
    measured = phase()
    started = datetime.now(timezone.utc).isoformat(timespec="seconds")
    tee = _Tee(sys.stdout)
    begin = time.monotonic()
    with contextlib.redirect_stdout(tee):  # type: ignore[type-var]
        code = run(argv)  # argparse's --help or a usage error raise SystemExit through: no output file
    result = {
        "benchmark": name,
        "command": " ".join(["sapleg", "bench", name, *argv]),
        "started_utc": started,
        "revision": _revision(),
        "exit_code": code,
        "wall_s": round(time.monotonic() - begin, 1),
        "phase": measured,
        "output": tee.kept.getvalue().splitlines(),
    }
    out_dir.mkdir(parents=True, exist_ok=True)
    path = out_dir / f"{name}.json"
    path.write_text(json.dumps(result, indent=1) + "\n", encoding="utf-8")
    print(f"[bench] wrote {path}", file=sys.stderr)
    return code


def read_result(path: Path) -> dict[str, Any]:
    """An output file, checked.

    Raises:
        ValueError: not JSON, or a key of FIELDS missing.
    """
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, json.JSONDecodeError) as exc:
        raise ValueError(f"{path}: not a benchmark's output file: {exc}") from None
    missing = [key for key in FIELDS if key not in data]
    if missing:
        raise ValueError(f"{path}: not a benchmark's output file: no {', '.join(missing)}")
    return dict(data)
