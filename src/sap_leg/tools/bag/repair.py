"""Bags the recorder did not close (killed): find them, read what they hold, rewrite them closed.

While recording, ``sapleg bag record`` keeps a marker file (:data:`MARKER`, with the bag's custom data)
in the bag directory and writes its data out every :data:`sap_leg.tools.bag.record.FLUSH_PERIOD_S`
(MCAP: a complete chunk; sqlite3: a commit); a clean stop writes metadata.yaml and removes the marker.
After a ``kill -9`` the directory has the marker (or storage files and no metadata.yaml), MCAP files
without their summary and footer, and no metadata.yaml. :func:`recover` reads every complete chunk of
such files (a torn last chunk is dropped: at most one flush period of data) and writes a closed bag;
:func:`reindex` (``sapleg bag reindex``) does so in place.
"""

from __future__ import annotations

import shutil
import sqlite3
import struct
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml

__all__ = [
    "MARKER",
    "BagRepairError",
    "Recovered",
    "is_unclosed",
    "marker_custom_data",
    "recover",
    "reindex",
    "storage_files",
]

MARKER = ".sapleg-recording.yaml"
_MAGIC = b"\x89MCAP0\r\n"


class BagRepairError(Exception):
    """A bag that cannot be recovered; the message is one line for the user."""


@dataclass
class Recovered:
    """What :func:`recover` read from an unclosed bag."""

    counts: dict[str, int] = field(default_factory=dict)
    first_ns: int | None = None
    last_ns: int | None = None
    dropped_bytes: int = 0
    """Bytes at the end of the storage files that were not a complete record (the torn last chunk)."""
    custom: dict[str, str] = field(default_factory=dict)
    storage: str = "mcap"


def storage_files(bag: Path) -> list[Path]:
    """The bag's MCAP/sqlite3 files, in recording order (split parts included)."""
    # the bag's own files, and the recorder's open parts (.parts/NAME_I/): never a search of the whole
    # tree under a directory that is not a bag (``sapleg bag info /`` walked the file system)
    files = [p for p in (*bag.glob("*"), *bag.glob(".parts/*/*")) if p.suffix in (".mcap", ".db3") and p.is_file()]

    def part_index(p: Path) -> tuple[int, str]:
        tail = p.stem.rsplit("_", 1)[-1]
        return (int(tail) if tail.isdigit() else 0, str(p))

    return sorted(files, key=part_index)


def is_unclosed(bag: Path) -> bool:
    """Was the bag left open by its recorder (marker present, or storage files and no metadata.yaml)?"""
    return (bag / MARKER).is_file() or (not (bag / "metadata.yaml").is_file() and bool(storage_files(bag)))


def marker_custom_data(bag: Path) -> dict[str, str]:
    """The custom data the recorder wrote into the marker at start ({} without a readable marker)."""
    try:
        data = yaml.safe_load((bag / MARKER).read_text(encoding="utf-8")) or {}
    except (OSError, yaml.YAMLError):
        return {}
    return {str(k): str(v) for k, v in (data.get("custom_data") or {}).items()}


def _string(buf: bytes, at: int) -> tuple[str, int]:
    (n,) = struct.unpack_from("<I", buf, at)
    return buf[at + 4 : at + 4 + n].decode("utf-8"), at + 4 + n


def _chunk_messages(
    body: bytes, channels: dict[int, tuple[str, str]], schemas: dict[int, str]
) -> Iterator[tuple[str, str, int, bytes]]:
    """Messages of one MCAP chunk record body (schemas and channels inside it are registered)."""
    _, _, uncompressed_size, _ = struct.unpack_from("<QQQI", body, 0)
    compression, at = _string(body, 28)
    (size,) = struct.unpack_from("<Q", body, at)
    records = body[at + 8 : at + 8 + size]
    if compression:
        raise BagRepairError(
            f"chunk compression '{compression}' is not supported by the repair (the recorder writes none)"
        )
    if len(records) != uncompressed_size:
        raise BagRepairError("a chunk's records do not have the size its header gives")
    pos = 0
    while pos + 9 <= len(records):
        op = records[pos]
        (length,) = struct.unpack_from("<Q", records, pos + 1)
        rec = records[pos + 9 : pos + 9 + length]
        pos += 9 + length
        if op == 0x03:
            (sid,) = struct.unpack_from("<H", rec, 0)
            schemas[sid] = _string(rec, 2)[0]
        elif op == 0x04:
            cid, sid = struct.unpack_from("<HH", rec, 0)
            topic, _ = _string(rec, 4)
            channels[cid] = (topic, schemas.get(sid, ""))
        elif op == 0x05:
            cid, _, log_time, _ = struct.unpack_from("<HIQQ", rec, 0)
            topic, msgtype = channels[cid]
            yield topic, msgtype, log_time, rec[22:]


def _scan_mcap(path: Path, found: Recovered) -> Iterator[tuple[str, str, int, bytes]]:
    """Messages of every complete chunk of an MCAP file that may lack its summary and footer."""
    data = path.read_bytes()
    if not data.startswith(_MAGIC):
        raise BagRepairError(f"{path}: not an MCAP file")
    channels: dict[int, tuple[str, str]] = {}
    schemas: dict[int, str] = {}
    pos = len(_MAGIC)
    while pos + 9 <= len(data):
        op = data[pos]
        (length,) = struct.unpack_from("<Q", data, pos + 1)
        if pos + 9 + length > len(data):
            break  # the torn last record
        body = data[pos + 9 : pos + 9 + length]
        pos += 9 + length
        if op == 0x06:
            yield from _chunk_messages(body, channels, schemas)
        elif op in (0x0F, 0x02):  # data end / footer: a closed file
            pos = len(data)
            break
    found.dropped_bytes += len(data) - pos


def _scan_sqlite(path: Path) -> Iterator[tuple[str, str, int, bytes]]:
    """Messages of a rosbag2 sqlite3 file (committed rows only)."""
    try:
        conn = sqlite3.connect(f"file:{path}?mode=ro", uri=True)
        topics = {tid: (name, kind) for tid, name, kind in conn.execute("SELECT id, name, type FROM topics")}
        for tid, stamp, data in conn.execute("SELECT topic_id, timestamp, data FROM messages ORDER BY id"):
            yield (*topics[tid], int(stamp), bytes(data))
    except sqlite3.Error as exc:
        raise BagRepairError(f"{path}: cannot read the sqlite3 file: {exc}") from None


def recover(bag: Path, out: Path) -> Recovered:
    """Write the messages of the unclosed ``bag`` as a closed rosbag2 bag ``out`` (same storage).

    Raises:
        BagRepairError: no storage file, an unreadable one, or a type unknown to the schema.
    """
    from rosbags.rosbag2 import StoragePlugin, Writer

    from sap_leg.tools.bag.schemas import typestore

    files = storage_files(bag)
    if not files:
        raise BagRepairError(f"{bag}: no .mcap or .db3 file to recover")
    found = Recovered(custom=marker_custom_data(bag), storage="sqlite3" if files[0].suffix == ".db3" else "mcap")
    store = typestore()
    writer = Writer(
        out, version=9, storage_plugin=StoragePlugin.SQLITE3 if found.storage == "sqlite3" else StoragePlugin.MCAP
    )
    writer.open()
    connections: dict[str, Any] = {}
    try:
        for key, value in found.custom.items():
            writer.set_custom_data(key, value)
        for path in files:
            messages = _scan_sqlite(path) if path.suffix == ".db3" else _scan_mcap(path, found)
            for topic, msgtype, stamp, data in messages:
                if topic not in connections:
                    if msgtype not in store.fielddefs:
                        raise BagRepairError(f"{path}: topic {topic} has type '{msgtype}', unknown to the schema")
                    connections[topic] = writer.add_connection(topic, msgtype, typestore=store)
                    found.counts[topic] = 0
                writer.write(connections[topic], stamp, data)
                found.counts[topic] += 1
                found.first_ns = stamp if found.first_ns is None else min(found.first_ns, stamp)
                found.last_ns = stamp if found.last_ns is None else max(found.last_ns, stamp)
    except (struct.error, KeyError) as exc:
        raise BagRepairError(f"{bag}: damaged storage file: {exc!r}") from None
    finally:
        writer.close()
    return found


def reindex(bag: Path) -> Recovered:
    """Repair the unclosed ``bag`` in place: its recovered messages in closed storage files, a
    metadata.yaml, no marker. The old files are removed only once the new bag is complete.

    Raises:
        BagRepairError: the bag is closed already, or cannot be recovered.
    """
    if not is_unclosed(bag):
        raise BagRepairError(f"{bag}: the bag is closed (it has metadata.yaml); nothing to repair")
    work = bag / ".reindex"
    if work.exists():
        shutil.rmtree(work)
    work.mkdir()
    staging = work / bag.name  # the writer names its file and metadata after this directory
    found = recover(bag, staging)
    for path in storage_files(bag):
        if staging not in path.parents:
            path.unlink()
    for path in staging.iterdir():
        path.rename(bag / path.name)
    for leftover in (bag / ".parts", work):
        if leftover.is_dir():
            shutil.rmtree(leftover)
    (bag / MARKER).unlink(missing_ok=True)
    return found
