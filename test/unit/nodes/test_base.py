"""The node base's contract: what a node must provide is abstract, so a node that forgets one cannot be built."""

from __future__ import annotations

import pytest

pytest.importorskip("rclpy")

from sap_leg.nodes.base import LegNode  # noqa: E402 - after the skip
from sap_leg.nodes.sample_driven import SampleDrivenNode  # noqa: E402


def test_a_sample_driven_node_without_process_and_safe_output_cannot_be_built() -> None:
    class Half(SampleDrivenNode):
        block = "controller"

        def safe_state(self) -> str:
            return "nothing"

    with pytest.raises(TypeError, match=r"abstract class Half.*process.*safe_output"):
        Half("controller", [])


def test_a_leg_node_must_say_its_safe_state_watchdog_and_data_loop() -> None:
    assert LegNode.__abstractmethods__ == frozenset({"safe_state", "watchdog_state", "run_loop"})
    assert SampleDrivenNode.__abstractmethods__ == frozenset({"safe_state", "process", "safe_output"})
