"""Reading recorded topics back for assertions (rosbags + the project's schema)."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np


def topic_messages(bag: Path, topic: str) -> list[tuple[int, Any]]:
    """(receive time ns, decoded message) of ``topic``, in file order."""
    from rosbags.rosbag2 import Reader

    from sap_leg.tools.bag.schemas import typestore

    store = typestore()
    with Reader(bag) as reader:
        conns = [c for c in reader.connections if c.topic == topic]
        return [(t, store.deserialize_cdr(raw, c.msgtype)) for c, t, raw in reader.messages(connections=conns)]


def stamps_ns(messages: list[tuple[int, Any]]) -> np.ndarray:
    return np.array([m.header.stamp.sec * 1_000_000_000 + m.header.stamp.nanosec for _, m in messages], dtype=np.int64)


def topic_types(bag: Path) -> dict[str, str]:
    from rosbags.rosbag2 import Reader

    with Reader(bag) as reader:
        return {c.topic: c.msgtype for c in reader.connections}


def raw_by_stamp(bag: Path, topic: str) -> list[tuple[int, bytes]]:
    """(stamp ns, serialized CDR bytes) of ``topic``, sorted: for exact comparisons."""
    from rosbags.rosbag2 import Reader

    from sap_leg.tools.bag.schemas import typestore

    store = typestore()
    out = []
    with Reader(bag) as reader:
        conns = [c for c in reader.connections if c.topic == topic]
        for c, _, raw in reader.messages(connections=conns):
            out.append((_stamp_ns(store.deserialize_cdr(raw, c.msgtype)), bytes(raw)))
    return sorted(out)


def _stamp_ns(msg: Any) -> int:
    """A message's graph time (ns): its header's, /clock's, /tf's first transform's; 0 unstamped (the URDF)."""
    if hasattr(msg, "clock"):
        stamp = msg.clock
    elif hasattr(msg, "transforms"):
        stamp = msg.transforms[0].header.stamp
    elif hasattr(msg, "header"):
        stamp = msg.header.stamp
    else:
        return 0
    return stamp.sec * 1_000_000_000 + stamp.nanosec
