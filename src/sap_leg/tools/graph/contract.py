"""What an external node must do to take a node's place in the graph (``launch_graph.sh --external NODE``),
from the wiring table: its name, its inputs and outputs with their types, rates and QoS, the lockstep rule
and the command line that gives it the scenario's parameters. docs/your-node.md is the same contract for
a reader. No ROS import.

    python -m sap_leg.tools.graph.contract ROBOT NODE FULL_NAME PARAMS_FILE
"""

from __future__ import annotations

import os
import re
import shlex
import sys
from collections.abc import Mapping
from pathlib import Path

from sap_leg.core.config import ConfigError, params_entry
from sap_leg.core.wiring import CONTROL_PERIOD, TICK, graph

__all__ = ["DISCOVERY_VARIABLES", "contract", "main", "start_line"]

DISCOVERY_VARIABLES = ("FASTRTPS_DEFAULT_PROFILES_FILE", "ROS_AUTOMATIC_DISCOVERY_RANGE")
"""The graph's discovery as scripts/discovery.sh sets it for our nodes, which an external node is given too:
on rmw's own LOCALHOST (shared memory, Fast DDS's default timings) a node joins as well, but in 5 of 33
realtime runs of the example started so the valve loop matched its torque_command writer 1.0-2.2 s after
the recorder had (the leg limp that long), in none of 24 with these (16 of the example, 8 of our controller
started by hand)."""
_START = re.compile(r"start it: ((?:[A-Z_][A-Z0-9_]*=(?:'[^']*'|[^'\s]\S*) )*)YOUR_COMMAND (--ros-args .*)$")

_RATES = {TICK: "1 kHz, every tick", CONTROL_PERIOD: "333 Hz, every control period (3 ticks)"}


def contract(robot: str, node: str, full_name: str, params_file: Path, env: Mapping[str, str] | None = None) -> str:
    """The lines launch_graph.sh prints for an external ``node`` (the table's name, e.g. ``lf/controller``)
    running as ``full_name``, its parameters in ``params_file``; its start line sets the discovery
    variables ``env`` (default: this process's, the launch's) has.

    Raises:
        KeyError: the graph has no such node.
        ConfigError: the params file cannot be read.
    """
    table = graph(robot)
    table.check_node(node)
    _, values = params_entry(params_file, "/**")
    namespace, _, name = full_name.rpartition("/")
    lockstep = values.get("mode") == "lockstep"
    given = os.environ if env is None else env
    assignments = "".join(f"{k}={shlex.quote(given[k])} " for k in DISCOVERY_VARIABLES if given.get(k))

    def row(topic_name: str) -> str:
        t = table.topic(topic_name)
        return f"{table.full_name(topic_name)} ({t.type_name}, {_RATES.get(t.every, t.every)})"

    qos = (
        f"reliable, transient-local, keep last {values.get('qos_depth')}, readers and writers (lockstep)"
        if lockstep
        else f"writers reliable and volatile, readers best effort, keep last {values.get('qos_depth')} (realtime)"
    )
    rule = (
        "answer each tick you run at (its inputs stamped with that tick) with outputs stamped with the same "
        "tick, every output topic once; the plant waits for them"
        if lockstep
        else "answer the newest inputs at your rate, stamped with their tick; late or missing outputs trip the "
        "watchdogs of your consumers (their safe states)"
    )
    return "\n".join(
        [
            f"external {node}: the graph waits for your node {full_name} (namespace {namespace}, name {name})",
            "  it subscribes to: " + "; ".join(row(t) for t in table.inputs_of(node)),
            "  it publishes:     " + "; ".join(row(t) for t in table.published_by(node)),
            f"  QoS: {qos}",
            f"  {'lockstep' if lockstep else 'realtime'}: {rule}",
            f"  start it: {assignments}YOUR_COMMAND --ros-args -r __ns:={namespace} -r __node:={name} "
            f"--params-file {params_file}",
            "  (the contract: docs/your-node.md)",
        ]
    )


def start_line(line: str) -> tuple[dict[str, str], list[str]] | None:
    """The environment and the ROS arguments of the contract's ``start it:`` line (None: not that line)."""
    found = _START.search(line.rstrip("\n"))
    if found is None:
        return None
    env = dict(item.split("=", 1) for item in shlex.split(found.group(1)))
    return env, shlex.split(found.group(2))


def main(argv: list[str] | None = None) -> int:
    args = sys.argv[1:] if argv is None else argv
    if len(args) != 4:
        print(__doc__.strip().splitlines()[-1].strip(), file=sys.stderr)
        return 2
    robot, node, full_name, params_file = args
    try:
        print(contract(robot, node, full_name, Path(params_file)), flush=True)
    except (KeyError, ConfigError) as exc:
        print(f"launch_graph.sh: --external {node}: {exc.args[0] if exc.args else exc}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
