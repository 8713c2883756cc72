"""The messaging floor of the graph: its processes, topics, message sizes, QoS and wake-up pattern with no
work in them. ``sapleg bench floor [--seconds S] [--domain N]`` runs all five roles, each as its own
process (``--role ROLE``, the helper's entry), and prints the steady CPU of each from /proc
(sap_leg.tools.bench.graph prints the same figure beside the graph's).

- plant: sleeps to absolute 1 kHz deadlines, takes what valve_currents holds, publishes joint_states,
  foot_wrench, actuator_state, contact (pre-serialized bytes, only the stamp rewritten);
- valve_loop, controller, coordinator: a thread waiting on the last input of their next tick (as
  sap_leg.core.block_runner), taking every pending message as bytes, reading only its stamp, and
  publishing pre-serialized outputs stamped with the tick;
- recorder: takes every message every 10 ms, nothing written.

No decoding, no checks, no maths, no statistics: what one process per node costs on this machine before
the first line of the graph's own code runs.
"""

from __future__ import annotations

import argparse
import struct
import subprocess
import sys
import time
from typing import Any

__all__ = ["ROLES", "main"]

ROLES = ("plant", "valve_loop", "controller", "coordinator", "recorder")
INPUTS = {
    "plant": ("valve_currents",),
    "valve_loop": ("joint_states", "actuator_state", "torque_command"),
    "controller": ("joint_states", "foot_wrench", "reference"),
    "coordinator": ("joint_states", "foot_wrench"),
}
OUTPUTS = {
    "plant": ("joint_states", "foot_wrench", "actuator_state", "contact"),
    "valve_loop": ("valve_currents",),
    "controller": ("torque_command", "parameter_estimate"),
    "coordinator": ("reference", "ground_estimate"),
}
_STAMP = struct.Struct("<iI")


def _types() -> dict[str, Any]:
    from geometry_msgs.msg import WrenchStamped
    from sap_leg_interfaces.msg import (
        ActuatorState,
        Contact,
        GroundEstimate,
        ParameterEstimate,
        Reference,
        TorqueCommand,
        ValveCurrents,
    )
    from sensor_msgs.msg import JointState

    return {
        "joint_states": JointState,
        "foot_wrench": WrenchStamped,
        "actuator_state": ActuatorState,
        "contact": Contact,
        "valve_currents": ValveCurrents,
        "torque_command": TorqueCommand,
        "reference": Reference,
        "ground_estimate": GroundEstimate,
        "parameter_estimate": ParameterEstimate,
    }


def _payload(topic: str) -> bytearray:
    """A message of the graph's own size on ``topic`` (sap_leg.nodes.wire), to be stamped."""
    from sap_leg.nodes.topics import TOPICS
    from sap_leg.nodes.wire import LAYOUTS

    layout = LAYOUTS[next(spec.type_name for spec in TOPICS if spec.name == topic)]
    flags = ("in_contact", "slipping", "saturated", "active")
    return bytearray(
        layout.encode(
            *(
                False if n.startswith(flags) else 0 if n in ("sec", "nanosec", "phase", "step_index") else 0.0
                for n in layout.names
            )
        )
    )


def _stamped(buffer: bytearray, tick: int) -> bytes:
    _STAMP.pack_into(buffer, 4, tick // 1000, (tick % 1000) * 1_000_000)
    return bytes(buffer)


def _tick(data: bytes) -> int:
    sec, nanosec = _STAMP.unpack_from(data, 4)
    return sec * 1000 + nanosec // 1_000_000


def measure(domain: int, seconds: float = 10.0) -> dict[str, float]:
    """Steady CPU (cores) of the five roles, each its own process on ``domain``, between 2.5 s after
    they matched and 1.5 s before they stop."""
    from sap_leg.resources import checkout_root
    from sap_leg.tools.bench.common import cpu_s, graph_env

    # the graph's transport (scripts/discovery.sh for LOCALHOST): UDP on 127.0.0.1, no shared memory
    env = graph_env(
        domain,
        {
            "FASTRTPS_DEFAULT_PROFILES_FILE": str(checkout_root() / "config" / "fastdds_loopback.xml"),
            "ROS_AUTOMATIC_DISCOVERY_RANGE": "SYSTEM_DEFAULT",
        },
    )
    procs = {
        role: subprocess.Popen(
            [sys.executable, "-m", "sap_leg.tools.bench.floor", "--role", role, "--seconds", str(seconds)],
            env=env,
            stdout=subprocess.PIPE,
            text=True,
        )
        for role in ROLES
    }
    try:
        for proc in procs.values():
            assert proc.stdout is not None
            proc.stdout.readline()  # "[role] matched"
        time.sleep(2.5)
        first, t0 = {r: cpu_s(p.pid) for r, p in procs.items()}, time.monotonic()
        time.sleep(seconds - 4.0)
        last, t1 = {r: cpu_s(p.pid) for r, p in procs.items()}, time.monotonic()
    finally:
        for proc in procs.values():
            proc.wait(timeout=seconds + 30)
    return {r: (b - a) / (t1 - t0) for r in ROLES if (a := first[r]) is not None and (b := last[r]) is not None}


def _seconds(text: str) -> float:
    value = float(text)
    if not value >= 5.0:
        raise argparse.ArgumentTypeError(f"{text} is not allowed; expected a number of seconds >= 5")
    return value


def main(argv: list[str] | None = None, prog: str | None = None) -> int:
    """``sapleg bench floor``: the five roles' CPU; with ``--role``, run that one role (the helper)."""
    parser = argparse.ArgumentParser(prog=prog or "sapleg bench floor", description=__doc__.split("\n\n")[0])
    parser.add_argument("--seconds", type=_seconds, default=10.0, help="how long each role runs (s, >= 5; default 10)")
    parser.add_argument("--domain", type=int, default=78, help="ROS_DOMAIN_ID of the measurement (default 78)")
    parser.add_argument(
        "--role", choices=ROLES, help="run only this role until --seconds after its peers matched (the helper process)"
    )
    args = parser.parse_args(sys.argv[1:] if argv is None else argv)
    if args.role is None:
        cores = measure(args.domain, args.seconds)
        print(
            f"floor: the graph's messages and wake-ups with no work, one process per role: {sum(cores.values()):.2f} "
            "cores (" + ", ".join(f"{role} {c:.2f}" for role, c in cores.items()) + ")"
        )
        return 0
    return _run_role(args.role, args.seconds)


def _run_role(role: str, seconds: float) -> int:
    """Run one role for ``seconds`` after its peers are matched."""
    import rclpy
    from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy

    from sap_leg.nodes.topics import qos_for

    rclpy.init()
    node = rclpy.create_node(role, namespace="/sap/leg")
    types = _types()
    writer_qos, reader_qos = qos_for("realtime", 1000), qos_for("realtime", 1000, reader=True)
    if role == "recorder":
        reader_qos = writer_qos  # a recorder asks for reliability
    inputs = tuple(types) if role == "recorder" else INPUTS[role]
    subs = {}
    for topic in inputs:
        types[topic].__class__.__import_type_support__()
        subs[topic] = _rclpy.Subscription(node.handle, types[topic], topic, reader_qos.get_c_qos_profile())
    pubs = {
        topic: node.create_publisher(types[topic], topic, writer_qos).handle.publish_raw
        for topic in OUTPUTS.get(role, ())
    }
    payloads = {topic: _payload(topic) for topic in OUTPUTS.get(role, ())}
    wait_set = _rclpy.WaitSet(len(subs), 0, 0, 0, 0, 0, node.context.handle)
    while not all(h.get_publisher_count() for h in subs.values()):
        time.sleep(0.02)
    print(f"[{role}] matched", flush=True)
    time.sleep(0.5)
    start = time.monotonic()
    if role == "plant":
        tick = 0
        while (now := time.monotonic()) - start < seconds:
            delay = start + tick * 1e-3 - now
            if delay > 0:
                time.sleep(delay)
            while subs["valve_currents"].take_message(types["valve_currents"], True) is not None:
                pass
            for topic in OUTPUTS["plant"]:
                pubs[topic](_stamped(payloads[topic], tick))
            tick += 1
    elif role == "recorder":
        while time.monotonic() - start < seconds + 1.0:
            time.sleep(0.01)
            for topic, handle in subs.items():
                while handle.take_message(types[topic], True) is not None:
                    pass
    else:
        trigger = {"valve_loop": "actuator_state", "controller": "reference", "coordinator": "foot_wrench"}[role]
        every = 1 if role == "valve_loop" else 3
        while time.monotonic() - start < seconds + 1.0:
            wait_set.clear_entities()
            wait_set.add_subscription(subs[trigger])
            wait_set.wait(100_000_000)
            for topic, handle in subs.items():
                while (taken := handle.take_message(types[topic], True)) is not None:
                    if topic == trigger and _tick(taken[0]) % every == 0:
                        for out in OUTPUTS[role]:
                            pubs[out](_stamped(payloads[out], _tick(taken[0])))
    node.destroy_node()
    rclpy.shutdown()
    return 0


if __name__ == "__main__":
    sys.exit(main())
