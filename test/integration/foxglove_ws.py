"""A Foxglove WebSocket client of our own for the tests (websockets + mcap_ros2's CDR decoder; not
foxglove-sdk's client): reads serverInfo and the advertised channels, subscribes to some and collects
their binary message frames (opcode 1: subscription id u32, log time u64, payload) for a time."""

from __future__ import annotations

import asyncio
import json
import struct
import time
from dataclasses import dataclass, field
from typing import Any

import websockets
from mcap.records import Schema
from mcap_ros2.decoder import DecoderFactory

SUBPROTOCOLS = ["foxglove.sdk.v1", "foxglove.websocket.v1"]


@dataclass
class Session:
    server_info: dict[str, Any] | None = None
    channels: dict[int, dict[str, Any]] = field(default_factory=dict)
    frames: dict[str, list[tuple[int, bytes]]] = field(default_factory=dict)
    """topic -> (log time ns, payload) in arrival order."""
    times: list[int] = field(default_factory=list)
    """Server times (opcode 2) received, ns."""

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
        await ws.send(
            json.dumps(
                {
                    "op": "subscribe",
                    "subscriptions": [{"id": i, "channelId": session.channel(t)["id"]} for i, t in subs.items()],
                }
            )
        )
        end = time.monotonic() + seconds
        while (left := end - time.monotonic()) > 0:
            try:
                raw = await asyncio.wait_for(ws.recv(), left)
            except asyncio.TimeoutError:
                break
            _take(session, raw, subs)
    return session


def _take(session: Session, raw: str | bytes, subs: dict[int, str]) -> None:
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
        return
    if raw[0] == 1:
        sub_id, log_time = struct.unpack_from("<IQ", raw, 1)
        if sub_id in subs:
            session.frames[subs[sub_id]].append((log_time, bytes(raw[13:])))
    elif raw[0] == 2:
        session.times.append(struct.unpack_from("<Q", raw, 1)[0])
