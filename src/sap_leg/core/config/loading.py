"""Loading scenarios: the base block files ``config/<block>.yaml``, a scenario's overrides, and
``block.key=VALUE`` settings, each validated with its file and key named (sap_leg.core.config.schema)."""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any

import yaml

from sap_leg.core.config.blocks import BLOCKS, Fault, Scenario
from sap_leg.core.config.schema import ConfigError, block_from_mapping

__all__ = [
    "MissingSection",
    "checked",
    "config_dir",
    "fault_setting",
    "faults_from",
    "load_scenario",
    "params_entry",
    "read_yaml_mapping",
    "resolve_scenario_path",
    "settings_applied",
    "with_settings",
]


class _UniqueKeyLoader(yaml.SafeLoader):
    pass


def _no_duplicates(loader: yaml.SafeLoader, node: yaml.MappingNode, deep: bool = False) -> dict[Any, Any]:
    seen: set[Any] = set()
    for key_node, _ in node.value:
        key = loader.construct_object(key_node, deep=deep)
        if key in seen:
            raise ConfigError(f"duplicate key '{key}' (line {key_node.start_mark.line + 1})")
        seen.add(key)
    return loader.construct_mapping(node, deep=deep)


_UniqueKeyLoader.add_constructor(yaml.resolver.BaseResolver.DEFAULT_MAPPING_TAG, _no_duplicates)


def read_yaml_mapping(path: Path) -> dict[str, Any]:
    """Read a YAML file that must hold a mapping.

    Raises:
        ConfigError: missing file, unreadable YAML, duplicate key, or not a mapping.
    """
    if not path.is_file():
        raise ConfigError(f"{path}: file not found")
    try:
        with path.open(encoding="utf-8") as stream:
            data = yaml.load(stream, Loader=_UniqueKeyLoader)
    except ConfigError as exc:
        raise ConfigError(f"{path}: {exc}") from None
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        at = f" at line {mark.line + 1}" if mark is not None else ""
        raise ConfigError(f"{path}: not valid YAML{at}: {getattr(exc, 'problem', exc)}") from None
    if data is None:
        data = {}
    if not isinstance(data, dict):
        raise ConfigError(f"{path}: expected a mapping of keys to values, got {type(data).__name__}")
    return data


def config_dir() -> Path:
    """The ``config/`` directory (package data; ``SAPLEG_CONFIG_DIR`` overrides it)."""
    from sap_leg.resources import config_dir as package_config_dir

    return package_config_dir()


def resolve_scenario_path(name_or_path: str, base: Path | None = None) -> Path:
    """A scenario name (a file in ``config/scenarios/``) or a path to a scenario file."""
    base = base or config_dir()
    candidate = Path(name_or_path)
    if candidate.suffix in (".yaml", ".yml") or candidate.parent != Path("."):
        return candidate
    return base / "scenarios" / f"{name_or_path}.yaml"


def load_scenario(name_or_path: str, *, base: Path | None = None) -> Scenario:
    """Load the base block files and apply the scenario's overrides.

    Raises:
        ConfigError: any bad file, key or value, naming the file and key.
    """
    base = base or config_dir()
    path = resolve_scenario_path(name_or_path, base)
    if not path.is_file():
        known = sorted(p.stem for p in (base / "scenarios").glob("*.yaml"))
        raise ConfigError(f"{path}: scenario file not found; known scenarios: {', '.join(known)}")
    overrides = read_yaml_mapping(path)
    for key in overrides:
        if key not in Scenario.SCENARIO_KEYS:
            raise ConfigError(f"{path}: unknown key '{key}'; allowed keys: {', '.join(Scenario.SCENARIO_KEYS)}")
    description = overrides.get("description", "")
    if not isinstance(description, str):
        raise ConfigError(f"{path}: key 'description': value {description!r} is not allowed; expected text")
    blocks = {
        block: block_with_section(cls, base / f"{block}.yaml", overrides.get(block), path, block)
        for block, cls in BLOCKS.items()
    }
    faults = faults_from(overrides.get("faults", []), str(path))
    return checked(
        Scenario(name=path.stem, description=description, source=str(path), faults=faults, **blocks), str(path)
    )


def block_with_section(cls: type[Any], block_file: Path, section: Any, path: Path, name: str) -> Any:
    """Block ``cls`` from its base file ``block_file`` with a scenario file's (``path``) section ``name`` of
    overrides (None: none); an override is reported against the scenario file, a base value against its own.

    Raises:
        ConfigError: a section that is not a mapping, an unknown key, a value the block refuses.
    """
    values = read_yaml_mapping(block_file)
    section = section or {}
    if not isinstance(section, dict):
        raise ConfigError(f"{path}: key '{name}': expected a mapping of {name} keys to values, got {section!r}")
    fields = {f.name for f in dataclasses.fields(cls)}
    for key in section:
        if key not in fields:
            raise ConfigError(f"{path}: unknown key '{name}.{key}'; allowed keys: {', '.join(sorted(fields))}")
    if not section:
        return block_from_mapping(cls, values, str(block_file))
    block_from_mapping(cls, values, str(block_file))
    return block_from_mapping(cls, {**values, **section}, f"{path} ({name})")


def faults_from(entries: Any, where: str, cls: type[Any] = Fault) -> tuple[Any, ...]:
    """The ``faults`` list of a scenario: each a mapping of ``cls``'s keys (:class:`Fault`'s, or a robot's
    sap_leg.core.config.robot.RobotFault; ``kind`` defaults to freeze).

    Raises:
        ConfigError: not a list of mappings, or an entry with an unknown, missing or bad key.
    """
    if entries is None:
        return ()
    keys = "{" + ", ".join(f.name for f in dataclasses.fields(cls) if f.name != "kind") + "[, kind]}"
    if not isinstance(entries, list):
        raise ConfigError(f"{where}: key 'faults': expected a list of {keys} mappings, got {entries!r}")
    faults = []
    for i, entry in enumerate(entries):
        if not isinstance(entry, dict):
            raise ConfigError(f"{where}: key 'faults[{i}]': expected a mapping {keys}, got {entry!r}")
        faults.append(block_from_mapping(cls, {"kind": "freeze", **entry}, f"{where} (faults[{i}])"))
    return tuple(faults)


def checked(scenario: Scenario, where: str) -> Scenario:
    """``scenario`` once its checks across blocks pass.

    Raises:
        ConfigError: naming the block's key, its value and what is allowed.
    """
    problem = scenario.check()
    if problem is not None:
        key, value, allowed = problem
        raise ConfigError(f"{where}: key '{key}': value {value!r} is not allowed; expected {allowed}")
    return scenario


def with_settings(scenario: Scenario, settings: list[str], where: str = "--set") -> Scenario:
    """``scenario`` with ``block.key=VALUE`` settings applied (VALUE read as YAML), each validated as a
    scenario file's override is.

    Raises:
        ConfigError: a malformed setting, an unknown block or key, or a value the block refuses.
    """
    faults: list[dict[str, Any]] = [dataclasses.asdict(f) for f in scenario.faults]
    others = []
    for item in settings:
        key, sep, text = item.partition("=")
        block, dot, name = key.partition(".")
        if sep and block == "faults":
            faults = fault_setting(faults, item, name if dot else None, text, where)
        else:
            others.append(item)
    changed: dict[str, Any] = settings_applied(BLOCKS, scenario.block, others, where)
    changed["faults"] = faults_from(faults, f"{where} faults")
    return checked(dataclasses.replace(scenario, **changed), where)


def settings_applied(
    blocks: Mapping[str, type[Any]],
    current: Callable[[str], Any],
    settings: list[str],
    where: str = "--set",
    example: str = "controller.gamma_mass=4.0",
) -> dict[str, Any]:
    """The blocks that ``block.key=VALUE`` settings change (VALUE read as YAML; text where it is no YAML), by
    name: each block of ``blocks`` (name -> class) from ``current(name)`` with its settings, validated as a
    file's values are. The one parser of settings, for the leg's blocks and the robot's.

    Raises:
        ConfigError: a malformed setting, an unknown block or key, or a value the block refuses.
    """
    values: dict[str, dict[str, Any]] = {}
    for item in settings:
        key, sep, text = item.partition("=")
        block, dot, name = key.partition(".")
        if not sep or not dot or not block or not name:
            raise ConfigError(f"{where} {item!r}: expected block.key=VALUE, e.g. {example}")
        if block not in blocks:
            raise ConfigError(f"{where} {item!r}: unknown block '{block}'; expected one of {', '.join(blocks)}")
        fields = {f.name for f in dataclasses.fields(blocks[block])}
        if name not in fields:
            raise ConfigError(
                f"{where} {item!r}: unknown key '{block}.{name}'; allowed keys: {', '.join(sorted(fields))}"
            )
        try:
            value = yaml.safe_load(text)
        except yaml.YAMLError:
            value = text
        values.setdefault(block, dataclasses.asdict(current(block)))[name] = value
    return {block: block_from_mapping(blocks[block], v, f"{where} ({block})") for block, v in values.items()}


def fault_setting(
    faults: list[dict[str, Any]],
    item: str,
    path: str | None,
    text: str,
    where: str,
    example: str = "{block: ..., from_s: ..., for_s: ...}",
) -> list[dict[str, Any]]:
    """``faults=[...]`` replaces the list; ``faults.N.key=VALUE`` sets one key of entry N (validated later).
    ``example``: an entry as the error shows it."""
    try:
        value = yaml.safe_load(text)
    except yaml.YAMLError:
        value = text
    if path is None:
        if not isinstance(value, list):
            raise ConfigError(f"{where} {item!r}: expected faults=[{example}, ...]")
        return [dict(entry) if isinstance(entry, dict) else entry for entry in value]
    index, dot, name = path.partition(".")
    if not index.isdigit() or not dot or not name:
        raise ConfigError(f"{where} {item!r}: expected faults.N.key=VALUE, e.g. faults.0.for_s=2.0")
    if int(index) >= len(faults):
        raise ConfigError(
            f"{where} {item!r}: the scenario has {len(faults)} faults; faults.{index} does not exist "
            "(give the list with faults=[...])"
        )
    out = [dict(entry) for entry in faults]
    out[int(index)][name] = value
    return out


class MissingSection(ConfigError):
    """A params file without a section for the node asked for (one line, naming the sections it has)."""


def params_entry(path: Path, node_name: str) -> tuple[str, dict[str, Any]]:
    """(section name, its ``ros__parameters``) of ``node_name`` (its full name, else ``/**``) in a ROS 2
    params file.

    Raises:
        MissingSection: the file has no section for the node.
        ConfigError: a missing or unreadable file, or one that is not a mapping (one line).
    """
    data = read_yaml_mapping(path)
    for key in (node_name, node_name.lstrip("/"), "/**"):
        entry = data.get(key)
        if isinstance(entry, dict) and isinstance(entry.get("ros__parameters"), dict):
            return key, dict(entry["ros__parameters"])
    raise MissingSection(
        f"{path}: no 'ros__parameters' for {node_name} (sections: {', '.join(map(str, data)) or 'none'})"
    )
