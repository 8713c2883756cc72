"""Reading ``scripts/launch_graph.sh``'s standard output from a program (benchmarks, tests)."""

from __future__ import annotations

from collections.abc import Iterable

__all__ = ["read_until_connected"]


def read_until_connected(lines: Iterable[str], seen: list[str] | None = None) -> dict[str, int]:
    """The process id of each ``started NAME pid PID`` line, read up to and including the
    ``graph connected ...`` line (or to the end of ``lines``); every line read is appended to ``seen``."""
    pids: dict[str, int] = {}
    for line in lines:
        if seen is not None:
            seen.append(line)
        words = line.split()
        if len(words) == 4 and words[0] == "started" and words[2] == "pid":
            pids[words[1]] = int(words[3])
        if line.startswith("graph connected"):
            break
    return pids
