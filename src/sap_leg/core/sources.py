"""Whose messages a node uses: per input topic, only the graph's own publisher's.

The wiring (sap_leg.nodes.topics) names one publisher node per topic. A node's reader may be matched with
others too: any process in reach can create a publisher on ``/sap/leg/torque_command``. Every message
carries the id of the writer that sent it (its DDS GUID, the rmw publisher gid); the graph knows each
writer's node name. :class:`SourceFilter` admits the messages of one writer per topic, the graph's:

- the first writer seen of the expected node name and namespace becomes the topic's owner;
- a second writer of that name is not admitted while the owner is alive: listed by the graph and heard
  from within ``owner_silent_s`` (a node restarted after a kill takes over; a name thief beside a live
  owner does not);
- any other writer is an intruder: its messages are dropped before they are decoded, counted per topic
  and writer, and :meth:`intruders` reports it while it publishes;
- a writer the graph cannot name yet (the names of a participant's nodes come in a message of their
  own, which may lag its data) is judged again every ``refresh_s``; until then its messages are held, in
  order (``hold``: lockstep, where every message is needed). In realtime (no ``hold``) held messages
  would come late, in a burst, so there: a writer not named yet that is the only candidate (no owner
  alive, no other writer listed but a dead owner) is heard provisionally until it is named (a node
  restarted into a running graph, whose names take 0.3-1 s to reach the others: the valve loop ignoring
  a restarted controller's commands that long let its adaptive law wind up and command beyond the
  100 N m bound, a cascade); any other is dropped and counted as ``unnamed``. After ``unresolved_s``
  it counts as an intruder of unknown name, looked up again every ``recheck_s`` (a name that comes
  later still makes it the owner).

No ROS here: ``lookup(topic)`` gives the writers the graph lists, as (gid, node's full name or None).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

__all__ = ["GRAPH", "Intrusion", "SourceFilter"]

GRAPH = "graph"
"""The verdict on the owner's gid."""
PROVISIONAL = "provisional"
"""The verdict on a sole candidate not named yet (realtime): heard until it is named."""
_CLASH = " (a second publisher of the graph's node name)"
UNKNOWN = "unknown publisher"
"""The verdict on a writer the graph could not name within ``unresolved_s``."""


@dataclass
class Intrusion:
    """Messages dropped from one writer on one topic."""

    topic: str
    name: str
    """Its node's full name, as the graph lists it (or 'unknown publisher')."""
    count: int = 0
    last_s: float = float("-inf")
    """When its last message arrived (s, the node's clock)."""


@dataclass
class SourceFilter:
    """Admits each input topic's messages from its owner only (see the module's docstring).

    Args:
        expected: topic -> full name of the node that publishes it in the graph (``/sap/leg/plant``).
        lookup: topic -> the writers the graph lists on it: (gid bytes, node full name or None if not
            known yet).
        owner_silent_s: an owner not heard from for this long (s) may be replaced by a new writer of its name.
        unresolved_s: a writer the graph cannot name for this long (s) is an intruder.
        refresh_s: least time (s) between two lookups of a topic for writers not judged yet.
        recheck_s: least time (s) between two lookups for a second writer of the graph's name.
        hold: hold the messages of a writer not named yet (True) or drop them (False).
    """

    expected: dict[str, str]
    lookup: Callable[[str], list[tuple[bytes, str | None]]]
    owner_silent_s: float = 1.0
    unresolved_s: float = 3.0
    refresh_s: float = 0.005
    recheck_s: float = 0.5
    hold: bool = True
    unnamed: int = 0
    """Messages dropped because their writer was not named yet (``hold`` False)."""
    provisional: int = 0
    """Messages heard from a sole candidate before it was named (``hold`` False)."""
    verdicts: dict[str, dict[bytes, str]] = field(default_factory=dict)
    """topic -> gid -> GRAPH or the intruder's name."""
    owner: dict[str, bytes] = field(default_factory=dict)
    owner_heard_s: dict[str, float] = field(default_factory=dict)
    intrusions: dict[tuple[str, bytes], Intrusion] = field(default_factory=dict)
    dropped: int = 0
    lookups: int = 0
    _held: list[tuple[Any, ...]] = field(default_factory=list)
    _first_seen_s: dict[bytes, float] = field(default_factory=dict)
    _next_lookup_s: dict[tuple[str, bytes], float] = field(default_factory=dict)

    def __post_init__(self) -> None:
        for topic in self.expected:
            self.verdicts.setdefault(topic, {})

    def sort(self, messages: list[tuple[Any, ...]], now_s: float) -> list[tuple[Any, ...]]:
        """The admitted ones of ``messages`` (tuples (topic, data, arrival_s, gid), in arrival order),
        after those held from earlier calls that are admitted now; the order of each writer's messages
        is kept. Dropped ones are counted."""
        if self._held:
            messages, self._held = self._held + messages, []
        out = []
        held_gids: set[bytes] = set()
        for message in messages:
            topic, gid = message[0], message[3]
            verdict = self.verdicts[topic].get(gid)
            if verdict is GRAPH:
                out.append(message)
                self.owner_heard_s[topic] = message[2]
                continue
            if gid in held_gids:  # an earlier message of this writer is held: keep the order
                self._held.append(message)
                continue
            if verdict is None or verdict is PROVISIONAL or verdict is UNKNOWN or verdict.endswith(_CLASH):
                verdict = self._judge(topic, gid, now_s, verdict)
            if verdict is PROVISIONAL:
                out.append(message)
                self.provisional += 1
                continue
            if verdict is None:
                if self.hold:
                    held_gids.add(gid)
                    self._held.append(message)
                else:
                    self.unnamed += 1
            elif verdict is GRAPH:
                out.append(message)
                self.owner_heard_s[topic] = message[2]
            else:
                self._drop(topic, gid, verdict, message[2])
        return out

    def prime(self, now_s: float) -> bool:
        """Before the data flows: take as owner of each topic without one the writer of the expected
        name the graph lists, if any (one lookup per such topic). True once every topic has an owner."""
        for topic, expected in self.expected.items():
            if topic in self.owner:
                continue
            self.lookups += 1
            named = [gid for gid, name in self.lookup(topic) if name == expected]
            if named:
                self.owner[topic] = named[0]
                self.owner_heard_s[topic] = now_s
                self.verdicts[topic][named[0]] = GRAPH
        return len(self.owner) == len(self.expected)

    def held(self) -> int:
        """Messages held until their writer is known."""
        return len(self._held)

    def intruders(self, now_s: float, within_s: float) -> list[Intrusion]:
        """The writers whose messages were dropped within the last ``within_s`` (s), most first."""
        recent = [i for i in self.intrusions.values() if now_s - i.last_s <= within_s]
        return sorted(recent, key=lambda i: -i.count)

    def dropped_by_topic(self) -> dict[str, int]:
        """Dropped messages per topic."""
        out: dict[str, int] = {}
        for intrusion in self.intrusions.values():
            out[intrusion.topic] = out.get(intrusion.topic, 0) + intrusion.count
        return out

    # --- judging one writer --------------------------------------------------------------------
    def _judge(self, topic: str, gid: bytes, now_s: float, verdict: str | None) -> str | None:
        """GRAPH, PROVISIONAL, an intruder's name, or None (not known yet: hold or drop)."""
        key = (topic, gid)
        if now_s < self._next_lookup_s.get(key, float("-inf")):
            return verdict
        self.lookups += 1
        listed = dict(self.lookup(topic))
        name = listed.get(gid)
        if name is None:
            first = self._first_seen_s.setdefault(gid, now_s)
            if now_s - first < self.unresolved_s:
                self._next_lookup_s[key] = now_s + self.refresh_s
                owner = self.owner.get(topic)
                others = [g for g in listed if g not in (gid, owner)]
                if not self.hold and not others and not self._owner_alive(topic, listed, now_s):
                    self.verdicts[topic][gid] = PROVISIONAL
                    return PROVISIONAL
                self.verdicts[topic].pop(gid, None)
                return None
            verdict = UNKNOWN
            self._next_lookup_s[key] = now_s + self.recheck_s
        elif name != self.expected[topic]:
            verdict = name
        else:
            owner = self.owner.get(topic)
            if owner is None or owner == gid or not self._owner_alive(topic, listed, now_s):
                if owner is not None and owner != gid:
                    self.verdicts[topic].pop(owner, None)
                self.owner[topic] = gid
                self.owner_heard_s[topic] = now_s
                verdict = GRAPH
            else:
                verdict = name + _CLASH
                self._next_lookup_s[key] = now_s + self.recheck_s
        self.verdicts[topic][gid] = verdict
        return verdict

    def _owner_alive(self, topic: str, listed: dict[bytes, str | None], now_s: float) -> bool:
        """Is the topic's owner listed by the graph and heard from within ``owner_silent_s``?"""
        owner = self.owner.get(topic)
        return (
            owner is not None and owner in listed and now_s - self.owner_heard_s.get(topic, now_s) < self.owner_silent_s
        )

    def _drop(self, topic: str, gid: bytes, name: str, arrival_s: float) -> None:
        intrusion = self.intrusions.get((topic, gid))
        if intrusion is None:
            intrusion = self.intrusions[(topic, gid)] = Intrusion(topic, name)
        intrusion.name = name
        intrusion.count += 1
        intrusion.last_s = max(intrusion.last_s, arrival_s)
        self.dropped += 1
