"""``sapleg simulate`` end to end: outputs written, and bad input exits 2 with one line."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

METRIC_KEYS = {
    "scenario",
    "duration_s",
    "wall_s",
    "pos_rms_free_m",
    "force_err_contact_N",
    "force_err_last_N",
    "slip_fraction",
    "no_contact_fraction",
    "swing_contact_fraction",
    "current_saturation_fraction",
    "theta_hat_final",
    "theta_true",
    "ground_hat_final",
    "ground_true",
}


def sapleg(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-m", "sap_leg.tools.cli", *args], capture_output=True, text=True, timeout=300, check=False
    )


def test_simulate_writes_metrics_trace_and_figures(tmp_path: Path) -> None:
    result = sapleg("simulate", "--scenario", "stage12", "--duration", "3.5", "--out", str(tmp_path))
    assert result.returncode == 0, result.stderr
    metrics = json.loads((tmp_path / "metrics.json").read_text())
    assert METRIC_KEYS <= set(metrics)
    assert metrics["duration_s"] == 3.5 and metrics["scenario"] == "stage12"
    assert set(metrics["ground_true"]) == {"K_e", "K_e_eff", "y_e"} and set(metrics["ground_hat_final"]) == {
        "K_e",
        "y_e",
    }
    trace = np.load(tmp_path / "trace.npz")
    assert trace["t"].shape == (3500,) and trace["q"].shape == (3500, 2)
    for name in ("position", "force", "slip", "actuators", "robot_parameters", "ground_parameters", "path"):
        assert (tmp_path / f"{name}.png").stat().st_size > 10_000


def test_bad_scenario_file_exits_2_with_one_line(tmp_path: Path) -> None:
    bad = tmp_path / "bad.yaml"
    bad.write_text("plant:\n  pad_mass_kg: -1.0\n")
    result = sapleg("simulate", "--scenario", str(bad), "--out", str(tmp_path / "out"))
    assert result.returncode == 2
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1
    assert str(bad) in lines[0] and "pad_mass_kg" in lines[0] and "-1.0" in lines[0] and "in (0, 10] (kg)" in lines[0]
    assert not (tmp_path / "out").exists()


def test_an_invalid_fault_entry_exits_2_naming_it(tmp_path: Path) -> None:
    bad = tmp_path / "bad_fault.yaml"
    bad.write_text("faults:\n  - {block: valve_loop, from_s: 5.0, for_s: 0.0}\n")
    result = sapleg("simulate", "--scenario", str(bad), "--out", str(tmp_path / "out"))
    assert result.returncode == 2
    (line,) = result.stderr.strip().splitlines()
    assert f"{bad} (faults[0]): key 'for_s': value 0.0 is not allowed" in line and "(s)" in line
    assert not (tmp_path / "out").exists()


def test_a_fault_scenario_writes_its_fault_windows_and_the_metrics_after_recovery(tmp_path: Path) -> None:
    scenario = tmp_path / "stall.yaml"
    scenario.write_text(
        "description: stage12 with its valve loop stalled 1 s\ncontroller: {theta_hat_0: [0.0, 0.5, 0.0, 0.5]}\n"
        "coordinator: {stage2_enabled: true}\nfaults: [{block: valve_loop, from_s: 4.3, for_s: 1.0}]\n"
    )
    result = sapleg("simulate", "--scenario", str(scenario), "--duration", "12", "--out", str(tmp_path / "out"))
    assert result.returncode == 0, result.stderr
    metrics = json.loads((tmp_path / "out" / "metrics.json").read_text())
    kinds = [kind for kind, _, _ in metrics["fault_windows"]]
    assert kinds[0] == "safe_state" and "recovery" in kinds
    safe = metrics["fault_windows"][0]
    assert safe[1] == pytest.approx(4.31, abs=2e-3) and safe[2] == pytest.approx(5.3, abs=2e-3)
    assert metrics["back_on_gait_s"] == pytest.approx(max(w[2] for w in metrics["fault_windows"]))
    assert metrics["force_err_last_after_recovery_N"] == metrics["force_err_last_N"] < 0.5


def test_missing_scenario_exits_2() -> None:
    result = sapleg("simulate", "--scenario", "no_such_scenario")
    assert result.returncode == 2
    assert "no_such_scenario.yaml: scenario file not found" in result.stderr


@pytest.mark.parametrize("duration", ["0", "-1", "abc", "1e9"])
def test_bad_duration_exits_2(duration: str) -> None:
    result = sapleg("simulate", "--scenario", "exact", "--duration", duration)
    assert result.returncode == 2
    assert len(result.stderr.strip().splitlines()) == 1 and "duration" in result.stderr


def test_launch_output_gives_the_pids_up_to_the_connected_line() -> None:
    from sap_leg.tools.graph.launch_output import read_until_connected

    lines = iter(
        [
            "started recorder pid 11\n",
            "started plant pid 12\n",
            "graph connected (lockstep, namespace /sap/leg)\n",
            "later\n",
        ]
    )
    seen: list[str] = []
    assert read_until_connected(lines, seen) == {"recorder": 11, "plant": 12}
    assert seen[-1].startswith("graph connected") and next(lines) == "later\n"  # nothing read past it
    assert read_until_connected(["started plant\n", "the end\n"]) == {}  # no pid: not a started line


def test_summary_prints_the_runs_side_by_side_and_names_a_directory_without_metrics(tmp_path: Path) -> None:
    run = tmp_path / "run_a"
    assert (
        sapleg("simulate", "--scenario", "fixed", "--duration", "4.5", "--out", str(run)).returncode == 0
    )  # one contact
    table = sapleg("summary", str(run))
    assert table.returncode == 0, table.stderr
    force = json.loads((run / "metrics.json").read_text())["force_err_last_N"]
    assert any(
        line.startswith("last contact force error (N)") and f"{force:.2f}" in line for line in table.stdout.splitlines()
    )
    empty = tmp_path / "empty"
    empty.mkdir()
    bad = sapleg("summary", str(run), str(empty))
    assert bad.returncode == 2
    assert bad.stderr.strip().splitlines() == [
        f"sapleg summary: error: {empty}: no readable metrics.json (FileNotFoundError)"
    ]


def test_an_unknown_benchmark_exits_2_naming_the_choices() -> None:
    from sap_leg.tools.cli import BENCHMARKS

    result = sapleg("bench", "nosuch")
    assert result.returncode == 2
    assert "recovery" in BENCHMARKS
    assert f"invalid choice: 'nosuch' (choose from {', '.join(repr(b) for b in BENCHMARKS)})" in result.stderr


@pytest.mark.parametrize("program", ["summary", "robustness", "graph-summary"])
def test_a_program_takes_its_own_options_first(program: str) -> None:
    """``sapleg robustness --stress`` (scripts/robustness.sh --stress) and ``--help``: argparse's REMAINDER
    does not take an option that comes first, so the program's own parser gets the arguments."""
    result = sapleg(program, "--help")
    assert result.returncode == 0 and result.stdout.startswith(f"usage: sapleg {program} ")


def _command_paths() -> list[list[str]]:
    """Every command and sub-command of ``sapleg`` (the parser's tree, the programs, the benchmarks)."""
    import argparse

    from sap_leg.tools.cli import BENCHMARKS, build_parser

    def walk(parser: argparse.ArgumentParser, prefix: list[str]) -> list[list[str]]:
        out = []
        for action in parser._actions:
            if isinstance(action, argparse._SubParsersAction):
                for name, child in action.choices.items():
                    out += [[*prefix, name], *walk(child, [*prefix, name])]
        return out

    return walk(build_parser(), []) + [["bench", name] for name in BENCHMARKS]


@pytest.mark.parametrize("path", _command_paths(), ids=" ".join)
def test_every_command_answers_help_with_its_usage(path: list[str], capsys: pytest.CaptureFixture[str]) -> None:
    from sap_leg.tools.cli import main

    with pytest.raises(SystemExit) as stop:
        main([*path, "--help"])
    out = capsys.readouterr()
    assert stop.value.code == 0, out.err
    assert out.out.startswith("usage: sapleg " + " ".join(path)), out.out[:200]


def test_simulate_set_changes_the_scenario_as_the_yaml_would(tmp_path: Path) -> None:
    """``simulate --set`` gives the trace of a scenario file holding the same value."""
    import yaml

    from sap_leg.resources import config_dir

    body = yaml.safe_load((config_dir() / "scenarios" / "stage12.yaml").read_text())
    body.setdefault("controller", {})["gamma_mass"] = 4.0
    variant = tmp_path / "stage12.yaml"
    variant.write_text(yaml.safe_dump(body))
    by_set = sapleg(
        "simulate",
        "--scenario",
        "stage12",
        "--duration",
        "1.5",
        "--set",
        "controller.gamma_mass=4.0",
        "--out",
        str(tmp_path / "set"),
    )
    by_file = sapleg("simulate", "--scenario", str(variant), "--duration", "1.5", "--out", str(tmp_path / "file"))
    plain = sapleg("simulate", "--scenario", "stage12", "--duration", "1.5", "--out", str(tmp_path / "plain"))
    assert by_set.returncode == by_file.returncode == plain.returncode == 0, by_set.stderr + by_file.stderr
    a, b, c = (np.load(tmp_path / d / "trace.npz") for d in ("set", "file", "plain"))
    assert np.array_equal(a["theta_hat"], b["theta_hat"]) and np.array_equal(a["q"], b["q"])
    assert not np.array_equal(a["theta_hat"], c["theta_hat"])  # the setting took effect


@pytest.mark.parametrize(
    ("setting", "words"),
    [
        ("controller.gamma_mass=-1.0", ["gamma_mass", "-1.0", "[0, 1000]"]),
        ("controller.nosuch=1.0", ["unknown key 'controller.nosuch'"]),
        ("gamma_mass=1.0", ["expected block.key=VALUE"]),
    ],
)
def test_simulate_bad_set_exits_2_with_one_line(setting: str, words: list[str], tmp_path: Path) -> None:
    result = sapleg("simulate", "--scenario", "stage12", "--set", setting, "--out", str(tmp_path))
    assert result.returncode == 2
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and all(w in lines[0] for w in words), lines
    assert not (tmp_path / "metrics.json").exists()
