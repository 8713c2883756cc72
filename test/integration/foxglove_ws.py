"""A Foxglove WebSocket client of our own for the tests (websockets + mcap_ros2's CDR decoder; not
foxglove-sdk's client): reads serverInfo and the advertised channels, subscribes to some and collects
their binary message frames (opcode 1: subscription id u32, log time u64, payload) for a time.

A subscription the server answers with "Unknown channel ID: N" for a channel it has advertised is sent
again, once: foxglove-sdk 0.30.3's server sends a new channel's advertise before it enters the client's
channel map (rust/foxglove/src/websocket/connected_client.rs, advertise_channels: send, then insert), so
a client that subscribes at once can be refused. It happened to the channel advertised last (/tf, the
graph's last topic, for which the tests wait) in 4 of 48 runs of the live test; the refusals are kept
(:attr:`Session.refused`)."""

from __future__ import annotations

import asyncio
import json
import re
import struct
import time
from dataclasses import dataclass, field
from typing import Any

import websockets
from mcap.records import Schema
from mcap_ros2.decoder import DecoderFactory

SUBPROTOCOLS = ["foxglove.sdk.v1", "foxglove.websocket.v1"]
UNKNOWN_CHANNEL = re.compile(r"Unknown channel ID: (\d+)")
"""foxglove-sdk's status message refusing a subscription."""


@dataclass
class Session:
    server_info: dict[str, Any] | None = None
    channels: dict[int, dict[str, Any]] = field(default_factory=dict)
    frames: dict[str, list[tuple[int, bytes]]] = field(default_factory=dict)
    """topic -> (log time ns, payload) in arrival order."""
    times: list[int] = field(default_factory=list)
    """Server times (opcode 2) received, ns."""
    statuses: list[dict[str, Any]] = field(default_factory=list)
    """The server's status messages (op "status"), in arrival order."""
    refused: list[str] = field(default_factory=list)
    """Topics whose subscription the server refused as an unknown channel after advertising it (sent again)."""

    def channel(self, topic: str) -> dict[str, Any]:
        return next(c for c in self.channels.values() if c["topic"] == topic)

    def decoder(self, topic: str) -> Any:
        ch = self.channel(topic)
        return DecoderFactory().decoder_for(
            ch["encoding"],
            Schema(id=1, data=ch["schema"].encode(), encoding=ch["schemaEncoding"], name=ch["schemaName"]),
        )


def collect(
    url: str, topics: list[str], seconds: float, advertised: set[str] | None = None, advertise_timeout_s: float = 20.0
) -> Session:
    """Connect, wait until ``topics`` (and ``advertised``) are advertised, subscribe to ``topics``, and
    collect their frames for ``seconds``."""
    return asyncio.run(_collect(url, topics, seconds, advertised or set(), advertise_timeout_s))


async def _collect(
    url: str, topics: list[str], seconds: float, advertised: set[str], advertise_timeout_s: float
) -> Session:
    session = Session()
    async with websockets.connect(url, subprotocols=SUBPROTOCOLS, max_size=None) as ws:
        deadline = time.monotonic() + advertise_timeout_s
        wanted = set(topics) | advertised

        def seen() -> set[str]:
            return {c["topic"] for c in session.channels.values()}

        while session.server_info is None or not wanted <= seen():
            left = deadline - time.monotonic()
            if left <= 0:
                raise AssertionError(
                    f"not advertised within {advertise_timeout_s} s: {sorted(wanted - seen())}; got {sorted(seen())}"
                )
            try:
                raw = await asyncio.wait_for(ws.recv(), left)
            except asyncio.TimeoutError:
                continue
            _take(session, raw, {})
        subs = {}
        for i, topic in enumerate(topics):
            subs[i + 1] = topic
            session.frames[topic] = []
        await _subscribe(ws, session, subs)
        end = time.monotonic() + seconds
        while (left := end - time.monotonic()) > 0:
            try:
                raw = await asyncio.wait_for(ws.recv(), left)
            except asyncio.TimeoutError:
                break
            refused = _take(session, raw, subs)
            again = {i: t for i, t in subs.items() if t in refused and t not in session.refused}
            if again:
                session.refused += again.values()
                await _subscribe(ws, session, again)
    return session


async def _subscribe(ws: Any, session: Session, subs: dict[int, str]) -> None:
    """Subscribe (subscription id -> topic)."""
    await ws.send(
        json.dumps(
            {
                "op": "subscribe",
                "subscriptions": [{"id": i, "channelId": session.channel(t)["id"]} for i, t in subs.items()],
            }
        )
    )


def _take(session: Session, raw: str | bytes, subs: dict[int, str]) -> set[str]:
    """Take one message into ``session``; the topics of the advertised channels it calls unknown."""
    if isinstance(raw, str):
        message = json.loads(raw)
        if message.get("op") == "serverInfo":
            session.server_info = message
        elif message.get("op") == "advertise":
            for channel in message["channels"]:
                session.channels[channel["id"]] = channel
        elif message.get("op") == "unadvertise":
            for channel_id in message["channelIds"]:
                session.channels.pop(channel_id, None)
        elif message.get("op") == "status":
            session.statuses.append(message)
            unknown = UNKNOWN_CHANNEL.fullmatch(message.get("message", ""))
            if unknown and int(unknown.group(1)) in session.channels:
                return {session.channels[int(unknown.group(1))]["topic"]}
        return set()
    if raw[0] == 1:
        sub_id, log_time = struct.unpack_from("<IQ", raw, 1)
        if sub_id in subs:
            session.frames[subs[sub_id]].append((log_time, bytes(raw[13:])))
    elif raw[0] == 2:
        session.times.append(struct.unpack_from("<Q", raw, 1)[0])
    return set()
