"""The documentation's generated pages against the code they come from: every key `sapleg simulate --set`
accepts is in the configuration reference with the bounds its validation refuses a value by, and every
topic of the wiring table is in the wiring page."""

from __future__ import annotations

import dataclasses
import re
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import pytest

from sap_leg.core.config import BLOCKS, ConfigError, Fault, field_kinds, load_scenario, with_settings
from sap_leg.core.config.robot import RobotFault, RobotParams, load_robot_scenario
from sap_leg.core.config.schema import block_from_mapping, spec
from sap_leg.core.wiring import DIAGNOSTICS, LEG_GRAPH
from sap_leg.tools import docs

ROOT = Path(__file__).resolve().parents[3]


def _rows() -> dict[tuple[str, str], list[str]]:
    """(section, key) -> the row's cells, read from the generated Markdown."""
    rows: dict[tuple[str, str], list[str]] = {}
    section = None
    for line in docs.config_reference().splitlines():
        heading = re.fullmatch(r"### `(.+)`", line)
        if heading:
            section = heading.group(1)
        elif line.startswith("| `") and section is not None:
            cells = [c.strip() for c in re.split(r"(?<!\\)\|", line)[1:-1]]
            rows[(section, cells[0].strip("`"))] = [c.replace("\\|", "|") for c in cells]
    return rows


def _bad(f: dataclasses.Field[Any], kind: str) -> Any:
    """A value the field's spec refuses."""
    meta = f.metadata
    if meta["choices"] is not None:
        return "no-such-choice"
    if kind == "bool":
        return "maybe"
    if kind == "tuple":
        return [1.0] * (meta["length"] + 1)
    if meta["high"] is not None:
        return meta["high"] * 10.0 + 1.0 if kind == "float" else int(meta["high"]) * 10 + 1
    if meta["low"] is not None:
        return meta["low"] - 1.0 if kind == "float" else int(meta["low"]) - 1
    return "not a number"


_LEG_KEYS = [(block, f) for block, cls in BLOCKS.items() for f in dataclasses.fields(cls)]


def test_every_block_of_set_is_a_section_and_every_key_a_row() -> None:
    rows = _rows()
    accepted = {(block, f.name) for block, f in _LEG_KEYS} | {
        ("robot", f.name) for f in dataclasses.fields(RobotParams)
    }
    listed = {(s, k) for s, k in rows if not s.startswith("faults") and s != "conform"}
    assert listed == accepted
    assert {k for s, k in rows if s == "faults[i]"} == {f.name for f in dataclasses.fields(Fault)}
    assert {k for s, k in rows if s == "faults[i] (robot)"} == {f.name for f in dataclasses.fields(RobotFault)}


def test_sapleg_conforms_tolerances_are_a_section_with_the_files_values() -> None:
    """config/conform.yaml is a tool's file, not a scenario's: listed in a section of its own, each key with
    the value the tool reads and the bounds its loading refuses beyond (test_conformance.py)."""
    from sap_leg.core.conformance import ConformTolerances
    from sap_leg.tools.conform import load_tolerances

    rows = _rows()
    keys = {f.name for f in dataclasses.fields(ConformTolerances)}
    assert {k for s, k in rows if s == "conform"} == keys
    tol = load_tolerances()
    for key in keys:
        assert float(rows[("conform", key)][2]) == pytest.approx(getattr(tol, key), rel=1e-5)


@pytest.mark.parametrize("block,f", _LEG_KEYS, ids=[f"{b}.{f.name}" for b, f in _LEG_KEYS])
def test_a_leg_key_refused_by_set_with_the_bounds_the_page_gives(block: str, f: dataclasses.Field[Any]) -> None:
    allowed = _rows()[(block, f.name)][3]
    bad = _bad(f, field_kinds(BLOCKS[block])[f.name])
    with pytest.raises(ConfigError) as err:
        with_settings(load_scenario("stage12"), [f"{block}.{f.name}={bad!r}"])
    assert f"expected {allowed}" in str(err.value)


@pytest.mark.parametrize("f", dataclasses.fields(RobotParams), ids=lambda f: f.name)
def test_a_robot_key_refused_by_set_with_the_bounds_the_page_gives(f: dataclasses.Field[Any]) -> None:
    allowed = _rows()[("robot", f.name)][3]
    bad = _bad(f, field_kinds(RobotParams)[f.name])
    with pytest.raises(ConfigError) as err:
        load_robot_scenario("quadruped_trot", settings=[f"robot.{f.name}={bad!r}"])
    assert f"expected {allowed}" in str(err.value)


@pytest.mark.parametrize("cls,section", [(Fault, "faults[i]"), (RobotFault, "faults[i] (robot)")])
def test_a_fault_key_refused_with_the_bounds_the_page_gives(cls: type[Any], section: str) -> None:
    good = {"leg": "lf", "block": "valve_loop", "from_s": 1.0, "for_s": 0.5, "kind": "freeze"}
    good = {k: v for k, v in good.items() if k in {f.name for f in dataclasses.fields(cls)}}
    block_from_mapping(cls, good, "test")
    for f in dataclasses.fields(cls):
        with pytest.raises(ConfigError) as err:
            block_from_mapping(cls, {**good, f.name: _bad(f, field_kinds(cls)[f.name])}, "test")
        assert f"expected {_rows()[(section, f.name)][3]}" in str(err.value), f.name


def test_base_values_are_the_files() -> None:
    rows, stage12 = _rows(), load_scenario("stage12")
    assert rows[("controller", "gamma_mass")][2] == "2"
    assert rows[("controller", "target_stiffness_n_per_m")][2] == "[225, 225]"
    assert rows[("plant", "ground_height_m")][2] == f"{stage12.plant.ground_height_m:g}"
    assert rows[("faults[i]", "from_s")][2] == "(required)"
    assert rows[("controller", "gamma_mass")][4] == "yes"
    assert rows[("controller", "theta_hat_0")][4] == ""


def test_a_key_without_a_meaning_fails_the_page(monkeypatch: pytest.MonkeyPatch) -> None:
    @dataclass(frozen=True)
    class Undocumented:
        gain: float = spec(unit="1/s", doc="", low=0.0)

    monkeypatch.setattr(docs, "_blocks", lambda: [("extra", Undocumented, None, "a block")])
    with pytest.raises(ValueError, match="extra.gain has no meaning"):
        docs.config_reference()


def test_the_wiring_page_lists_every_topic_of_the_table() -> None:
    page = docs.wiring_reference()
    for t in (*LEG_GRAPH.topics, DIAGNOSTICS):
        name = t.name if t.name.startswith("/") else f"/sap/leg/{t.name}"
        (row,) = [line for line in page.splitlines() if line.startswith(f"| `{name}` |")]
        assert f"`{t.type_name}`" in row and f"| {t.publisher} |" in row


def test_the_pages_ask_for_the_generated_parts() -> None:
    assert "<!-- generated: config -->" in (ROOT / "docs/reference/configuration.md").read_text()
    assert "<!-- generated: wiring -->" in (ROOT / "docs/reference/wiring.md").read_text()
