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
"""

from __future__ import annotations

import sys
from pathlib import Path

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


def build(params_dir: Path) -> list[LegNode]:
    """The plant (first: it drives) and the other three nodes, each with its own params file."""

    def own(name: str) -> list[str]:
        return ["--ros-args", "--params-file", str(params_dir / f"{name}.yaml")]

    consumers: list[SampleDrivenNode] = [cls(cli_args=own(name)) for name, cls in ORDER]
    plant = PlantNode(cli_args=own("plant"))
    nodes: list[LegNode] = [plant, *consumers]
    for node in nodes:
        node.defer_tool_outputs = True  # estimates and ground truth go out after the valve currents

    schedule = plant.schedule

    def run_blocks(tick: int) -> None:
        for consumer in consumers:
            if schedule.runs_at(consumer.block, tick):  # between control ticks their samples wait in the reader
                consumer.pump()
        for node in nodes:
            node.flush_tool_outputs()

    plant.after_publish = run_blocks
    return nodes


def main(argv: list[str] | None = None) -> int:
    """Console entry point ``sapleg-graph``."""
    args = list(sys.argv if argv is None else argv)
    if "--params-dir" not in args[:-1]:
        print("sapleg-graph: error: --params-dir DIR is required (the files of `sapleg params`)", file=sys.stderr)
        return 2
    at = args.index("--params-dir")
    params_dir = Path(args[at + 1])
    del args[at : at + 2]
    missing = [name for name in ("plant", *(n for n, _ in ORDER)) if not (params_dir / f"{name}.yaml").is_file()]
    if missing:
        print(f"sapleg-graph: error: {params_dir}: no params file for {', '.join(missing)}", file=sys.stderr)
        return 2
    return run_nodes(lambda: build(params_dir), args)
