"""Who can talk to the graph: discovery on this machine unless asked (issue 13's first part; the
publisher filter and stamp checks are not on main yet, see the README)."""

from __future__ import annotations

import contextlib
import os
import socket
import subprocess
from pathlib import Path

from conftest import ROOT, graph_env, launch
from test_failures import NS, SAPLEG, Launch

NODES = ("plant", "valve_loop", "controller", "coordinator")


LOOPBACK = "fastdds_loopback.xml"


def _environ(pid: int) -> dict[str, str]:
    """The environment a running process was started with (what its rmw read)."""
    raw = Path(f"/proc/{pid}/environ").read_bytes()
    return dict(item.split("=", 1) for item in raw.decode(errors="replace").split("\0") if "=" in item)


def _udp_addresses(pid: int) -> set[str]:
    """The local addresses of a process's UDP sockets (IPv4 and IPv6), from /proc."""
    inodes = set()
    for fd in Path(f"/proc/{pid}/fd").iterdir():
        with contextlib.suppress(OSError):
            target = os.readlink(fd)
            if target.startswith("socket:["):
                inodes.add(target[8:-1])
    found = set()
    for table, size in (("udp", 4), ("udp6", 16)):
        for line in Path(f"/proc/{pid}/net/{table}").read_text().splitlines()[1:]:
            fields = line.split()
            if fields[9] in inodes:
                raw = bytes.fromhex(fields[1].split(":")[0])
                words = b"".join(raw[i:i + 4][::-1] for i in range(0, size, 4))  # /proc prints each 32-bit word little-endian
                found.add(socket.inet_ntop(socket.AF_INET if size == 4 else socket.AF_INET6, words))
    return found


def _shared_memory_ports(pid: int) -> list[str]:
    """Fast DDS shared-memory segments a process has mapped (its SHM transport's ports and buffers)."""
    return [line for line in Path(f"/proc/{pid}/maps").read_text().splitlines() if "/dev/shm/fastrtps_" in line]


def test_a_graph_started_without_a_discovery_variable_stays_on_this_machine_and_the_tools_see_it(tmp_path: Path) -> None:
    run = Launch(tmp_path / "run", "--scenario", "stage12", "--mode", "realtime", "--duration", "6", "--record", str(tmp_path / "bag"),
                 discovery=None)
    try:
        run.controlling()
        processes = (*NODES, "recorder")
        environs = {name: _environ(run.pids[name]) for name in processes}
        addresses = {name: _udp_addresses(run.pids[name]) for name in processes}
        shm = {name: _shared_memory_ports(run.pids[name]) for name in processes}
        listing = subprocess.run([*SAPLEG, "topic", "list"], capture_output=True, text=True, check=False, timeout=60,
                                 env=graph_env(run.domain, None))
        code = run.finish(interrupt=True)
    except BaseException:
        run.finish(interrupt=True)
        raise
    # on this machine only: the profile of LOCALHOST without shared memory, every UDP socket on the
    # loopback address (rmw's own LOCALHOST would bind 0.0.0.0 and map SHM ports)
    for name in processes:
        assert environs[name].get("ROS_AUTOMATIC_DISCOVERY_RANGE") == "SYSTEM_DEFAULT", name
        assert Path(environs[name].get("FASTRTPS_DEFAULT_PROFILES_FILE", "")) == ROOT / "config" / LOOPBACK, name
        assert addresses[name] == {"127.0.0.1"}, (name, addresses[name])
        assert shm[name] == [], (name, shm[name][:2])
    shown = f"discovery LOCALHOST (UDP on 127.0.0.1 only, config/{LOOPBACK}), ROS_DOMAIN_ID {run.domain}"
    assert f"launch_graph.sh: {shown}\n" in run.stdout
    assert f"start_node.sh plant: {shown}" in run.log("plant")
    assert listing.returncode == 0 and f"{NS}/joint_states" in listing.stdout.split()
    assert f"sapleg topic list: discovery LOCALHOST, ROS_DOMAIN_ID {run.domain}" in listing.stderr
    assert code == 130


def test_network_makes_the_graph_discoverable_on_the_subnet(tmp_path: Path) -> None:
    run = launch(tmp_path, "--scenario", "stage12", "--mode", "lockstep", "--duration", "1", "--network", record=False)
    assert run.returncode == 0, run.stderr
    assert "launch_graph.sh: discovery SUBNET" in run.stdout
    for name in NODES:
        assert "discovery SUBNET" in (run.run_dir / "logs" / f"{name}.log").read_text(), name


def test_a_discovery_range_rcl_does_not_know_is_refused_before_anything_starts(tmp_path: Path) -> None:
    env = graph_env(0, "EVERYWHERE")
    out = subprocess.run(["bash", str(ROOT / "scripts" / "launch_graph.sh"), "--scenario", "stage12", "--mode", "lockstep",
                          "--duration", "1", "--run-dir", str(tmp_path / "run")], capture_output=True, text=True, env=env, timeout=60)
    assert out.returncode == 2 and not (tmp_path / "run").exists()
    assert "ROS_AUTOMATIC_DISCOVERY_RANGE=EVERYWHERE is not one of OFF, LOCALHOST, SUBNET, SYSTEM_DEFAULT" in out.stderr
    node = subprocess.run(["bash", str(ROOT / "scripts" / "start_node.sh"), "plant"], capture_output=True, text=True, env=env, timeout=60)
    assert node.returncode == 2 and node.stderr.startswith("start_node.sh plant: ROS_AUTOMATIC_DISCOVERY_RANGE=EVERYWHERE is not one of")
    tool = subprocess.run([*SAPLEG, "topic", "list"], capture_output=True, text=True, env=env, timeout=60)
    assert tool.returncode == 2 and "sapleg topic list: error: ROS_AUTOMATIC_DISCOVERY_RANGE=EVERYWHERE" in tool.stderr
