"""Which topics ``sapleg foxglove`` takes in ROS: what a client wants, the latched ones and /clock, of
those advertised; the rest are advertised but not subscribed (no message of the graph sent to the bridge)."""

from __future__ import annotations

from sap_leg.tools.ros.foxglove import SUBSCRIBED_ALWAYS, topics_to_take

ADVERTISED = {"/clock", "/tf", "/robot_description", "/sap/leg/joint_states", "/sap/leg/leg_state", "/diagnostics"}


def test_no_client_takes_the_latched_topics_and_the_clock_only() -> None:
    assert topics_to_take(set(), {"/robot_description"}, ADVERTISED) == {"/robot_description", "/clock"}


def test_a_clients_topics_are_taken_and_no_other_data_topic() -> None:
    taken = topics_to_take({"/sap/leg/joint_states", "/tf"}, {"/robot_description"}, ADVERTISED)
    assert taken == {"/sap/leg/joint_states", "/tf", "/robot_description", "/clock"}
    assert "/sap/leg/leg_state" not in taken and "/diagnostics" not in taken


def test_a_realtime_graph_without_a_clock_takes_no_clock() -> None:
    advertised = ADVERTISED - {"/clock"}
    assert topics_to_take(set(), set(), advertised) == set()
    assert SUBSCRIBED_ALWAYS == ("/clock",)


def test_a_topic_not_advertised_is_not_taken() -> None:
    assert topics_to_take({"/somewhere/else"}, set(), ADVERTISED) == {"/clock"}
