"""Bags written offline from a reference run (rclpy serialization + rosbags writer), for the analyzer's tests."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from sap_leg.core.wiring import TOPICS

TOPIC_TYPES = {t.name: t.type_name for t in TOPICS if not t.name.startswith("/")}
"""The graph's data topics in /sap/leg (the wiring table)."""


def reference_messages(seconds: float) -> tuple[dict, list[tuple[str, int, bytes]]]:
    """The stage12 reference run of ``seconds`` as the graph publishes it: its trace, and
    (topic name, tick, serialized message) in publication order."""
    from rclpy.serialization import serialize_message

    from sap_leg.core.config import load_scenario
    from sap_leg.core.reference_run import simulate
    from sap_leg.core.signals import (
        GroundEstimate,
        ParameterEstimate,
        Reference,
        SensorSample,
        TorqueCommand,
        ValveCommand,
    )
    from sap_leg.nodes import conversions as cv

    trace = simulate(scenario=load_scenario("stage12"), duration_s=seconds).trace
    tick_ns = 1_000_000
    out: list[tuple[str, int, bytes]] = []

    def put(name: str, tick: int, msg: object) -> None:
        out.append((name, tick, serialize_message(msg)))

    for k in range(trace["t"].size):
        sample = SensorSample(
            k,
            trace["q"][k],
            trace["qd"][k],
            trace["tau"][k],
            trace["pressure"][k],
            trace["F_raw"][k],
            bool(trace["contact"][k]),
            bool(trace["slip"][k]),
            float(trace["belt"][k]),
        )
        for name, msg in zip(
            ("joint_states", "foot_wrench", "actuator_state", "contact"), cv.sample_to_msgs(sample, tick_ns)
        ):
            put(name, k, msg)
        if k % 3 == 0:
            put("leg_state", k, cv.leg_state_to_msg(sample, tick_ns))
            put(
                "reference",
                k,
                cv.reference_to_msg(
                    Reference(
                        k,
                        trace["x_d"][k],
                        np.zeros(2),
                        np.zeros(2),
                        trace["F_d"][k],
                        int(trace["phase"][k]),
                        int(trace["step_index"][k]),
                        float(trace["phase_start"][k]),
                    ),
                    tick_ns,
                ),
            )
            put(
                "ground_estimate",
                k,
                cv.ground_estimate_to_msg(
                    GroundEstimate(
                        k,
                        float(trace["ground_hat"][k, 0]),
                        float(trace["ground_hat"][k, 1]),
                        0.0,
                        float(trace["prediction_error"][k]),
                        bool(trace["ground_active"][k]),
                    ),
                    tick_ns,
                ),
            )
            put(
                "parameter_estimate",
                k,
                cv.parameter_estimate_to_msg(ParameterEstimate(k, trace["theta_hat"][k], trace["s"][k]), tick_ns),
            )
            put("torque_command", k, cv.torque_command_to_msg(TorqueCommand(k, trace["tau_d"][k]), tick_ns))
        put(
            "valve_currents", k, cv.valve_command_to_msg(ValveCommand(k, trace["i"][k], trace["saturated"][k]), tick_ns)
        )
    return trace, out


def write_reference_bag(path: Path, *, seconds: float, storage: str = "mcap", leave_out: tuple[str, ...] = ()) -> dict:
    """Write the stage12 reference run of ``seconds`` as the graph would record it; returns its trace."""
    from rosbags.rosbag2 import StoragePlugin, Writer

    from sap_leg.tools.bag.schemas import typestore

    trace, messages = reference_messages(seconds)
    writer = Writer(path, version=9, storage_plugin=StoragePlugin.MCAP if storage == "mcap" else StoragePlugin.SQLITE3)
    writer.open()
    writer.set_custom_data("scenario", "stage12")
    store = typestore()
    conns = {
        name: writer.add_connection(f"/sap/leg/{name}", t, typestore=store)
        for name, t in TOPIC_TYPES.items()
        if name not in leave_out
    }
    for name, tick, data in messages:
        if name in conns:
            writer.write(conns[name], 1_000_000_000_000 + tick * 1_000_000, data)
    writer.close()
    return trace
