"""Who can talk to the graph: discovery on this machine unless asked; only the graph's own publishers
drive the leg (issue 13)."""

from __future__ import annotations

import contextlib
import os
import signal
import socket
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from bagread import stamps_ns, topic_messages
from conftest import ROOT, default_sigint, graph_env, launch, live_verdict, require_held
from test_failures import NS, SAPLEG, Launch

from sap_leg.tools.graph.summary import read_summaries

NODES = ("plant", "valve_loop", "controller", "coordinator")


LOOPBACK = "fastdds_loopback.xml"
ARRIVED_SHARE = 0.98
"""Of the foreign messages sent into a realtime graph, the share that reaches the victim (its reader is
best effort)."""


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
                words = b"".join(
                    raw[i : i + 4][::-1] for i in range(0, size, 4)
                )  # /proc prints each 32-bit word little-endian
                found.add(socket.inet_ntop(socket.AF_INET if size == 4 else socket.AF_INET6, words))
    return found


def _shared_memory_ports(pid: int) -> list[str]:
    """Fast DDS shared-memory segments a process has mapped (its SHM transport's ports and buffers)."""
    return [line for line in Path(f"/proc/{pid}/maps").read_text().splitlines() if "/dev/shm/fastrtps_" in line]


@pytest.mark.realtime
def test_a_graph_started_without_a_discovery_variable_stays_on_this_machine_and_the_tools_see_it(
    tmp_path: Path,
) -> None:
    run = Launch(
        tmp_path / "run",
        "--scenario",
        "stage12",
        "--mode",
        "realtime",
        "--duration",
        "6",
        "--record",
        str(tmp_path / "bag"),
        discovery=None,
    )
    try:
        run.controlling()
        processes = (*NODES, "recorder")
        environs = {name: _environ(run.pids[name]) for name in processes}
        addresses = {name: _udp_addresses(run.pids[name]) for name in processes}
        shm = {name: _shared_memory_ports(run.pids[name]) for name in processes}
        listing = subprocess.run(
            [*SAPLEG, "topic", "list"],
            capture_output=True,
            text=True,
            check=False,
            timeout=60,
            env=graph_env(run.domain, None),
        )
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
    assert f"sapleg topic list: {shown}" in listing.stderr  # the tools run on the graph's profile too
    assert code == 130


def test_network_makes_the_graph_discoverable_on_the_subnet(tmp_path: Path) -> None:
    run = launch(tmp_path, "--scenario", "stage12", "--mode", "lockstep", "--duration", "1", "--network", record=False)
    assert run.returncode == 0, run.stderr
    assert "launch_graph.sh: discovery SUBNET" in run.stdout
    for name in NODES:
        assert "discovery SUBNET" in (run.run_dir / "logs" / f"{name}.log").read_text(), name


def test_a_discovery_range_rcl_does_not_know_is_refused_before_anything_starts(tmp_path: Path) -> None:
    env = graph_env(0, "EVERYWHERE")
    out = subprocess.run(
        [
            "bash",
            str(ROOT / "scripts" / "launch_graph.sh"),
            "--scenario",
            "stage12",
            "--mode",
            "lockstep",
            "--duration",
            "1",
            "--run-dir",
            str(tmp_path / "run"),
        ],
        capture_output=True,
        text=True,
        env=env,
        timeout=60,
    )
    assert out.returncode == 2 and not (tmp_path / "run").exists()
    assert "ROS_AUTOMATIC_DISCOVERY_RANGE=EVERYWHERE is not one of OFF, LOCALHOST, SUBNET, SYSTEM_DEFAULT" in out.stderr
    node = subprocess.run(
        ["bash", str(ROOT / "scripts" / "start_node.sh"), "plant"], capture_output=True, text=True, env=env, timeout=60
    )
    assert node.returncode == 2 and node.stderr.startswith(
        "start_node.sh plant: ROS_AUTOMATIC_DISCOVERY_RANGE=EVERYWHERE is not one of"
    )
    tool = subprocess.run([*SAPLEG, "topic", "list"], capture_output=True, text=True, env=env, timeout=60)
    assert tool.returncode == 2 and "sapleg topic list: error: ROS_AUTOMATIC_DISCOVERY_RANGE=EVERYWHERE" in tool.stderr


def _intrude(run: Launch, topic: str, durability: str, victim: str | None = None) -> tuple[int, int]:
    """Once the graph controls, intruder.py publishes on ``topic`` at 333 Hz for 2 s (its two readers:
    the victim and the recorder) and stays, silent, until the run is over; the run must end well. With
    ``victim`` (its full name), first until the victim's /diagnostics count one it dropped (its reader
    matched). Returns the count published in the 2 s and the count before them."""
    intruder = None
    args = [topic, "333", "2.0", NS, "2", durability, *([victim] if victim else [])]
    try:
        run.controlling()
        intruder = subprocess.Popen(
            [sys.executable, str(Path(__file__).with_name("intruder.py")), *args],
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
            env=run.env,
            preexec_fn=default_sigint,
        )
        lines = []
        for line in intruder.stdout:
            lines.append(line)
            if line.startswith("done "):
                break
        done = next((line for line in lines if line.startswith("done ")), "")
        warmup = next((int(line.split()[1]) for line in lines if line.startswith("warmup ")), 0)
        code = run.finish()
    except BaseException:
        run.finish(interrupt=True)
        raise
    finally:
        if intruder is not None:
            err, hung = _stop_intruder(intruder)
    # its count is what it printed before the graph stopped; an intruder that hangs (seen once, in a fresh clone's
    # suite: Fast DDS 2.14's deadlock of a peer's lease expiry against that peer's removal, eProsima/Fast-DDS#6502,
    # open: its receive thread and event thread wait on each other for good) is killed and said
    assert done and (intruder.returncode == 0 or hung), err
    assert code == 0, run.err()
    return int(done.split()[1]), warmup


def _stop_intruder(intruder: subprocess.Popen[str], grace_s: float = 30.0) -> tuple[str, bool]:
    """SIGINT, then SIGKILL after ``grace_s``: (its stderr, whether it had to be killed)."""
    intruder.send_signal(signal.SIGINT)
    try:
        return intruder.communicate(timeout=grace_s)[1], False
    except subprocess.TimeoutExpired:
        intruder.kill()
        err = intruder.communicate()[1]
        print(f"intruder.py did not exit within {grace_s:g} s of SIGINT: killed (its stderr: {err!r})")
        return err, True


@pytest.mark.realtime
@pytest.mark.parametrize(
    ("topic", "victim"), [("torque_command", "valve_loop"), ("reference", "controller"), ("valve_currents", "plant")]
)
def test_a_foreign_publisher_is_dropped_counted_and_reported_and_the_leg_runs_as_without_it(
    tmp_path: Path, topic: str, victim: str
) -> None:
    """A foreign node publishes plausible messages (stamped with the graph's newest sample) on one input
    at 333 Hz for 2 s into a realtime stage12 run: the victim drops every one that arrives, counts them,
    names the intruder in its summary and reports it at ERROR on /diagnostics while it publishes. That
    none is used is the lockstep test's below (every tick equal to the reference run): a realtime run's
    peak current and force error move with the machine's scheduling whatever the intruder does (a
    participant joining or leaving disturbs the graph for 10-30 ms; 2 of about 20 runs here went above
    15 mA or 0.5 N after such a disturbance, with every foreign message dropped)."""
    bag = tmp_path / "bag"
    run = Launch(
        tmp_path / "run",
        "--scenario",
        "stage12",
        "--mode",
        "realtime",
        "--duration",
        "14",
        "--rt-priority",
        "20",
        "--record",
        str(bag),
    )
    sent, warmup = _intrude(run, topic, "volatile", f"{NS}/{victim}")
    summary = read_summaries(run.run_dir / "logs")[victim]
    (intrusion,) = summary["intruders"]
    assert intrusion["topic"] == topic and intrusion["publisher"] == "/intruder"
    assert summary["intruder_messages"] == intrusion["dropped"] <= sent + warmup
    reports = [s for _, m in topic_messages(bag, "/diagnostics") for s in m.status if s.name == f"{NS}/{victim}"]
    flagged = [s for s in reports if s.level == 2 and f"intruder: /intruder publishes on {topic}" in s.message]
    # reported while it publishes: the warm-up (to the first report) and 2 s of wall time overlap 3-4 of the
    # victim's 1 Hz diagnostics periods (also wall time, the behaviour's own clock), +-1 for where they fall,
    # and up to 2 more for a long warm-up; judged from the recorded reports
    assert 1 <= len(flagged) <= 6, [s.message for s in reports]
    # the nodes' readers are best effort in realtime: a few may be lost on the way; every one that arrived
    # was dropped, and none used (below). The counted 2 s start once the victim has dropped one (its reader
    # matched: on a loaded machine it matched up to ~1 s after the writer did, and half of an uncounted
    # intrusion was lost to that); 98% of them: at SCHED_FIFO 20 the victim drains its socket every period
    # (0-0.5% lost measured), on a machine that runs the graph in realtime. A share below that is a failure
    # where the run held realtime (its verdict, launch_graph's summary), and inconclusive (a skip with the
    # verdict's reasons) where it did not: then the machine lost the graph's messages too (the CI run of
    # dcbbbee: the plant's inputs stale in 48% of its ticks, 118 of 240 foreign messages arrived)
    if intrusion["dropped"] < ARRIVED_SHARE * sent:
        require_held(
            live_verdict(run.run_dir), f"{intrusion['dropped']} of {sent} foreign messages arrived", run.run_dir
        )
        raise AssertionError(f"{intrusion['dropped']} of {sent} foreign messages arrived at {victim}")


@pytest.mark.parametrize(
    ("topic", "victim"), [("torque_command", "valve_loop"), ("reference", "controller"), ("valve_currents", "plant")]
)
def test_in_lockstep_a_foreign_publisher_changes_no_tick_of_the_run(
    tmp_path: Path, topic: str, victim: str, reference_stage12
) -> None:
    """The same intruder into a lockstep 8 s stage12 run, whose every tick is known: every recorded
    joint_states and every valve current of the graph's valve loop equal the reference run's (none of the
    foreign messages was used), and the victim counts what it dropped."""
    bag = tmp_path / "bag"
    run = Launch(
        tmp_path / "run", "--scenario", "stage12", "--mode", "lockstep", "--duration", "8", "--record", str(bag)
    )
    _intrude(run, topic, "transient_local")
    summary = read_summaries(run.run_dir / "logs")[victim]
    assert summary["intruder_messages"] > 0 and [i["publisher"] for i in summary["intruders"]] == ["/intruder"]
    js = topic_messages(bag, f"{NS}/joint_states")
    order = np.argsort(stamps_ns(js))
    np.testing.assert_array_equal(stamps_ns(js)[order], np.arange(8000) * 1_000_000)
    q = np.array([m.position for _, m in js])[order]
    assert np.max(np.abs(q - reference_stage12["q"])) <= 1e-9
    currents = [
        (s, m)
        for s, (_, m) in zip(
            stamps_ns(topic_messages(bag, f"{NS}/valve_currents")), topic_messages(bag, f"{NS}/valve_currents")
        )
        if not np.all(np.array(m.current) == 0.018)
    ]  # the bag holds the intruder's valve currents too
    i = np.array([m.current for _, m in sorted(currents, key=lambda c: c[0])])
    assert np.max(np.abs(i - reference_stage12["i"])) <= 1e-12
