"""Sweep specs (sap_leg.tools.sweep.run.load_spec): what a spec expands to, and each bad spec refused with one
line naming the file and key before anything runs; a failed run is a row."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

from sap_leg.tools.sweep.run import SpecError, load_spec, run_one

ROOT = Path(__file__).resolve().parents[3]


def _spec(tmp_path: Path, text: str) -> Path:
    path = tmp_path / "spec.yaml"
    path.write_text(text)
    return path


def test_a_grid_times_seeds_and_random_draws(tmp_path: Path) -> None:
    spec = load_spec(
        _spec(
            tmp_path,
            """
scenario: stage12
duration_s: 2
seeds: 3
grid:
  plant.velocity_noise_rad_s: [0.0, 0.05]
  plant.force_noise_n: [0.0, 0.3, 0.6]
random:
  samples: 4
  plant.ground_height_m: {uniform: [-0.49, -0.47]}
  controller.gamma_mass: {log_uniform: [0.5, 8.0]}
""",
        )
    )
    assert len(spec.runs) == 2 * 3 * 4 * 3 and spec.duration_s == 2.0
    assert spec.keys == [
        "plant.velocity_noise_rad_s",
        "plant.force_noise_n",
        "plant.ground_height_m",
        "controller.gamma_mass",
    ]
    assert len({r.run_id for r in spec.runs}) == len(spec.runs)
    heights = {dict(r.values)["plant.ground_height_m"] for r in spec.runs}
    gains = [dict(r.values)["controller.gamma_mass"] for r in spec.runs]
    assert len(heights) == 4 and all(-0.49 <= h <= -0.47 for h in heights) and all(0.5 <= g <= 8.0 for g in gains)
    again = load_spec(spec.path)  # the draws are seeded: a resume expands to the same runs
    assert [r.run_id for r in again.runs] == [r.run_id for r in spec.runs]


def test_seed_lists_and_no_grid(tmp_path: Path) -> None:
    spec = load_spec(_spec(tmp_path, "scenario: stage12\nseeds: [4, 7]\n"))
    assert [r.seed for r in spec.runs] == [4, 7] and all(r.settings == () for r in spec.runs)


@pytest.mark.parametrize(
    ("text", "expected"),
    [
        ("scenario: stage12\nbogus: 1\n", "unknown key 'bogus'"),
        ("duration_s: 2\n", "key 'scenario' is required"),
        ("scenario: nope\n", "scenario: "),
        ("scenario: stage12\nduration_s: 0\n", "duration_s: 0 is not allowed"),
        ("scenario: stage12\nseeds: 0\n", "seeds: 0 is not allowed"),
        ("scenario: stage12\nseeds: [1, -2]\n", "seeds: [1, -2] is not allowed"),
        (
            "scenario: stage12\ngrid: {plant.force_noise_n: 0.3}\n",
            "grid.plant.force_noise_n: expected a non-empty list",
        ),
        ("scenario: stage12\ngrid: {plant.nope: [1]}\n", "unknown key 'plant.nope'"),
        ("scenario: stage12\ngrid: {pilot.x: [1]}\n", "unknown block 'pilot'"),
        (
            "scenario: stage12\ngrid: {plant.force_noise_n: [0.3, -1.0]}\n",
            "key 'force_noise_n': value -1.0 is not allowed",
        ),
        ("scenario: stage12\ngrid: {plant.noise_seed: [1, 2]}\n", "plant.noise_seed: set by seeds"),
        (
            "scenario: stage12\nrandom: {plant.force_noise_n: {uniform: [0, 1]}}\n",
            "random.samples: None is not allowed",
        ),
        (
            "scenario: stage12\nrandom: {samples: 3, plant.force_noise_n: {gauss: [0, 1]}}\n",
            "random.plant.force_noise_n: expected one of",
        ),
        ("scenario: stage12\nrandom: {samples: 3, plant.force_noise_n: {uniform: [1, 0]}}\n", "uniform needs lo < hi"),
        ("scenario: stage12\nrandom: {samples: 3, plant.force_noise_n: {normal: [0, 0]}}\n", "normal needs sigma > 0"),
        (
            "scenario: stage12\nrandom: {samples: 3, plant.force_noise_n: {log_uniform: [0, 1]}}\n",
            "log_uniform needs 0 < lo < hi",
        ),
        ("scenario: stage12\nrandom: {samples: 3}\n", "random: no block.key to draw"),
        (
            "scenario: stage12\ngrid: {plant.force_noise_n: [0.1]}\nrandom: {samples: 2, plant.force_noise_n: "
            "{uniform: [0, 1]}}\n",
            "also in grid",
        ),
        ("[1, 2]\n", "expected a mapping"),
    ],
)
def test_a_bad_spec_names_its_key(tmp_path: Path, text: str, expected: str) -> None:
    path = _spec(tmp_path, text)
    with pytest.raises(SpecError) as err:
        load_spec(path)
    assert expected in str(err.value) and str(path) in str(err.value) and "\n" not in str(err.value)


def test_the_command_exits_2_with_the_line_before_any_worker_starts(tmp_path: Path) -> None:
    path = _spec(tmp_path, "scenario: stage12\ngrid: {plant.force_noise_n: [0.3, -1.0]}\n")
    result = subprocess.run(
        [sys.executable, "-m", "sap_leg.tools.cli", "sweep", str(path), "--out", str(tmp_path / "out")],
        capture_output=True,
        text=True,
        timeout=120,
        check=False,
    )
    assert result.returncode == 2 and len(result.stderr.strip().splitlines()) == 1 and "force_noise_n" in result.stderr
    assert not (tmp_path / "out").exists()


def test_a_failed_run_is_a_row_with_its_error(tmp_path: Path) -> None:
    spec = load_spec(_spec(tmp_path, "scenario: stage12\nseeds: [0]\n"))
    row = run_one("no_such_scenario", 1.0, spec.runs[0])
    assert row["error"].startswith("ConfigError: ") and "no_such_scenario" in row["error"] and row["seed"] == 0
    good = run_one("stage12", 0.5, spec.runs[0])
    assert good["error"] == "" and good["duration_s"] == 0.5 and good["samples"] == 500


def test_a_robot_scenario_sweeps_with_the_body_and_each_leg_as_columns(tmp_path: Path) -> None:
    """A spec on a robot scenario (config/robot/) varies robot.KEY and the legs' keys; each run's row holds
    the body's metrics and each leg's, prefixed, the same as the quadruped's own metrics of that run."""
    from sap_leg.core.config.robot import load_robot_scenario
    from sap_leg.core.quadruped import quadruped_metrics, simulate_quadruped

    spec = load_spec(
        _spec(
            tmp_path,
            "scenario: quadruped_trot\nduration_s: 1.5\ngrid:\n  robot.trunk_mass_kg: [2.5, 3.5]\n"
            "  controller.gamma_mass: [2.0]\n",
        )
    )
    assert len(spec.runs) == 2
    row = run_one(spec.scenario, spec.duration_s, spec.runs[1])
    assert row["error"] == ""
    scenario = load_robot_scenario("quadruped_trot", settings=[*spec.runs[1].settings, "plant.noise_seed=0"])
    assert scenario.robot.trunk_mass_kg == 3.5
    metrics = quadruped_metrics(simulate_quadruped(scenario, 1.5), scenario, duration_s=1.5)
    assert row["body.height_max_abs_error_m"] == metrics["body"]["height_max_abs_error_m"]
    assert row["rh.slip_fraction"] == metrics["legs"]["rh"]["slip_fraction"]


def test_a_robot_sweep_with_a_bad_key_is_refused_naming_it(tmp_path: Path) -> None:
    path = _spec(tmp_path, "scenario: quadruped_trot\ngrid:\n  robot.trunk_mass_kg: [3.0, -1.0]\n")
    with pytest.raises(SpecError, match=r"spec\.yaml: run \{'robot\.trunk_mass_kg': -1\.0\}: .*key 'trunk_mass_kg'"):
        load_spec(path)
