"""The end of a ``sapleg topic``/``node`` command (sap_leg.tools.ros.topic._Session.close): executor, node,
context in that order, and a teardown that sticks ends the process with every thread's traceback."""

from __future__ import annotations

import faulthandler
import subprocess
import sys
import textwrap
import time


def test_close_shuts_the_executor_down_before_the_node_and_the_context() -> None:
    from sap_leg.tools.ros.topic import _Session

    calls: list[str] = []

    class Recorder:
        def shutdown(self, timeout_sec: float | None = None) -> bool:
            calls.append("executor.shutdown")
            return True

        def destroy_node(self) -> None:
            calls.append("node.destroy_node")

        def try_shutdown(self) -> None:
            calls.append("rclpy.try_shutdown")

    session = object.__new__(_Session)
    session.executor = session.node = session.rclpy = Recorder()  # type: ignore[assignment]
    try:
        session.close()
    finally:
        faulthandler.cancel_dump_traceback_later()
    assert calls == ["executor.shutdown", "node.destroy_node", "rclpy.try_shutdown"]


def test_a_teardown_that_sticks_exits_1_and_says_where() -> None:
    code = textwrap.dedent(
        """
        import time
        import sap_leg.tools.ros.topic as topic

        topic.TEARDOWN_MAX_S = 0.5

        class Stuck:
            def shutdown(self, timeout_sec=None):
                return True

            def destroy_node(self):
                time.sleep(60)

        session = object.__new__(topic._Session)
        session.executor, session.node, session.rclpy = Stuck(), Stuck(), None
        session.close()
        """
    )
    started = time.monotonic()
    result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=50, check=False)
    took = time.monotonic() - started
    assert result.returncode == 1, result.stderr
    assert took < 30, f"the stuck teardown held the process {took:.1f} s"
    assert "Timeout" in result.stderr and "destroy_node" in result.stderr, result.stderr
