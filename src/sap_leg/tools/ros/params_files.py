"""ROS 2 params files for the nodes, written from a validated scenario (one file per node).

Each file is ``/**: ros__parameters: {...}`` so it applies whatever the namespace; it holds the node's
own block, the schedule, graph and safety blocks, and ``use_sim_time`` (false: every node computes from the
stamps of its inputs, which carry graph time, and stamps its /diagnostics with the graph time of the tick
it handled last; /clock, published by the plant in lockstep, is for the tools).
"""

from __future__ import annotations

import dataclasses
from pathlib import Path
from typing import Any

import yaml

from sap_leg.core.config import ConfigError, GraphParams, Scenario, block_from_mapping

__all__ = ["NODES", "node_parameters", "write_params_files"]

NODES = ("plant", "controller", "coordinator", "valve_loop")
"""The leg's nodes; each takes the scenario block of its name."""


def _plain(value: Any) -> Any:
    return list(value) if isinstance(value, tuple) else value


def node_parameters(scenario: Scenario, node: str, graph_overrides: dict[str, Any] | None = None) -> dict[str, Any]:
    """The parameters of ``node`` for ``scenario``, with the graph block's ``graph_overrides`` applied.

    Raises:
        ConfigError: unknown node or a bad override value.
    """
    if node not in NODES:
        raise ConfigError(f"unknown node '{node}'; expected one of {', '.join(NODES)}")
    graph = scenario.graph
    if graph_overrides:
        graph = block_from_mapping(GraphParams, {**dataclasses.asdict(graph), **graph_overrides}, "the command line")
    params: dict[str, Any] = {}
    for block in (scenario.block(node), scenario.schedule, graph, scenario.safety):
        params.update({k: _plain(v) for k, v in dataclasses.asdict(block).items()})
    params["use_sim_time"] = False
    return params


def write_params_files(
    scenario: Scenario, out_dir: Path, graph_overrides: dict[str, Any] | None = None
) -> dict[str, Path]:
    """Write ``<node>.yaml`` for every node into ``out_dir``; returns node -> path."""
    out_dir.mkdir(parents=True, exist_ok=True)
    paths = {}
    for node in NODES:
        path = out_dir / f"{node}.yaml"
        body = {"/**": {"ros__parameters": node_parameters(scenario, node, graph_overrides)}}
        header = f"# {node} parameters of scenario '{scenario.name}' ({scenario.source}); written by sapleg params\n"
        path.write_text(header + yaml.safe_dump(body, sort_keys=False, default_flow_style=None), encoding="utf-8")
        paths[node] = path
    return paths
