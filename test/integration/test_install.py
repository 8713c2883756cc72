"""The package installed with pip into a fresh venv without the ROS wheels (``pip install .``, no extras):
from a directory outside the checkout, simulate and analyze give the checkout's metrics exactly; the
commands that need ROS, Dask or Foxglove say which extra to install."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest
from conftest import ROOT

TIMEOUT_S = 900  # venv + wheels from the package index (or pip's cache) + numba's first compile


@pytest.fixture(scope="module")
def plain_install(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """bin/ of a venv holding `pip install -c constraints.txt ROOT` and nothing else."""
    venv = tmp_path_factory.mktemp("plain") / "venv"
    subprocess.run([sys.executable, "-m", "venv", str(venv)], check=True, timeout=TIMEOUT_S)
    pip = [str(venv / "bin" / "python"), "-m", "pip", "install", "-q", "--disable-pip-version-check"]
    subprocess.run(
        [*pip, "-c", str(ROOT / "constraints.txt"), str(ROOT)],
        check=True,
        timeout=TIMEOUT_S,
        cwd=venv.parent,
        capture_output=True,
    )
    return venv / "bin"


def _metrics(path: Path) -> dict:
    values = json.loads((path / "metrics.json").read_text())
    return {k: v for k, v in values.items() if k not in ("wall_s", "real_time_factor")}


def test_the_plain_install_has_no_ros(plain_install: Path) -> None:
    probe = subprocess.run(
        [str(plain_install / "python"), "-c", "import rclpy"], capture_output=True, text=True, timeout=60
    )
    assert probe.returncode == 1 and "No module named 'rclpy'" in probe.stderr


def test_simulate_and_analyze_from_elsewhere_give_the_checkouts_metrics(
    plain_install: Path, lockstep_run, tmp_path: Path
) -> None:
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    commands = {"sim": ["simulate", "--scenario", "stage12"], "an": ["analyze", str(lockstep_run.bag)]}
    for name, command in commands.items():
        for sapleg, out in (
            (plain_install / "sapleg", elsewhere / name),
            (ROOT / ".venv" / "bin" / "sapleg", tmp_path / f"checkout_{name}"),
        ):
            run = subprocess.run(
                [str(sapleg), *command, "--out", str(out)],
                cwd=elsewhere,
                capture_output=True,
                text=True,
                timeout=TIMEOUT_S,
            )
            assert run.returncode == 0, run.stderr
        assert _metrics(elsewhere / name) == _metrics(tmp_path / f"checkout_{name}")


@pytest.mark.parametrize(
    ("command", "extra"),
    [
        (["topic", "list"], "ros"),
        (["sweep", str(ROOT / "config" / "sweeps" / "bench_120.yaml"), "--out", "sw"], "sweep"),
    ],
    ids=["topic_list", "sweep"],
)
def test_a_command_of_an_extra_names_the_extra(
    plain_install: Path, tmp_path: Path, command: list[str], extra: str
) -> None:
    run = subprocess.run(
        [str(plain_install / "sapleg"), *command], cwd=tmp_path, capture_output=True, text=True, timeout=120
    )
    assert run.returncode == 2
    assert f"pip install '.[{extra}]'" in run.stderr.strip().splitlines()[-1]
