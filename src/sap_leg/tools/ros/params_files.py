"""ROS 2 params files for the nodes, written from a validated scenario (one file per node).

Each file is ``/**: ros__parameters: {...}`` so it applies whatever the namespace; it holds the node's
own block, the schedule, graph, safety and realtime blocks, and ``use_sim_time`` (false: every node computes from the
stamps of its inputs, which carry graph time, and stamps its /diagnostics with the graph time of the tick
it handled last; /clock, published by the plant in lockstep, is for the tools).
"""

from __future__ import annotations

import dataclasses
from pathlib import Path
from typing import Any

import yaml

from sap_leg.core.config import BLOCKS, ConfigError, MissingSection, Scenario, block_from_mapping, params_entry

__all__ = ["NODES", "RCLPY_PARAMETERS", "node_parameters", "write_params_files"]

NODES = ("plant", "controller", "coordinator", "valve_loop")
"""The leg's nodes; each takes the scenario block of its name."""


RCLPY_PARAMETERS = ("use_sim_time", "start_type_description_service")
"""Parameters rclpy declares on every node: a dump holds them, a run keeps its own, and a set of them (a dump
loaded back) is no gain change."""


def _has_section(path: Path, node_name: str) -> bool:
    try:
        params_entry(path, node_name)
    except MissingSection:
        return False
    return True


def _plain(value: Any) -> Any:
    return list(value) if isinstance(value, tuple) else value


def node_parameters(
    scenario: Scenario,
    node: str,
    graph_overrides: dict[str, Any] | None = None,
    files: tuple[Path, ...] | list[Path] = (),
    namespace: str = "/sap/leg",
) -> dict[str, Any]:
    """The parameters of ``node`` for ``scenario``; then the values of ``files`` (ROS 2 params files, as
    ``sapleg param dump`` writes them: their section for ``namespace/node`` or ``/**``), in order; then the
    graph block's ``graph_overrides`` (the run's mode, duration, recorders: the command line's). Every
    value is validated as a scenario's is.

    Raises:
        ConfigError: unknown node, a file that cannot be read, an unknown key or a bad value (one line).
    """
    if node not in NODES:
        raise ConfigError(f"unknown node '{node}'; expected one of {', '.join(NODES)}")
    blocks = [scenario.block(node), scenario.schedule, scenario.graph, scenario.safety, scenario.realtime]
    values = [dataclasses.asdict(b) for b in blocks]
    wheres = ["the scenario"] * len(blocks)
    full = f"{namespace.rstrip('/')}/{node}"
    for path in files:
        if not _has_section(Path(path), full):
            continue  # a file of other nodes
        section_name, section = params_entry(Path(path), full)
        for key, value in section.items():
            if key in RCLPY_PARAMETERS:
                continue  # rclpy's own (use_sim_time: false, see the module's docstring)
            owner = next((i for i, v in enumerate(values) if key in v), None)
            if owner is None and section_name == "/**" and any(key in f.__dataclass_fields__ for f in BLOCKS.values()):
                continue  # a /** section holds every node's keys: another node takes this one
            if owner is None:
                raise ConfigError(f"{path}: unknown parameter '{key}' for {full}")
            values[owner][key] = value
            wheres[owner] = f"{path} ({full})"
    if graph_overrides:
        block_from_mapping(type(blocks[2]), values[2], wheres[2])  # a bad value of a file is the file's
        values[2].update(graph_overrides)
        wheres[2] = "the command line"
    params: dict[str, Any] = {}
    for block, mapping, where in zip(blocks, values, wheres):
        checked_block = block_from_mapping(type(block), mapping, where)
        params.update({k: _plain(v) for k, v in dataclasses.asdict(checked_block).items()})
    params["use_sim_time"] = False
    return params


def write_params_files(
    scenario: Scenario,
    out_dir: Path,
    graph_overrides: dict[str, Any] | None = None,
    files: tuple[Path, ...] | list[Path] = (),
    namespace: str = "/sap/leg",
) -> dict[str, Path]:
    """Write ``<node>.yaml`` for every node into ``out_dir`` (values: :func:`node_parameters`); returns
    node -> path."""
    for path in files:  # a file meant for another graph (or namespace) is a mistake, not nothing
        if not any(_has_section(Path(path), f"{namespace.rstrip('/')}/{node}") for node in NODES):
            raise ConfigError(f"{path}: no 'ros__parameters' for any node of {namespace} ({', '.join(NODES)}) or /**")
    out_dir.mkdir(parents=True, exist_ok=True)
    paths = {}
    for node in NODES:
        path = out_dir / f"{node}.yaml"
        body = {"/**": {"ros__parameters": node_parameters(scenario, node, graph_overrides, files, namespace)}}
        header = f"# {node} parameters of scenario '{scenario.name}' ({scenario.source}); written by sapleg params\n"
        path.write_text(header + yaml.safe_dump(body, sort_keys=False, default_flow_style=None), encoding="utf-8")
        paths[node] = path
    return paths


ROBOT_NODES = {
    "plant": ("plant", {"body": "robot", "coordinator": "coordinator"}),
    "coordinator": ("coordinator", {"body": "robot", "plant": "plant"}),
    "controller": ("controller", {}),
    "valve_loop": ("valve_loop", {}),
}
"""The quadruped's params files: node -> (its own leg block, the blocks it holds under a prefix). The plant
places the feet where the gait starts them (the coordinator block); the gait coordinator carries the
robot's weight (the plant block's masses). One controller and one valve loop file serve the four legs
(``/**``: the same leg in each namespace)."""


def robot_node_parameters(robot: Any, node: str, graph_overrides: dict[str, Any] | None = None) -> dict[str, Any]:
    """The parameters of the quadruped's ``node`` (a kind: ``plant``, ``coordinator``, ``controller``,
    ``valve_loop``) for the robot scenario ``robot`` (sap_leg.core.config.robot.RobotScenario); the
    prefixed blocks as nested mappings (``body: {trunk_mass_kg: ...}``, rclpy's ``body.trunk_mass_kg``: the
    robot block, the trunk's and the body level's values).

    Raises:
        ConfigError: unknown node, or a bad graph override (one line).
    """
    if node not in ROBOT_NODES:
        raise ConfigError(f"unknown node '{node}'; expected one of {', '.join(ROBOT_NODES)}")
    overrides = {"robot": "quadruped", **(graph_overrides or {})}
    params = node_parameters(robot.leg, node, overrides)
    _, prefixed = ROBOT_NODES[node]
    for prefix, block in prefixed.items():
        source = robot.robot if block == "robot" else robot.leg.block(block)
        params[prefix] = {k: _plain(v) for k, v in dataclasses.asdict(source).items()}
    return params


def write_robot_params_files(
    robot: Any, out_dir: Path, graph_overrides: dict[str, Any] | None = None
) -> dict[str, Path]:
    """Write ``<node>.yaml`` for each kind of the quadruped's nodes into ``out_dir``; node -> path."""
    out_dir.mkdir(parents=True, exist_ok=True)
    paths = {}
    for node in ROBOT_NODES:
        path = out_dir / f"{node}.yaml"
        body = {"/**": {"ros__parameters": robot_node_parameters(robot, node, graph_overrides)}}
        header = f"# {node} parameters of robot scenario '{robot.name}' ({robot.source}); written by sapleg params\n"
        path.write_text(header + yaml.safe_dump(body, sort_keys=False, default_flow_style=None), encoding="utf-8")
        paths[node] = path
    return paths
