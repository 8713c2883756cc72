"""The process around the leg's nodes: rclpy init with clear errors for bad params files, the data
thread and the services thread, the garbage collector kept quiet, a flushed exit with the node's code."""

from __future__ import annotations

import os
import sys
import threading
import time
from collections.abc import Callable
from typing import Any

import rclpy

from sap_leg.core.config import ConfigError
from sap_leg.nodes.base import LegNode
from sap_leg.nodes.params import params_source

__all__ = ["params_file_problem", "run_node", "run_nodes"]

SWITCH_INTERVAL_S = 5.0e-4
"""The interpreter's thread switch interval here (s, Python's default 5 ms): a /diagnostics callback
holding the GIL cannot keep the data thread from a message for longer."""


def _quiet_garbage_collector() -> None:
    """Move everything built at start-up out of the collector's view and collect young objects
    less often: a full collection pass stalls a 1 kHz loop for milliseconds. ``SAPLEG_GC=default``
    keeps Python's defaults (to measure the difference)."""
    import gc

    if os.environ.get("SAPLEG_GC") == "default":
        return
    gc.collect()
    gc.freeze()
    gc.set_threshold(50_000, 50, 1000)


def params_file_problem(argv: list[str]) -> str | None:
    """Why a ``--params-file`` of the command line cannot be read (one line), or None."""
    import yaml

    for i, arg in enumerate(argv[:-1]):
        if arg != "--params-file":
            continue
        path = argv[i + 1]
        if not os.path.isfile(path):
            return f"{path}: params file not found"
        try:
            with open(path, encoding="utf-8") as stream:
                data = yaml.safe_load(stream)
        except (OSError, yaml.YAMLError) as exc:
            mark = getattr(exc, "problem_mark", None)
            line = f" (line {mark.line + 1})" if mark else ""
            return f"{path}: not a readable YAML params file{line}: {getattr(exc, 'problem', exc)}"
        if not isinstance(data, dict) or not all(isinstance(v, dict) and "ros__parameters" in v for v in data.values()):
            return f"{path}: not a ROS 2 params file (expected '<node or /**>: ros__parameters: {{...}}')"
    return None


def _spin_services(executor: Any, nodes: list[LegNode]) -> None:
    """The second thread: parameter services and /diagnostics timers, until the data thread ends.

    The EventsExecutor catches SIGINT and SIGTERM itself (they surface here, not in the main thread):
    they stop the nodes' data thread."""
    from rclpy.executors import ExternalShutdownException

    try:
        while nodes[0].running():
            executor.spin_once(timeout_sec=0.2)
    except (ExternalShutdownException, KeyboardInterrupt):
        for node in nodes:
            node.request_stop()
    except Exception:
        for node in nodes:
            node.request_stop()
        if rclpy.ok():
            raise


def run_node(factory: Callable[[], LegNode], argv: list[str] | None = None) -> int:
    """Init rclpy, build the node (a bad parameter exits 2 with one line), run its data thread until
    the node finishes or SIGINT/SIGTERM arrives (services on an EventsExecutor in a second thread),
    flush, and return the exit code."""
    return run_nodes(lambda: [factory()], argv)


def run_nodes(
    build: Callable[[], list[LegNode]],
    argv: list[str] | None = None,
    *,
    threads: bool = False,
    finished: Callable[[], None] | None = None,
) -> int:
    """:func:`run_node` for the nodes ``build`` makes in one process; the first one's data thread drives
    the process (sap_leg.nodes.composed: the plant, which runs the other blocks after each sample), or with
    ``threads`` every node runs its own data thread (one leg's stack: nothing drives the others) and the
    process ends with the first. ``finished`` runs once the nodes have stopped and flushed, before they are
    destroyed (an in-process recorder closes its bag). The exit code is the first non-zero one of the nodes."""
    from rclpy.executors import ExternalShutdownException
    from rclpy.experimental import EventsExecutor

    args = argv if argv is not None else sys.argv
    prog = os.path.splitext(os.path.basename(sys.argv[0]))[0]
    problem = params_file_problem(args)
    if problem:
        print(f"{prog}: error: {problem}", file=sys.stderr, flush=True)
        return 2
    try:
        rclpy.init(args=args)
    except RuntimeError as exc:  # rcl's own parse of the ROS arguments, e.g. a params file it cannot read
        print(
            f"{prog}: error: {params_source(args)}: {str(exc).splitlines()[0].split(', at /')[0]}",
            file=sys.stderr,
            flush=True,
        )
        return 2
    nodes: list[LegNode] = []
    try:
        try:
            nodes = build()
        except ConfigError as exc:
            print(f"{prog}: error: {exc}", file=sys.stderr, flush=True)
            return 2
        driver = nodes[0]
        for node in nodes:
            print(f"[{node.get_name()}] endpoints up at {time.time():.6f} (unix time, s)", flush=True)
        # rclpy 7.1.6's EventsExecutor runs callbacks only in bounded spins (spin() and
        # spin_until_future_complete without a timeout never run one, measured here)
        executor = EventsExecutor()
        for node in nodes:
            executor.add_node(node)
        services = threading.Thread(target=_spin_services, args=(executor, nodes), name="services", daemon=True)
        sys.setswitchinterval(SWITCH_INTERVAL_S)
        _quiet_garbage_collector()
        services.start()
        others = [
            threading.Thread(target=node.run_loop, name=f"data-{node.get_name()}", daemon=True)
            for node in (nodes[1:] if threads else [])
        ]
        for thread in others:
            thread.start()
        try:
            driver.run_loop()
        except (KeyboardInterrupt, ExternalShutdownException):
            pass
        except Exception:
            # SIGINT/SIGTERM invalidates the context while the data thread may still publish: that is a
            # normal stop; anything raised while the context is alive is a real error
            if rclpy.ok():
                raise
        for node in nodes:
            if node.exit_code is None:
                node.finish(0)
        for thread in others:
            thread.join(timeout=2.0)
        services.join(timeout=2.0)
        codes = []
        for node in nodes:
            if rclpy.ok():
                node.flush()
            code = node.exit_code or 0
            codes.append(code)
            if node.exit_message:
                print(f"[{node.get_name()}] {node.exit_message}", file=sys.stderr if code else sys.stdout, flush=True)
            print(node.summary_line(), flush=True)
        if finished is not None:
            finished()
        return next((c for c in codes if c), 0)
    finally:
        for node in nodes:
            node.destroy_node()
        if rclpy.ok():
            rclpy.shutdown()
