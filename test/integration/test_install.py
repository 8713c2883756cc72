"""The package installed with pip into a fresh venv without the ROS wheels (``pip install .``, no extras):
from a directory outside the checkout, simulate and analyze give the checkout's metrics exactly; the
commands that need ROS, Dask or Foxglove say which extra to install. And msg_schemas/ built by colcon in a
workspace of a user's, as any ament interface package: its messages are the graph's, byte for byte."""

from __future__ import annotations

import json
import os
import shutil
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


@pytest.fixture(scope="module")
def colcon(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A directory holding colcon (requirements-colcon.txt, pip --target): put on PYTHONPATH to run it."""
    target = tmp_path_factory.mktemp("colcon") / "site"
    subprocess.run(
        [sys.executable, "-m", "pip", "install", "-q", "--disable-pip-version-check", "--target", str(target)]
        + ["-r", str(ROOT / "requirements-colcon.txt")],
        check=True,
        timeout=TIMEOUT_S,
        capture_output=True,
    )
    return target


def test_msg_schemas_builds_in_a_colcon_workspace_into_the_graphs_messages(colcon: Path, tmp_path: Path) -> None:
    """A user's workspace (src/sap_leg_interfaces: msg_schemas' package.xml, CMakeLists.txt and msg/), built by
        ``colcon build`` on the ROS 2 toolchain of the venv, then ``source install/setup.bash``: the package imports
        from the workspace, and a message it serializes is of the graph's own layout (sap_leg.nodes.wire): its size
    and every value where the graph's nodes read them."""
    package = tmp_path / "ws" / "src" / "sap_leg_interfaces"
    package.mkdir(parents=True)
    for name in ("package.xml", "CMakeLists.txt"):
        shutil.copy(ROOT / "msg_schemas" / name, package / name)
    shutil.copytree(ROOT / "msg_schemas" / "msg", package / "msg")
    venv = Path(sys.executable).parent.parent
    env = {
        **os.environ,
        "PYTHONPATH": str(colcon),
        "AMENT_PREFIX_PATH": str(venv),
        "CMAKE_PREFIX_PATH": str(venv),
        "PATH": f"{venv / 'bin'}:{os.environ['PATH']}",
    }
    build = subprocess.run(
        [sys.executable, str(colcon / "bin" / "colcon"), "build", "--packages-select", "sap_leg_interfaces"]
        + ["--cmake-args", "-G", "Ninja", f"-DCMAKE_MAKE_PROGRAM={venv / 'bin' / 'ninja'}", "-DBUILD_TESTING=OFF"]
        + [f"-DPython3_EXECUTABLE={sys.executable}", "-DPython3_FIND_VIRTUALENV=ONLY"],
        cwd=tmp_path / "ws",
        env=env,
        capture_output=True,
        text=True,
        timeout=TIMEOUT_S,
    )
    assert build.returncode == 0 and "1 package finished" in build.stdout, build.stdout + build.stderr
    probe = (
        "import sap_leg_interfaces.msg as m; print(m.__file__)\n"
        "from rclpy.serialization import serialize_message\n"
        "from sap_leg_interfaces.msg import Reference\n"
        "r = Reference(position=[0.1, -0.4], force=[0.0, 40.0], phase=2, step_index=7, phase_start=1.25)\n"
        "r.header.stamp.sec, r.header.stamp.nanosec = 3, 6_000_000\n"
        "print(serialize_message(r).hex())\n"
    )
    env.pop("PYTHONPATH")
    used = subprocess.run(
        ["bash", "-c", f"source install/setup.bash && python -c '{probe}'"],
        cwd=tmp_path / "ws",
        env=env,
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert used.returncode == 0, used.stderr
    where, data = used.stdout.split()
    assert where.startswith(str(tmp_path / "ws" / "install" / "sap_leg_interfaces"))
    from sap_leg.nodes import wire

    values = (3, 6_000_000, 0.1, -0.4, 0.0, 0.0, 0.0, 0.0, 0.0, 40.0, 2, 7, 1.25)
    theirs = bytes.fromhex(data)  # rclpy leaves the alignment padding as it finds it: compare the values
    assert len(theirs) == wire.REFERENCE.size and wire.REFERENCE.decode(theirs) == values
