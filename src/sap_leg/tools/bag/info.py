"""``sapleg bag info BAG``: what ``ros2 bag info`` prints, plus each topic's mean rate."""

from __future__ import annotations

import datetime as dt
import sys
from pathlib import Path

__all__ = ["bag_info"]


def _human_size(n: int) -> str:
    for unit in ("B", "KiB", "MiB", "GiB"):
        if n < 1024 or unit == "GiB":
            return f"{n:.1f} {unit}" if unit != "B" else f"{n} B"
        n /= 1024  # type: ignore[assignment]
    return f"{n} B"


def _when(ns: int) -> str:
    stamp = dt.datetime.fromtimestamp(ns / 1e9, tz=dt.timezone.utc)
    return f"{stamp.strftime('%b %d %Y %H:%M:%S.%f')[:-3]} UTC ({ns / 1e9:.9f})"


def bag_info(bag: Path, shown_as: Path | None = None) -> int:
    """Print the bag's summary; exit 2 with one line for a missing or unreadable bag.

    Args:
        bag: the rosbag2 directory read.
        shown_as: the name to use in messages (a recovered copy is read in place of the user's bag).
    """
    from rosbags.rosbag2 import Reader

    from sap_leg.tools.bag.trace import read_error

    if not (bag / "metadata.yaml").is_file():
        print(f"sapleg bag info: error: {shown_as or bag}: not a rosbag2 directory (no metadata.yaml)", file=sys.stderr)
        return 2
    try:
        with Reader(bag) as reader:
            files = sorted(p.name for p in bag.iterdir() if p.suffix in (".mcap", ".db3"))
            size = sum((bag / f).stat().st_size for f in files)
            duration_s = reader.duration / 1e9
            print(f"Files:             {'  '.join(files)}")
            print(f"Bag size:          {_human_size(size)}")
            print(f"Storage id:        {'mcap' if any(f.endswith('.mcap') for f in files) else 'sqlite3'}")
            print(f"Duration:          {duration_s:.3f}s")
            print(f"Start:             {_when(reader.start_time)}")
            print(f"End:               {_when(reader.end_time)}")
            print(f"Messages:          {reader.message_count}")
            lines = []
            for topic, meta in sorted(reader.topics.items()):
                rate = meta.msgcount / duration_s if duration_s > 0 else float("nan")
                lines.append(
                    f"Topic: {topic} | Type: {meta.msgtype} | Count: {meta.msgcount} | Rate: {rate:.1f} Hz | "
                    "Serialization Format: cdr"
                )
            print("Topic information: " + ("\n                   ".join(lines) if lines else "(none)"))
    except Exception as exc:  # rosbags raises several reader errors for damaged files
        print(f"sapleg bag info: error: {read_error(shown_as or bag, exc)}", file=sys.stderr)
        return 2
    return 0
