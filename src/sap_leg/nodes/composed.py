"""The four nodes in one process (``sapleg-graph``), as ROS 2 composition runs several nodes in one
container: each node keeps its name, parameters, topics and services, and the tools see the same graph.

One data thread drives them: the plant's (sap_leg.nodes.plant), which after publishing each sample runs
the coordinator, the controller and the valve loop in the schedule's order on what they have received,
then sends what only the tools read (contact, ground and parameter estimates).
Between nodes of one process Fast DDS delivers a message to the reader before ``publish`` returns, so
each block finds its inputs there and the valve currents of tick k are back before the plant's next
deadline; the recorder and other tools still get every message over the shared-memory transport. The
per-node code path is the one-process-per-node one (SampleDrivenNode.receive/step); only the waiting
differs. The default graph stays one process per node (scripts/launch_graph.sh; ``--composed`` here).

    sapleg-graph --params-dir DIR [--ros-args -r __ns:=/sap/leg ...]

With the quadruped's params files (graph.robot: quadruped) it is the whole robot in one process
(launch_graph.sh --robot quadruped --composed: each leg's nodes in their leg's namespace), or with
``--leg LEG`` one leg's controller and valve loop, each on a data thread of its own (``--composed-legs``:
one process per leg stack, as a robot with a computer per leg).
"""

from __future__ import annotations

import sys
from collections.abc import Callable
from pathlib import Path
from typing import Any

from sap_leg.core.config.robot import LEGS
from sap_leg.core.wiring import ROBOT_NAMESPACE
from sap_leg.nodes.base import LegNode
from sap_leg.nodes.runner import run_nodes
from sap_leg.nodes.sample_driven import SampleDrivenNode
from sap_leg.nodes.controller import ControllerNode
from sap_leg.nodes.coordinator import CoordinatorNode
from sap_leg.nodes.plant import PlantNode
from sap_leg.nodes.valve_loop import ValveLoopNode

__all__ = ["build", "main"]

ORDER = (("coordinator", CoordinatorNode), ("controller", ControllerNode), ("valve_loop", ValveLoopNode))
"""The sample-driven blocks in the order the schedule runs them within a tick."""


def build(params_dir: Path, after_tick: Callable[[int], None] | None = None) -> list[LegNode]:
    """The plant (first: it drives) and the other three nodes, each with its own params file; ``after_tick``
    runs after each tick's blocks and tool outputs (an in-process recorder writes there)."""

    def own(name: str) -> list[str]:
        return ["--ros-args", "--params-file", str(params_dir / f"{name}.yaml")]

    consumers: list[SampleDrivenNode] = [cls(cli_args=own(name)) for name, cls in ORDER]
    return _driven_by(PlantNode(cli_args=own("plant")), consumers, after_tick)


def _driven_by(
    plant: PlantNode, consumers: list[SampleDrivenNode], after_tick: Callable[[int], None] | None
) -> list[LegNode]:
    """The plant first, then ``consumers`` (in the schedule's order), run in the plant's thread: after each
    sample it publishes, the consumers the schedule runs at that tick take it and answer, then every node's
    tool outputs go out (estimates and ground truth after the valve currents), then ``after_tick``."""
    nodes: list[LegNode] = [plant, *consumers]
    for node in nodes:
        node.defer_tool_outputs = True
    schedule = plant.schedule

    def run_blocks(tick: int) -> None:
        for consumer in consumers:
            if schedule.runs_at(consumer.block, tick):  # between control ticks their samples wait in the reader
                consumer.pump()
        for node in nodes:
            node.flush_tool_outputs()
        if after_tick is not None:
            after_tick(tick)

    plant.after_publish = run_blocks
    return nodes


def build_robot(params_dir: Path, namespace: str, after_tick: Callable[[int], None] | None = None) -> list[LegNode]:
    """The whole quadruped in one process (``--composed``): its plant (first: it drives), gait coordinator
    and every leg's controller and valve loop, each leg's in that leg's namespace under ``namespace``."""
    from sap_leg.nodes.gait_coordinator import GaitCoordinatorNode
    from sap_leg.nodes.robot_plant import RobotPlantNode

    def own(name: str, leg: str = "") -> list[str]:
        args = ["--ros-args", "--params-file", str(params_dir / f"{name}.yaml")]
        return [*args, "-r", f"__ns:={namespace}/{leg}"] if leg else args

    coordinator = GaitCoordinatorNode(cli_args=own("coordinator"))
    controllers = [ControllerNode(cli_args=own("controller", leg)) for leg in LEGS]
    valves = [ValveLoopNode(cli_args=own("valve_loop", leg)) for leg in LEGS]
    consumers: list[SampleDrivenNode] = [coordinator, *controllers, *valves]  # the schedule's order, every leg
    return _driven_by(RobotPlantNode(cli_args=own("plant")), consumers, after_tick)


def build_leg_stack(params_dir: Path, namespace: str, leg: str) -> list[LegNode]:
    """One leg's controller and valve loop in one process (``--composed-legs``: a computer per leg), in
    ``namespace``/``leg``; each runs its own data thread (no plant here to drive them)."""

    def own(name: str) -> list[str]:
        return ["--ros-args", "--params-file", str(params_dir / f"{name}.yaml"), "-r", f"__ns:={namespace}/{leg}"]

    return [ValveLoopNode(cli_args=own("valve_loop")), ControllerNode(cli_args=own("controller"))]


def _robot_of(params_dir: Path) -> str:
    """graph.robot of the params files (leg when the plant's file does not say), read by the config loader
    (a bad file: its one-line ConfigError)."""
    from sap_leg.core.config import read_yaml_mapping

    section: Any = next(iter(read_yaml_mapping(params_dir / "plant.yaml").values()), {})
    params: Any = section.get("ros__parameters", {}) if isinstance(section, dict) else {}
    return str(params.get("robot", "leg")) if isinstance(params, dict) else "leg"


def _take(args: list[str], flag: str) -> str | None:
    """The value of ``flag`` in ``args`` (both removed), or None."""
    if flag not in args[:-1]:
        return None
    at = args.index(flag)
    value = args[at + 1]
    del args[at : at + 2]
    return value


Recording = Callable[[], Callable[[list[LegNode]], tuple[Callable[[int], None], Callable[[], None]]]]
"""An in-process recorder: started before the nodes are built (it hears them from their start), it takes
the built nodes and gives its hooks: (what runs after each tick, what closes it)."""


def main(argv: list[str] | None = None, recording: Recording | None = None) -> int:
    """Console entry point ``sapleg-graph``: the leg's four nodes; with params files of the quadruped, the
    whole robot, or with ``--leg LEG`` one leg's controller and valve loop. ``recording``: the whole graph
    records itself (sap_leg.tools.bag.inprocess; not with ``--leg``)."""
    args = list(sys.argv if argv is None else argv)
    given = _take(args, "--params-dir")
    if given is None:
        print("sapleg-graph: error: --params-dir DIR is required (the files of `sapleg params`)", file=sys.stderr)
        return 2
    params_dir = Path(given)
    leg = _take(args, "--leg")
    names = ("plant", *(n for n, _ in ORDER))
    missing = [name for name in names if not (params_dir / f"{name}.yaml").is_file()]
    if missing:
        print(f"sapleg-graph: error: {params_dir}: no params file for {', '.join(missing)}", file=sys.stderr)
        return 2
    robot = _robot_of(params_dir)
    if leg is not None:
        if robot != "quadruped" or leg not in LEGS:
            print(
                f"sapleg-graph: error: --leg {leg}: a leg of the quadruped's params files ({', '.join(LEGS)})",
                file=sys.stderr,
            )
            return 2
        return run_nodes(lambda: build_leg_stack(params_dir, ROBOT_NAMESPACE, leg), args, threads=True)
    hooks: dict[str, Any] = {}

    def after_tick(tick: int) -> None:
        hooks["tick"](tick)

    def built(make: Callable[[], list[LegNode]]) -> list[LegNode]:
        attach = recording() if recording is not None else None
        nodes = make()
        if attach is not None:
            hooks["tick"], hooks["close"] = attach(nodes)
        return nodes

    tick_hook = after_tick if recording is not None else None
    finished = (lambda: hooks["close"]()) if recording is not None else None
    if robot == "quadruped":
        return run_nodes(
            lambda: built(lambda: build_robot(params_dir, ROBOT_NAMESPACE, tick_hook)), args, finished=finished
        )
    return run_nodes(lambda: built(lambda: build(params_dir, tick_hook)), args, finished=finished)
