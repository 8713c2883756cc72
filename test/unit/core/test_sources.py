"""sap_leg.core.sources: only the graph's own publisher of each input is heard (no ROS: the graph's list
of writers is a dictionary the test edits)."""

from __future__ import annotations

from sap_leg.core.sources import SourceFilter

OWNER, THIEF, FOREIGN, RESTARTED = b"o" * 16, b"t" * 16, b"f" * 16, b"r" * 16
PLANT = "/sap/leg/plant"


class Graph:
    """The writers the graph lists per topic: gid -> node name (None: not known yet)."""

    def __init__(self) -> None:
        self.writers: dict[str, dict[bytes, str | None]] = {"joint_states": {}}
        self.lookups = 0

    def __call__(self, topic: str) -> list[tuple[bytes, str | None]]:
        self.lookups += 1
        return list(self.writers[topic].items())


def _msg(gid: bytes, n: int, at: float) -> tuple[str, bytes, float, bytes]:
    return ("joint_states", bytes([n]), at, gid)


def _filter(graph: Graph) -> SourceFilter:
    return SourceFilter({"joint_states": PLANT}, graph)


def test_the_owner_is_admitted_and_a_foreign_writer_dropped_counted_and_reported_while_it_publishes() -> None:
    graph = Graph()
    graph.writers["joint_states"] = {OWNER: PLANT, FOREIGN: "/intruder"}
    f = _filter(graph)
    out = f.sort(
        [_msg(OWNER, 0, 0.0), _msg(FOREIGN, 1, 0.0), _msg(OWNER, 2, 0.001), _msg(FOREIGN, 3, 0.001)], now_s=0.001
    )
    assert [m[1] for m in out] == [b"\x00", b"\x02"]
    assert f.dropped == 2 and f.dropped_by_topic() == {"joint_states": 2}
    (intrusion,) = f.intruders(now_s=0.5, within_s=1.0)
    assert (intrusion.topic, intrusion.name, intrusion.count) == ("joint_states", "/intruder", 2)
    assert f.intruders(now_s=1.5, within_s=1.0) == []  # silent for a period: no longer reported
    lookups = graph.lookups
    f.sort([_msg(OWNER, 4, 2.0), _msg(FOREIGN, 5, 2.0)], now_s=2.0)
    assert graph.lookups == lookups  # judged writers cost no lookup


def test_a_second_writer_of_the_graph_s_name_is_dropped_while_the_owner_lives_and_takes_over_after() -> None:
    graph = Graph()
    graph.writers["joint_states"] = {OWNER: PLANT}
    f = _filter(graph)
    assert len(f.sort([_msg(OWNER, 0, 0.0)], now_s=0.0)) == 1
    graph.writers["joint_states"][THIEF] = PLANT
    assert f.sort([_msg(THIEF, 1, 0.1), _msg(OWNER, 2, 0.1)], now_s=0.1) == [_msg(OWNER, 2, 0.1)]
    assert "second publisher of the graph's node name" in f.intruders(0.1, 1.0)[0].name
    # the owner dies (killed): silent for owner_silent_s; its name's next writer is the graph's
    del graph.writers["joint_states"][OWNER]
    graph.writers["joint_states"][RESTARTED] = PLANT
    out = f.sort([_msg(RESTARTED, 3, 2.0)], now_s=2.0)
    assert out == [_msg(RESTARTED, 3, 2.0)] and f.owner["joint_states"] == RESTARTED
    assert f.sort([_msg(OWNER, 4, 2.1)], now_s=2.1) == [] and f.held() == 1  # the old gid: no longer the graph's


def test_a_silent_but_listed_owner_is_replaced_only_after_owner_silent_s() -> None:
    graph = Graph()
    graph.writers["joint_states"] = {OWNER: PLANT, RESTARTED: PLANT}
    f = _filter(graph)
    f.sort([_msg(OWNER, 0, 0.0)], now_s=0.0)
    assert f.sort([_msg(RESTARTED, 1, 0.5)], now_s=0.5) == []  # 0.5 s < 1 s: the owner may live
    assert f.sort([_msg(RESTARTED, 2, 1.2)], now_s=1.2) == [_msg(RESTARTED, 2, 1.2)]  # rechecked after recheck_s


def test_a_writer_not_named_yet_is_held_in_order_then_admitted_or_after_unresolved_s_dropped() -> None:
    graph = Graph()
    graph.writers["joint_states"] = {OWNER: None}  # the data came before the node's name
    f = _filter(graph)
    assert f.sort([_msg(OWNER, 0, 0.0), _msg(OWNER, 1, 0.0)], now_s=0.0) == [] and f.held() == 2
    assert f.sort([_msg(OWNER, 2, 0.002)], now_s=0.002) == [] and f.held() == 3  # refresh_s not passed: no lookup
    graph.writers["joint_states"][OWNER] = PLANT
    out = f.sort([_msg(OWNER, 3, 0.006)], now_s=0.006)
    assert [m[1][0] for m in out] == [0, 1, 2, 3] and f.held() == 0
    graph.writers["joint_states"][FOREIGN] = None  # never named
    f.sort([_msg(FOREIGN, 9, 0.01)], now_s=0.01)
    assert f.held() == 1 and f.dropped == 0
    assert f.sort([_msg(FOREIGN, 10, 3.02)], now_s=3.02) == [] and f.held() == 0 and f.dropped == 2
    assert f.intruders(3.02, 1.0)[0].name == "unknown publisher"
    graph.writers["joint_states"][FOREIGN] = "/late_named"  # looked up again after recheck_s
    f.sort([_msg(FOREIGN, 11, 3.6)], now_s=3.6)
    assert f.verdicts["joint_states"][FOREIGN] == "/late_named" and f.dropped == 3


def test_priming_takes_the_listed_writer_of_the_expected_name_as_owner_before_data_comes() -> None:
    graph = Graph()
    graph.writers["joint_states"] = {FOREIGN: "/intruder", OWNER: None}
    f = _filter(graph)
    assert not f.prime(0.0) and "joint_states" not in f.owner  # the plant not named yet
    graph.writers["joint_states"][OWNER] = PLANT
    assert f.prime(0.02) and f.owner["joint_states"] == OWNER
    lookups = graph.lookups
    assert f.sort([_msg(OWNER, 0, 0.03)], now_s=0.03) == [_msg(OWNER, 0, 0.03)] and graph.lookups == lookups
    assert f.prime(0.04) and graph.lookups == lookups  # nothing left to learn


def test_without_hold_the_messages_of_a_writer_not_named_yet_are_dropped_and_counted_not_held() -> None:
    graph = Graph()
    graph.writers["joint_states"] = {OWNER: None, FOREIGN: None}  # two candidates: neither is heard unnamed
    f = SourceFilter({"joint_states": PLANT}, graph, hold=False)
    assert f.sort([_msg(OWNER, 0, 0.0), _msg(OWNER, 1, 0.0)], now_s=0.0) == [] and f.held() == 0
    assert f.unnamed == 2 and f.dropped == 0  # not an intrusion (yet)
    graph.writers["joint_states"][OWNER] = PLANT
    assert f.sort([_msg(OWNER, 2, 0.006)], now_s=0.006) == [_msg(OWNER, 2, 0.006)]


def test_without_hold_a_sole_writer_not_named_yet_is_heard_provisionally_until_named() -> None:
    graph = Graph()
    graph.writers["joint_states"] = {OWNER: PLANT}
    f = SourceFilter({"joint_states": PLANT}, graph, hold=False)
    f.sort([_msg(OWNER, 0, 0.0)], now_s=0.0)
    # the owner killed (still listed until its lease ends, silent); its restart not named yet: the sole candidate
    graph.writers["joint_states"][RESTARTED] = None
    assert f.sort([_msg(RESTARTED, 1, 2.0)], now_s=2.0) == [_msg(RESTARTED, 1, 2.0)] and f.provisional == 1
    assert f.sort([_msg(RESTARTED, 2, 2.001)], now_s=2.001) == [_msg(RESTARTED, 2, 2.001)]  # no lookup before refresh_s
    graph.writers["joint_states"][RESTARTED] = PLANT
    assert (
        f.sort([_msg(RESTARTED, 3, 2.01)], now_s=2.01) == [_msg(RESTARTED, 3, 2.01)]
        and f.owner["joint_states"] == RESTARTED
    )
    assert f.provisional == 2
    # beside a live owner a writer not named yet is not heard; once named a stranger, it is an intruder
    graph.writers["joint_states"][FOREIGN] = None
    assert f.sort([_msg(RESTARTED, 4, 2.02), _msg(FOREIGN, 5, 2.02)], now_s=2.02) == [_msg(RESTARTED, 4, 2.02)]
    assert f.unnamed == 1
    graph.writers["joint_states"][FOREIGN] = "/intruder"
    assert f.sort([_msg(FOREIGN, 6, 2.03)], now_s=2.03) == [] and f.dropped == 1
