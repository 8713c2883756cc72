"""Typed parameter sets of every block, loaded from the YAML files under ``config/``, validated.

Each block (plant, controller, coordinator, valve_loop, schedule) is a frozen dataclass whose fields
carry their unit, allowed range and a one-line meaning in ``metadata``; the same metadata feeds the ROS
parameter descriptors of the nodes. The base values of a block live in ``config/<block>.yaml`` (every key,
with its unit and the reason for its value); a scenario file in ``config/scenarios/`` overrides some of
them. Any bad input raises :class:`ConfigError` with one line naming the file, the key, the value and
what is allowed. The package: ``schema`` (field metadata, kinds from the type hints, validation),
``blocks`` (the dataclasses), ``loading`` (YAML files, scenarios, settings).
"""

from __future__ import annotations

from sap_leg.core.config.blocks import (
    BLOCKS,
    FAULT_BLOCKS,
    ControllerParams,
    Fault,
    CoordinatorParams,
    GraphParams,
    PlantParams,
    RealtimeParams,
    SafetyParams,
    Scenario,
    ScheduleParams,
    ValveLoopParams,
)
from sap_leg.core.config.loading import (
    MissingSection,
    config_dir,
    load_scenario,
    params_entry,
    read_yaml_mapping,
    resolve_scenario_path,
    with_settings,
)
from sap_leg.core.config.schema import (
    ConfigError,
    block_from_mapping,
    describe_allowed,
    field_kinds,
    kind_word,
    live_fields,
)

__all__ = [
    "BLOCKS",
    "FAULT_BLOCKS",
    "ConfigError",
    "MissingSection",
    "ControllerParams",
    "CoordinatorParams",
    "Fault",
    "GraphParams",
    "PlantParams",
    "RealtimeParams",
    "SafetyParams",
    "Scenario",
    "ScheduleParams",
    "ValveLoopParams",
    "block_from_mapping",
    "config_dir",
    "describe_allowed",
    "field_kinds",
    "kind_word",
    "live_fields",
    "load_scenario",
    "params_entry",
    "read_yaml_mapping",
    "resolve_scenario_path",
    "with_settings",
]
