"""Every bad-scenario path: one clear line naming the file, the key, the value and what is allowed."""

from __future__ import annotations

import shutil
from pathlib import Path

import pytest

from sap_leg.core.config import ConfigError, config_dir, load_scenario


@pytest.fixture
def config_copy(tmp_path: Path) -> Path:
    """A private copy of config/ to break."""
    target = tmp_path / "config"
    shutil.copytree(config_dir(), target)
    return target


def write_scenario(config: Path, text: str) -> Path:
    path = config / "scenarios" / "broken.yaml"
    path.write_text(text, encoding="utf-8")
    return path


def test_every_shipped_scenario_loads() -> None:
    for name in ("exact", "fixed", "stage1", "stage12"):
        scenario = load_scenario(name)
        assert scenario.name == name and scenario.description


def test_scenario_overrides_reach_their_block() -> None:
    s = load_scenario("fixed")
    assert s.controller.theta_hat_0 == (0.0108, 1.44, 0.0072, 0.96)
    assert s.controller.stage1_enabled is False
    assert load_scenario("stage12").coordinator.stage2_enabled is True


def test_missing_scenario_file_lists_the_known_ones(config_copy: Path) -> None:
    with pytest.raises(
        ConfigError, match=r"nope.yaml: scenario file not found; known scenarios: exact, fixed, stage1, stage12"
    ):
        load_scenario("nope", base=config_copy)


def test_unknown_top_level_key(config_copy: Path) -> None:
    path = write_scenario(config_copy, "controler: {}\n")
    with pytest.raises(ConfigError, match=rf"{path}: unknown key 'controler'; allowed keys: description, plant"):
        load_scenario(str(path), base=config_copy)


def test_unknown_key_in_a_block(config_copy: Path) -> None:
    path = write_scenario(config_copy, "controller:\n  gamma_masss: 2.0\n")
    with pytest.raises(ConfigError, match=r"unknown key 'controller.gamma_masss'"):
        load_scenario(str(path), base=config_copy)


def test_wrong_type(config_copy: Path) -> None:
    path = write_scenario(config_copy, "controller:\n  stage1_enabled: 'yes please'\n")
    with pytest.raises(
        ConfigError,
        match=r"broken.yaml \(controller\): key 'stage1_enabled': value 'yes please' is not allowed; expected "
        r"true or false",
    ):
        load_scenario(str(path), base=config_copy)


def test_number_written_as_text_gets_a_hint(config_copy: Path) -> None:
    path = write_scenario(config_copy, "plant:\n  ground_stiffness_n_per_m: 2e5\n")
    with pytest.raises(
        ConfigError,
        match=r"value '2e5' is not allowed; expected a number in \(0, 1e\+08\] \(N/m\) \(YAML reads an exponent "
        r"without a dot and a sign as text: write e.g. 2.0e\+5 or 200000.0\)",
    ):
        load_scenario(str(path), base=config_copy)


def test_value_out_of_range(config_copy: Path) -> None:
    path = write_scenario(config_copy, "plant:\n  sensor_stiffness_n_per_m: -4.0e+4\n")
    with pytest.raises(
        ConfigError,
        match=r"key 'sensor_stiffness_n_per_m': value -40000.0 is not allowed; expected a number in \(0, "
        r"1e\+08\] \(N/m\)",
    ):
        load_scenario(str(path), base=config_copy)


def test_current_limit_must_be_positive(config_copy: Path) -> None:
    path = write_scenario(config_copy, "valve_loop:\n  current_limit_a: 0.0\n")
    with pytest.raises(
        ConfigError, match=r"key 'current_limit_a': value 0.0 is not allowed; expected a number in \(0, 1\] \(A\)"
    ):
        load_scenario(str(path), base=config_copy)


def test_zero_period_is_refused(config_copy: Path) -> None:
    path = write_scenario(config_copy, "schedule:\n  tick_s: 0.0\n")
    with pytest.raises(ConfigError, match=r"key 'tick_s': value 0.0 is not allowed"):
        load_scenario(str(path), base=config_copy)


def test_list_of_the_wrong_length(config_copy: Path) -> None:
    path = write_scenario(config_copy, "controller:\n  theta_hat_0: [0.0, 0.5, 0.0]\n")
    with pytest.raises(
        ConfigError, match=r"key 'theta_hat_0': value \[0.0, 0.5, 0.0\] is not allowed; expected a list of 4 numbers"
    ):
        load_scenario(str(path), base=config_copy)


def test_nan_is_refused(config_copy: Path) -> None:
    path = write_scenario(config_copy, "plant:\n  friction_coefficient: .nan\n")
    with pytest.raises(ConfigError, match=r"key 'friction_coefficient': value nan is not allowed"):
        load_scenario(str(path), base=config_copy)


def test_choice_outside_the_allowed_set(config_copy: Path) -> None:
    path = write_scenario(config_copy, "controller:\n  s_integration: simpson\n")
    with pytest.raises(
        ConfigError, match=r"key 's_integration': value 'simpson' is not allowed; expected one of 'euler', 'trapezoid'"
    ):
        load_scenario(str(path), base=config_copy)


def test_invalid_yaml_names_the_line(config_copy: Path) -> None:
    path = write_scenario(config_copy, "controller:\n  gamma_mass: [1.0\n")
    with pytest.raises(ConfigError, match=r"broken.yaml: not valid YAML at line \d"):
        load_scenario(str(path), base=config_copy)


def test_duplicate_key(config_copy: Path) -> None:
    path = write_scenario(config_copy, "controller:\n  gamma_mass: 1.0\n  gamma_mass: 2.0\n")
    with pytest.raises(ConfigError, match=r"duplicate key 'gamma_mass' \(line 3\)"):
        load_scenario(str(path), base=config_copy)


def test_scenario_that_is_not_a_mapping(config_copy: Path) -> None:
    path = write_scenario(config_copy, "- exact\n")
    with pytest.raises(ConfigError, match=r"expected a mapping of keys to values, got list"):
        load_scenario(str(path), base=config_copy)


def test_block_section_that_is_not_a_mapping(config_copy: Path) -> None:
    path = write_scenario(config_copy, "plant: 3\n")
    with pytest.raises(ConfigError, match=r"key 'plant': expected a mapping of plant keys to values, got 3"):
        load_scenario(str(path), base=config_copy)


def test_missing_key_in_a_base_file(config_copy: Path) -> None:
    base = config_copy / "plant.yaml"
    base.write_text(
        "\n".join(line for line in base.read_text().splitlines() if not line.startswith("pad_mass_kg")),
        encoding="utf-8",
    )
    with pytest.raises(ConfigError, match=rf"{base}: missing key 'pad_mass_kg'"):
        load_scenario("exact", base=config_copy)


def test_missing_base_file(config_copy: Path) -> None:
    (config_copy / "valve_loop.yaml").unlink()
    with pytest.raises(ConfigError, match=r"valve_loop.yaml: file not found"):
        load_scenario("exact", base=config_copy)


def test_bad_value_in_a_base_file_is_reported_against_that_file(config_copy: Path) -> None:
    base = config_copy / "coordinator.yaml"
    base.write_text(base.read_text().replace("swing_s: 1.0", "swing_s: -1.0"), encoding="utf-8")
    with pytest.raises(ConfigError, match=rf"{base}: key 'swing_s': value -1.0"):
        load_scenario("stage12", base=config_copy)


def test_a_joint_range_that_is_empty_is_refused(config_copy: Path) -> None:
    path = write_scenario(config_copy, "safety:\n  joint_position_max_rad: [-3.2, 3.14159]\n")
    with pytest.raises(
        ConfigError,
        match=r"key 'joint_position_max_rad': value \[-3.2, 3.14159\] is not allowed; expected each entry above",
    ):
        load_scenario(str(path), base=config_copy)


def test_a_zero_watchdog_timeout_is_refused(config_copy: Path) -> None:
    path = write_scenario(config_copy, "safety:\n  torque_command_timeout_s: 0.0\n")
    with pytest.raises(
        ConfigError,
        match=r"key 'torque_command_timeout_s': value 0.0 is not allowed; expected a number in \(0, 10\] \(s\)",
    ):
        load_scenario(str(path), base=config_copy)


def test_a_ground_stiffness_step_to_zero_is_refused(config_copy: Path) -> None:
    path = write_scenario(config_copy, "plant:\n  ground_stiffness_after_step_n_per_m: 0.0\n")
    with pytest.raises(ConfigError, match=r"key 'ground_stiffness_after_step_n_per_m': value 0.0 is not allowed"):
        load_scenario(str(path), base=config_copy)


def test_field_kinds_come_from_the_type_hints_not_the_annotations_text() -> None:
    import dataclasses as dc

    from sap_leg.core.config import ControllerParams, GraphParams, field_kinds

    kinds = field_kinds(ControllerParams)
    assert kinds["gamma_mass"] == "float" and kinds["stage1_enabled"] == "bool" and kinds["theta_hat_0"] == "tuple"
    assert field_kinds(GraphParams)["mode"] == "str" and field_kinds(GraphParams)["qos_depth"] == "int"

    @dc.dataclass(frozen=True)
    class Odd:
        when: complex

    with pytest.raises(TypeError, match=r"Odd.when: a parameter must be bool, int, float, str or a tuple of floats"):
        field_kinds(Odd)
