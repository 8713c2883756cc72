"""``sapleg param list/dump/load`` and ``node list/info`` against a running graph and a foreign rclpy node,
and a dump that starts the next run: ``launch_graph.sh --params-file`` gives the run it was dumped from,
bit for bit (lockstep). Every wait is on a line or a process's end."""

from __future__ import annotations

import signal
import subprocess
import sys
from pathlib import Path

import yaml
from bagread import raw_by_stamp
from conftest import ROOT, background, default_sigint, fresh_domain, graph_env, launch, launch_command, wait_for_log

NS = "/sap/leg"
NODES = ("plant", "controller", "coordinator", "valve_loop")

FOREIGN = r"""
import rclpy
from std_msgs.msg import String
rclpy.init()
node = rclpy.create_node("foreign", namespace="/elsewhere")
node.declare_parameter("gain", 1.5)
node.create_publisher(String, "/chatter", 10)
print("up", flush=True)
rclpy.spin(node)
"""


def sapleg(env: dict[str, str], *args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-m", "sap_leg.tools.cli", *args], capture_output=True, text=True, env=env, timeout=120
    )


def test_dump_of_every_node_starts_a_run_identical_to_the_one_it_was_dumped_from(tmp_path: Path) -> None:
    """A graph of a variant scenario (gamma_m 4.0, not the default 2.0) held before its first tick by a
    recorder it waits for: node list/info see it and a foreign node; each node's parameters are dumped;
    the recorder joins and the run records. A stage12 run started with the four dumps records the same
    joint_states, byte for byte; stage12 alone does not."""
    body = yaml.safe_load((ROOT / "config" / "scenarios" / "stage12.yaml").read_text())
    body.setdefault("controller", {})["gamma_mass"] = 4.0
    body.setdefault("graph", {})["connect_timeout_s"] = 120.0  # the dumps below happen while the plant waits
    variant = tmp_path / "variant.yaml"
    variant.write_text(yaml.safe_dump(body))
    domain = fresh_domain()
    env = graph_env(domain)
    bag_a = tmp_path / "dumped_from"
    held = launch_command(
        tmp_path / "run_a", "--scenario", str(variant), "--duration", "3", "--wait-for-recorders", "1"
    )
    with background(held, env, preexec_fn=default_sigint) as graph:
        for node in NODES:  # each node's endpoints made (a loaded machine takes seconds to start four)
            wait_for_log(tmp_path / "run_a", node, "endpoints up", timeout=120.0, proc=graph)
        with background([sys.executable, "-c", FOREIGN], env) as foreign:
            assert foreign.stdout is not None and foreign.stdout.readline().strip() == "up"
            listed = sapleg(env, "node", "list")
            assert listed.returncode == 0, listed.stderr
            assert listed.stdout.split() == ["/elsewhere/foreign", *sorted(f"{NS}/{n}" for n in NODES)]
            ours = sapleg(env, "node", "info", f"{NS}/controller").stdout
            assert ours.startswith(
                f"{NS}/controller\n  Subscribers:\n    {NS}/leg_state: sap_leg_interfaces/msg/LegState\n"
            )
            assert f"    {NS}/torque_command: sap_leg_interfaces/msg/TorqueCommand\n" in ours
            assert f"    {NS}/controller/set_parameters: rcl_interfaces/srv/SetParameters\n" in ours
            theirs = sapleg(env, "node", "info", "/elsewhere/foreign").stdout
            assert "  Publishers:\n    /chatter: std_msgs/msg/String\n" in theirs
            missing = sapleg(env, "node", "info", "/nosuch")
            assert missing.returncode == 1 and missing.stderr.strip().endswith("Unable to find node '/nosuch'")
            # param list / dump / load on the foreign node (a writable parameter)
            names = sapleg(env, "param", "list", "/elsewhere/foreign").stdout.split()
            assert names == ["gain", "start_type_description_service", "use_sim_time"]  # rclpy declares the last two
            dumped = tmp_path / "foreign.yaml"
            assert sapleg(env, "param", "dump", "/elsewhere/foreign", "-o", str(dumped)).returncode == 0
            data = yaml.safe_load(dumped.read_text())
            assert data == {
                "/elsewhere/foreign": {
                    "ros__parameters": {"gain": 1.5, "start_type_description_service": True, "use_sim_time": False}
                }
            }
            data["/elsewhere/foreign"]["ros__parameters"]["gain"] = 2.25
            dumped.write_text(yaml.safe_dump(data))
            loaded = sapleg(env, "param", "load", "/elsewhere/foreign", str(dumped))
            assert loaded.returncode == 0 and "Set parameter gain successful" in loaded.stdout, loaded.stdout
            assert "Set parameter start_type_description_service skipped: read-only" in loaded.stdout
            assert sapleg(env, "param", "get", "/elsewhere/foreign", "gain").stdout.strip() == "Double value is: 2.25"
        dumps = []
        for node in NODES:
            path = tmp_path / f"{node}.dump.yaml"
            result = sapleg(env, "param", "dump", f"{NS}/{node}", "-o", str(path))
            assert result.returncode == 0, result.stderr
            dumps.append(path)
        assert yaml.safe_load(dumps[1].read_text())[f"{NS}/controller"]["ros__parameters"]["gamma_mass"] == 4.0
        loaded = sapleg(env, "param", "load", f"{NS}/controller", str(dumps[1]))  # its own values back
        assert loaded.returncode == 0, loaded.stdout
        assert "Set parameter gamma_mass successful" in loaded.stdout  # a live gain (the same value)
        assert "Set parameter theta_hat_0 skipped: read-only" in loaded.stdout
        with background(
            [sys.executable, "-m", "sap_leg.tools.cli", "bag", "record", "-a", "-o", str(bag_a)], env
        ) as rec:
            assert rec.stdout is not None and rec.stdout.readline().startswith("[record] recording into")
            _, err = graph.communicate(timeout=240)
            assert graph.returncode == 0, err
            rec.send_signal(signal.SIGINT)
            rec.communicate(timeout=60)
    files = [arg for path in dumps for arg in ("--params-file", str(path))]
    again = launch(tmp_path / "again", "--scenario", "stage12", "--duration", "3", *files)
    plain = launch(tmp_path / "plain", "--scenario", "stage12", "--duration", "3")
    assert again.returncode == 0 and plain.returncode == 0, again.stderr + plain.stderr
    assert again.bag is not None and plain.bag is not None
    recorded = raw_by_stamp(bag_a, f"{NS}/joint_states")
    assert len(recorded) == 3000
    assert raw_by_stamp(again.bag, f"{NS}/joint_states") == recorded
    assert raw_by_stamp(plain.bag, f"{NS}/joint_states") != recorded  # the dump carried the variant


def test_bad_params_files_exit_2_with_one_line(tmp_path: Path) -> None:
    unknown = tmp_path / "unknown.yaml"
    unknown.write_text(f"{NS}/controller:\n  ros__parameters:\n    nosuch_gain: 1.0\n")
    bad_value = tmp_path / "bad.yaml"
    bad_value.write_text("/**:\n  ros__parameters:\n    gamma_mass: -1.0\n")
    bad_graph = tmp_path / "bad_graph.yaml"  # a graph-block value: the file's, though the launch sets the mode
    bad_graph.write_text(f"{NS}/plant:\n  ros__parameters:\n    connect_timeout_s: -1.0\n")
    other = tmp_path / "other.yaml"
    other.write_text("/x/y:\n  ros__parameters:\n    gain: 1.0\n")
    env = graph_env(fresh_domain())
    for path, words in (
        (unknown, ["unknown parameter 'nosuch_gain'", f"{NS}/controller"]),
        (bad_value, ["gamma_mass", "-1.0", "[0, 1000]"]),
        (bad_graph, ["connect_timeout_s", "-1.0", f"({NS}/plant)"]),
        (other, [f"no 'ros__parameters' for any node of {NS}"]),
    ):
        result = launch(
            tmp_path / path.stem,
            "--scenario",
            "stage12",
            "--duration",
            "1",
            "--params-file",
            str(path),
            record=False,
            domain=int(env["ROS_DOMAIN_ID"]),
        )
        assert result.returncode == 2
        errors = [line for line in result.stderr.splitlines() if "error" in line]
        assert len(errors) == 1 and all(w in errors[0] for w in words) and str(path) in errors[0], result.stderr
    no_section = sapleg(env, "param", "load", f"{NS}/controller", str(other))
    assert no_section.returncode == 2
    assert no_section.stderr.strip().splitlines()[-1] == (
        f"sapleg param load: error: {other}: no 'ros__parameters' for {NS}/controller (sections: /x/y)"
    )
