"""Typed parameter sets of every block, loaded from the YAML files under ``config/``, validated.

Each block (plant, controller, coordinator, valve_loop, schedule) is a frozen dataclass whose fields
carry their unit, allowed range and a one-line meaning in ``metadata``; the same metadata feeds the ROS
parameter descriptors of the nodes. The base values of a block live in ``config/<block>.yaml`` (every key,
with its unit and the reason for its value); a scenario file in ``config/scenarios/`` overrides some of
them. Any bad input raises :class:`ConfigError` with one line naming the file, the key, the value and
what is allowed.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from pathlib import Path
from collections.abc import Mapping
from typing import Any, ClassVar

import yaml

__all__ = [
    "BLOCKS",
    "ConfigError",
    "ControllerParams",
    "CoordinatorParams",
    "GraphParams",
    "PlantParams",
    "SafetyParams",
    "Scenario",
    "ScheduleParams",
    "ValveLoopParams",
    "block_from_mapping",
    "config_dir",
    "describe_allowed",
    "kind_word",
    "load_scenario",
    "resolve_scenario_path",
    "with_settings",
]


class ConfigError(Exception):
    """A configuration file or value that cannot be used; the message is one line for the user."""


def _spec(
    *,
    unit: str,
    doc: str,
    low: float | None = None,
    high: float | None = None,
    low_open: bool = False,
    length: int | None = None,
    choices: tuple[Any, ...] | None = None,
) -> Any:
    return field(
        metadata={
            "unit": unit,
            "doc": doc,
            "low": low,
            "high": high,
            "low_open": low_open,
            "length": length,
            "choices": choices,
        }
    )


def describe_allowed(meta: Mapping[str, Any], kind: str) -> str:
    if meta["choices"] is not None:
        return "one of " + ", ".join(repr(c) for c in meta["choices"])
    what = kind
    if meta["length"] is not None:
        what = f"a list of {meta['length']} numbers"
    low, high = meta["low"], meta["high"]
    if low is not None and high is not None:
        lb = "(" if meta["low_open"] else "["
        what += f" in {lb}{low:g}, {high:g}]"
    elif low is not None:
        what += f" {'>' if meta['low_open'] else '>='} {low:g}"
    elif high is not None:
        what += f" <= {high:g}"
    unit = meta["unit"]
    return what + (f" ({unit})" if unit and unit != "-" else "")


def _check_number(value: Any, meta: Mapping[str, Any]) -> bool:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        return False
    v = float(value)
    if not math.isfinite(v):
        return False
    low, high = meta["low"], meta["high"]
    if low is not None and (v <= low if meta["low_open"] else v < low):
        return False
    return not (high is not None and v > high)


def _coerce(name: str, value: Any, f: dataclasses.Field[Any], where: str) -> Any:
    meta = f.metadata
    kind = str(f.type)

    def fail(extra: str = "") -> ConfigError:
        shown = repr(value)
        hint = ""
        if isinstance(value, str) and _looks_like_float(value):
            hint = " (YAML reads an exponent without a dot and a sign as text: write e.g. 2.0e+5 or 200000.0)"
        return ConfigError(
            f"{where}: key '{name}': value {shown} is not allowed; expected {describe_allowed(meta, kind_word(kind))}{hint}{extra}"
        )

    if meta["choices"] is not None:
        if value not in meta["choices"] or isinstance(value, bool) != isinstance(meta["choices"][0], bool):
            raise fail()
        return value
    if kind == "bool":
        if not isinstance(value, bool):
            raise fail()
        return value
    if kind == "int":
        if isinstance(value, bool) or not isinstance(value, int) or not _check_number(value, meta):
            raise fail()
        return int(value)
    if kind == "float":
        if not _check_number(value, meta):
            raise fail()
        return float(value)
    if kind.startswith("tuple"):
        if not isinstance(value, (list, tuple)) or len(value) != meta["length"]:
            raise fail()
        if not all(_check_number(v, meta) for v in value):
            raise fail()
        return tuple(float(v) for v in value)
    raise AssertionError(f"unsupported field type {kind} for {name}")


def kind_word(kind: str) -> str:
    return {"bool": "true or false", "int": "an integer", "float": "a number"}.get(kind, "a value")


def _looks_like_float(text: str) -> bool:
    try:
        float(text)
    except ValueError:
        return False
    return True


def block_from_mapping(cls: type[Any], values: dict[str, Any], where: str) -> Any:
    """Build the dataclass ``cls`` from a complete mapping, validating every key.

    Args:
        cls: one of the parameter dataclasses.
        values: key -> value, every field present, no other key.
        where: the file (and section) the values came from, for error messages.

    Raises:
        ConfigError: unknown key, missing key, wrong type, value out of range, or a cross-field check.
    """
    fields = {f.name: f for f in dataclasses.fields(cls)}
    for key in values:
        if key not in fields:
            raise ConfigError(f"{where}: unknown key '{key}'; allowed keys: {', '.join(sorted(fields))}")
    missing = [name for name in fields if name not in values]
    if missing:
        raise ConfigError(
            f"{where}: missing key '{missing[0]}'; expected {describe_allowed(fields[missing[0]].metadata, kind_word(str(fields[missing[0]].type)))}"
        )
    kwargs = {name: _coerce(name, values[name], f, where) for name, f in fields.items()}
    obj = cls(**kwargs)
    problem = obj.check()
    if problem is not None:
        key, value, allowed = problem
        raise ConfigError(f"{where}: key '{key}': value {value!r} is not allowed; expected {allowed}")
    return obj


class _Block:
    """Mixin: cross-field checks return (key, value, allowed) or None."""

    def check(self) -> tuple[str, Any, str] | None:
        return None


@dataclass(frozen=True)
class PlantParams(_Block):
    """The plant's true parameters: only the plant node and the reference run's plant read these."""

    link_lengths_m: tuple[float, float] = _spec(unit="m", doc="link lengths l1, l2", low=0.01, high=2.0, length=2)
    com_fraction: tuple[float, float] = _spec(
        unit="-", doc="COM distance from the proximal joint / link length", low=0.0, high=1.0, length=2
    )
    link_masses_kg: tuple[float, float] = _spec(
        unit="kg", doc="link masses m1, m2", low=0.0, low_open=True, high=100.0, length=2
    )
    link_inertias_kg_m2: tuple[float, float] = _spec(
        unit="kg m^2", doc="link inertias I1, I2 about each COM", low=0.0, high=100.0, length=2
    )
    gravity_m_s2: float = _spec(unit="m/s^2", doc="gravity along -y", low=0.0, high=20.0)
    actuator_B_per_s: tuple[float, float] = _spec(
        unit="1/s", doc="actuator B of eq (2)", low=0.0, low_open=True, high=1.0e5, length=2
    )
    actuator_G_n_m_per_a_s: tuple[float, float] = _spec(
        unit="N m/(A s)", doc="actuator G of eq (2)", low=0.0, low_open=True, high=1.0e9, length=2
    )
    actuator_E_n_m_per_rad: tuple[float, float] = _spec(
        unit="N m/rad", doc="actuator E of eq (2)", low=0.0, high=1.0e5, length=2
    )
    torque_per_pressure_m3: tuple[float, float] = _spec(
        unit="m^3", doc="k0 S l of eq (3): torque per differential pressure", low=0.0, low_open=True, high=1.0, length=2
    )
    pad_mass_kg: float = _spec(unit="kg", doc="force-sensor pad mass M_f", low=0.0, low_open=True, high=10.0)
    sensor_stiffness_n_per_m: float = _spec(
        unit="N/m", doc="force-sensor stiffness K_f", low=0.0, low_open=True, high=1.0e8
    )
    sensor_damping_n_s_per_m: float = _spec(unit="N s/m", doc="force-sensor damping B_f", low=0.0, high=1.0e6)
    ground_stiffness_n_per_m: float = _spec(unit="N/m", doc="ground stiffness K_e", low=0.0, low_open=True, high=1.0e8)
    ground_damping_n_s_per_m: float = _spec(unit="N s/m", doc="ground damping B_e", low=0.0, high=1.0e6)
    ground_height_m: float = _spec(
        unit="m", doc="true belt surface height y_e in the platform frame", low=-2.0, high=0.0
    )
    belt_speed_m_s: float = _spec(unit="m/s", doc="belt surface speed along x", low=-5.0, high=5.0)
    friction_coefficient: float = _spec(unit="-", doc="Coulomb friction coefficient mu", low=0.0, high=5.0)
    stick_stiffness_n_per_m: float = _spec(
        unit="N/m", doc="tangential stick spring K_t", low=0.0, low_open=True, high=1.0e8
    )
    stick_damping_n_s_per_m: float = _spec(unit="N s/m", doc="tangential stick damper B_t", low=0.0, high=1.0e6)
    integration_substeps: int = _spec(unit="-", doc="RK4 steps inside one plant tick", low=1, high=1000)
    initial_foot_position_m: tuple[float, float] = _spec(
        unit="m", doc="foot tip at t = 0, at rest", low=-2.0, high=2.0, length=2
    )
    knee_sign: int = _spec(unit="-", doc="sign of q2 in the initial posture", choices=(-1, 1))
    ground_stiffness_step_s: float = _spec(
        unit="s", doc="time at which K_e steps to ground_stiffness_after_step_n_per_m (0: never)", low=0.0, high=86400.0
    )
    ground_stiffness_after_step_n_per_m: float = _spec(
        unit="N/m", doc="ground stiffness K_e after the step", low=0.0, low_open=True, high=1.0e8
    )
    encoder_noise_rad: float = _spec(unit="rad", doc="rms noise of the measured joint angles", low=0.0, high=0.1)
    velocity_noise_rad_s: float = _spec(
        unit="rad/s", doc="rms noise of the measured joint velocities", low=0.0, high=10.0
    )
    force_noise_n: float = _spec(unit="N", doc="rms noise of each measured force component", low=0.0, high=100.0)
    noise_seed: int = _spec(
        unit="-", doc="seed of the sensor noise (the same noise on every run)", low=0, high=2**31 - 1
    )

    def check(self) -> tuple[str, Any, str] | None:
        x, y = self.initial_foot_position_m
        reach = self.link_lengths_m[0] + self.link_lengths_m[1]
        if math.hypot(x, y) >= 0.999 * reach or math.hypot(x, y) <= abs(
            self.link_lengths_m[0] - self.link_lengths_m[1]
        ):
            return (
                "initial_foot_position_m",
                list(self.initial_foot_position_m),
                f"a point inside the leg's reach (|p| < {reach} m)",
            )
        if y <= self.ground_height_m:
            return (
                "initial_foot_position_m",
                list(self.initial_foot_position_m),
                f"a point above the ground (y > {self.ground_height_m} m)",
            )
        return None


@dataclass(frozen=True)
class ControllerParams(_Block):
    """The leg-level controller's beliefs and gains (eqs 16, 18-30, Appendix A)."""

    link_lengths_m: tuple[float, float] = _spec(unit="m", doc="believed link lengths", low=0.01, high=2.0, length=2)
    com_fraction: tuple[float, float] = _spec(
        unit="-", doc="believed COM fraction of each link", low=0.0, high=1.0, length=2
    )
    gravity_m_s2: float = _spec(unit="m/s^2", doc="believed gravity", low=0.0, high=20.0)
    pad_mass_kg: float = _spec(unit="kg", doc="believed pad mass, to tare the sensor", low=0.0, high=10.0)
    theta_hat_0: tuple[float, float, float, float] = _spec(
        unit="kg m^2, kg, kg m^2, kg", doc="initial estimate [I1, m1, I2, m2]", low=0.0, high=100.0, length=4
    )
    target_inertia_kg: tuple[float, float] = _spec(
        unit="kg", doc="M_r = diag(M_x, M_y)", low=0.0, low_open=True, high=1.0e3, length=2
    )
    target_damping_n_s_per_m: tuple[float, float] = _spec(
        unit="N s/m", doc="B_r = diag(B_x, B_y)", low=0.0, high=1.0e5, length=2
    )
    target_stiffness_n_per_m: tuple[float, float] = _spec(
        unit="N/m", doc="K_r = diag(K_x, K_y)", low=0.0, high=1.0e6, length=2
    )
    stage1_enabled: bool = _spec(unit="-", doc="adapt theta_hat by eq (30)")
    gamma_inertia: float = _spec(unit="kg m^2 s^2", doc="gamma_I: entries 1 and 3 of Gamma^-1", low=0.0, high=1.0e3)
    gamma_mass: float = _spec(unit="kg s^2/m^2", doc="gamma_m: entries 2 and 4 of Gamma^-1", low=0.0, high=1.0e3)
    sliding_gain_per_s: tuple[float, float] = _spec(
        unit="1/s", doc="A = diag(a1, a2) of eq (24)", low=0.0, low_open=True, high=1.0e4, length=2
    )
    s_integration: str = _spec(
        unit="-", doc="Appendix A rule for s: A2 (rectangle) or A3 (trapezoid)", choices=("euler", "trapezoid")
    )
    projection_enabled: bool = _spec(
        unit="-", doc="keep theta_hat inside [theta_min, theta_max] (projection of law (30)); off: the paper's law"
    )
    theta_min: tuple[float, float, float, float] = _spec(
        unit="kg m^2, kg, kg m^2, kg",
        doc="lower bounds of [I1, m1, I2, m2] for the projection",
        low=0.0,
        high=100.0,
        length=4,
    )
    theta_max: tuple[float, float, float, float] = _spec(
        unit="kg m^2, kg, kg m^2, kg",
        doc="upper bounds of [I1, m1, I2, m2] for the projection",
        low=0.0,
        high=100.0,
        length=4,
    )

    def check(self) -> tuple[str, Any, str] | None:
        for i in range(4):
            if self.theta_min[i] >= self.theta_max[i]:
                return ("theta_max", list(self.theta_max), f"each entry above theta_min {list(self.theta_min)}")
        if self.projection_enabled and any(
            not lo <= v <= hi for v, lo, hi in zip(self.theta_hat_0, self.theta_min, self.theta_max)
        ):
            return (
                "theta_hat_0",
                list(self.theta_hat_0),
                f"inside [theta_min, theta_max] = [{list(self.theta_min)}, {list(self.theta_max)}] with projection_enabled",
            )
        return None


@dataclass(frozen=True)
class CoordinatorParams(_Block):
    """The coordinator's gait, force profile and ground beliefs (section 4.1, eqs 33-36, 46)."""

    link_lengths_m: tuple[float, float] = _spec(
        unit="m", doc="believed link lengths (foot position for stage II)", low=0.01, high=2.0, length=2
    )
    gravity_m_s2: float = _spec(unit="m/s^2", doc="believed gravity", low=0.0, high=20.0)
    pad_mass_kg: float = _spec(unit="kg", doc="believed pad mass, to tare the sensor", low=0.0, high=10.0)
    initial_foot_position_m: tuple[float, float] = _spec(
        unit="m", doc="start of the initial quintic", low=-2.0, high=2.0, length=2
    )
    initial_phase_s: float = _spec(
        unit="s", doc="duration of phase (a), the move down to the believed ground", low=0.0, low_open=True, high=60.0
    )
    swing_s: float = _spec(unit="s", doc="swing (free motion) duration", low=0.0, low_open=True, high=60.0)
    contact_s: float = _spec(unit="s", doc="planned contact duration", low=0.0, low_open=True, high=60.0)
    step_length_m: float = _spec(
        unit="m", doc="step length (cycloid advance = belt travel in contact)", low=0.0, low_open=True, high=1.0
    )
    swing_start_x_m: float = _spec(unit="m", doc="x at lift-off", low=-1.0, high=1.0)
    force_base_n: float = _spec(unit="N", doc="F_dy0", low=0.0, high=1.0e4)
    force_amplitude_n: float = _spec(unit="N", doc="C: share of the body weight on this leg", low=0.0, high=1.0e4)
    force_q: float = _spec(unit="-", doc="q of the F_dy profile", low=0.0, high=1.0)
    force_beta: float = _spec(unit="-", doc="beta of the F_dy profile", low=0.0, low_open=True, high=10.0)
    force_f: float = _spec(unit="1/s", doc="f of the F_dy profile", low=0.0, low_open=True, high=100.0)
    force_x_ratio_per_s: float = _spec(unit="1/s", doc="v of F_dx = v (t - t_touchdown) F_dy", low=-100.0, high=100.0)
    believed_ground_height_m: float = _spec(unit="m", doc="y_e_hat(0)", low=-2.0, high=0.0)
    believed_stiffness_n_per_m: float = _spec(
        unit="N/m", doc="K_e_hat(0), effective sensor + ground stiffness", low=0.0, low_open=True, high=1.0e8
    )
    stage2_enabled: bool = _spec(unit="-", doc="adapt the ground estimate by eq (46)")
    gamma_e: tuple[float, float] = _spec(
        unit="m/(N s), 1/s", doc="gamma_e1, gamma_e2: diagonal of Gamma_e^-1 in eq (46)", low=0.0, high=1.0e6, length=2
    )
    stage2_force_threshold_n: float = _spec(
        unit="N", doc="stage II runs in planned contact while tared F_y exceeds this", low=0.0, high=1.0e4
    )


@dataclass(frozen=True)
class ValveLoopParams(_Block):
    """The servovalve loop, eq (7): i = G^-1 [K_tau (tau_d - tau) + B_hat tau + E_hat q'], saturated."""

    torque_gain_per_s: float = _spec(unit="1/s", doc="K_tau", low=0.0, low_open=True, high=1.0e5)
    actuator_B_hat_per_s: tuple[float, float] = _spec(unit="1/s", doc="B_hat", low=0.0, high=1.0e5, length=2)
    actuator_E_hat_n_m_per_rad: tuple[float, float] = _spec(unit="N m/rad", doc="E_hat", low=0.0, high=1.0e5, length=2)
    actuator_G_n_m_per_a_s: tuple[float, float] = _spec(
        unit="N m/(A s)", doc="G (known)", low=0.0, low_open=True, high=1.0e9, length=2
    )
    torque_per_pressure_m3: tuple[float, float] = _spec(
        unit="m^3",
        doc="believed k0 S l: torque from the measured pressures",
        low=0.0,
        low_open=True,
        high=1.0,
        length=2,
    )
    current_limit_a: float = _spec(unit="A", doc="servovalve current saturation", low=0.0, low_open=True, high=1.0)
    valve_period_s: float = _spec(
        unit="s", doc="period of the valve loop (current held between updates)", low=0.0, low_open=True, high=1.0
    )

    def stability_bound_per_s(self) -> float:
        """Largest K_tau (1/s) for which the sampled torque loop is stable (|pole| < 1).

        With the current held over T = valve_period_s and B_hat = B, the torque obeys
        tau_{k+1} - tau_d = a (tau_k - tau_d) with a = 1 - (1 - exp(-B T)) K_tau / B.
        """
        b = min(self.actuator_B_hat_per_s)
        if b <= 0.0:
            return 2.0 / self.valve_period_s
        return 2.0 * b / (1.0 - math.exp(-b * self.valve_period_s))

    def check(self) -> tuple[str, Any, str] | None:
        bound = self.stability_bound_per_s()
        if self.torque_gain_per_s >= bound:
            return (
                "torque_gain_per_s",
                self.torque_gain_per_s,
                f"a gain below {bound:.0f} 1/s (the sampled torque loop at {self.valve_period_s * 1e3:g} ms is unstable above)",
            )
        return None


@dataclass(frozen=True)
class ScheduleParams(_Block):
    """The tick schedule shared by the graph and the reference run (see sap_leg.core.schedule)."""

    tick_s: float = _spec(
        unit="s", doc="plant tick: sensor publication and valve loop period", low=0.0, low_open=True, high=1.0
    )
    control_period_ticks: int = _spec(
        unit="ticks", doc="controller and coordinator period h in ticks", low=1, high=1000
    )
    torque_command_lag_ticks: int = _spec(
        unit="ticks", doc="extra delay of torque_command at the valve loop", low=0, high=100
    )


@dataclass(frozen=True)
class GraphParams(_Block):
    """How the node graph runs: mode, duration, connect and lockstep waits, QoS depth, diagnostics period."""

    mode: str = _spec(
        unit="-",
        doc="lockstep (plant owns the clock) or realtime (wall-clock timers)",
        choices=("lockstep", "realtime"),
    )
    duration_s: float = _spec(
        unit="s", doc="graph time after which the plant stops; 0 runs until stopped", low=0.0, high=86400.0
    )
    connect_timeout_s: float = _spec(
        unit="s",
        doc="wall time the plant waits for every endpoint of the graph to match before it exits with an error",
        low=0.0,
        low_open=True,
        high=600.0,
    )
    lockstep_timeout_s: float = _spec(
        unit="s",
        doc="wall time the plant waits for a tick's input before it exits with an error",
        low=0.0,
        low_open=True,
        high=600.0,
    )
    expected_recorders: int = _spec(
        unit="-", doc="recorders the plant waits for (on every topic) before the first tick", low=0, high=10
    )
    qos_depth: int = _spec(
        unit="messages", doc="history depth of every topic (reliable; transient-local in lockstep)", low=1, high=100000
    )
    diagnostics_period_s: float = _spec(
        unit="s", doc="period of /diagnostics (wall clock)", low=0.0, low_open=True, high=60.0
    )


@dataclass(frozen=True)
class SafetyParams(_Block):
    """What every node accepts on its inputs, and how old an input may be before the node goes to its
    safe state (realtime mode; sap_leg.core.validation and sap_leg.core.watchdog)."""

    joint_position_min_rad: tuple[float, float] = _spec(
        unit="rad", doc="lower end of each joint's range", low=-10.0, high=10.0, length=2
    )
    joint_position_max_rad: tuple[float, float] = _spec(
        unit="rad", doc="upper end of each joint's range", low=-10.0, high=10.0, length=2
    )
    joint_speed_max_rad_s: float = _spec(
        unit="rad/s", doc="largest |q'| a joint can reach", low=0.0, low_open=True, high=1.0e4
    )
    joint_torque_max_n_m: float = _spec(
        unit="N m",
        doc="largest |tau| the actuators' pressures can give (joint_states effort, actuator_state torque)",
        low=0.0,
        low_open=True,
        high=1.0e4,
    )
    pressure_max_pa: float = _spec(
        unit="Pa", doc="largest |differential pressure| (actuator_state)", low=0.0, low_open=True, high=1.0e8
    )
    force_max_n: float = _spec(
        unit="N",
        doc="force-sensor range: largest |F| of foot_wrench and of a reference force",
        low=0.0,
        low_open=True,
        high=1.0e6,
    )
    torque_command_max_n_m: float = _spec(
        unit="N m",
        doc="largest |tau_d| of a torque_command that is taken as a command, not a fault",
        low=0.0,
        low_open=True,
        high=1.0e4,
    )
    current_max_a: float = _spec(
        unit="A", doc="largest |i| of valve_currents the plant accepts", low=0.0, low_open=True, high=1.0
    )
    reference_position_max_m: float = _spec(
        unit="m", doc="largest |x_d| of a reference", low=0.0, low_open=True, high=100.0
    )
    reference_speed_max_m_s: float = _spec(
        unit="m/s", doc="largest |x_d'| of a reference", low=0.0, low_open=True, high=1.0e3
    )
    reference_acceleration_max_m_s2: float = _spec(
        unit="m/s^2", doc="largest |x_d''| of a reference", low=0.0, low_open=True, high=1.0e6
    )
    torque_command_timeout_s: float = _spec(
        unit="s",
        doc="valve loop: age of the last torque_command after which the currents go to zero",
        low=0.0,
        low_open=True,
        high=10.0,
    )
    sensor_timeout_s: float = _spec(
        unit="s",
        doc="controller, coordinator, valve loop: age of the last sensor sample after which they go to their safe state",
        low=0.0,
        low_open=True,
        high=10.0,
    )
    reference_timeout_s: float = _spec(
        unit="s",
        doc="controller: age of the last reference after which it commands zero torque",
        low=0.0,
        low_open=True,
        high=10.0,
    )
    current_timeout_s: float = _spec(
        unit="s",
        doc="plant: age of the last valve_currents after which it applies zero current",
        low=0.0,
        low_open=True,
        high=10.0,
    )

    def check(self) -> tuple[str, Any, str] | None:
        for j in range(2):
            if self.joint_position_min_rad[j] >= self.joint_position_max_rad[j]:
                return (
                    "joint_position_max_rad",
                    list(self.joint_position_max_rad),
                    f"each entry above joint_position_min_rad {list(self.joint_position_min_rad)}",
                )
        return None


BLOCKS: dict[str, type[Any]] = {
    "plant": PlantParams,
    "controller": ControllerParams,
    "coordinator": CoordinatorParams,
    "valve_loop": ValveLoopParams,
    "schedule": ScheduleParams,
    "graph": GraphParams,
    "safety": SafetyParams,
}


@dataclass(frozen=True)
class Scenario:
    """A complete, validated set of parameters of every block."""

    name: str
    description: str
    source: str
    plant: PlantParams
    controller: ControllerParams
    coordinator: CoordinatorParams
    valve_loop: ValveLoopParams
    schedule: ScheduleParams
    graph: GraphParams
    safety: SafetyParams

    SCENARIO_KEYS: ClassVar[tuple[str, ...]] = ("description", *BLOCKS)

    def block(self, name: str) -> Any:
        """The parameter dataclass of block ``name``."""
        return getattr(self, name)


class _UniqueKeyLoader(yaml.SafeLoader):
    pass


def _no_duplicates(loader: yaml.SafeLoader, node: yaml.MappingNode, deep: bool = False) -> dict[Any, Any]:
    seen: set[Any] = set()
    for key_node, _ in node.value:
        key = loader.construct_object(key_node, deep=deep)
        if key in seen:
            raise ConfigError(f"duplicate key '{key}' (line {key_node.start_mark.line + 1})")
        seen.add(key)
    return loader.construct_mapping(node, deep=deep)


_UniqueKeyLoader.add_constructor(yaml.resolver.BaseResolver.DEFAULT_MAPPING_TAG, _no_duplicates)


def read_yaml_mapping(path: Path) -> dict[str, Any]:
    """Read a YAML file that must hold a mapping.

    Raises:
        ConfigError: missing file, unreadable YAML, duplicate key, or not a mapping.
    """
    if not path.is_file():
        raise ConfigError(f"{path}: file not found")
    try:
        with path.open(encoding="utf-8") as stream:
            data = yaml.load(stream, Loader=_UniqueKeyLoader)
    except ConfigError as exc:
        raise ConfigError(f"{path}: {exc}") from None
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        at = f" at line {mark.line + 1}" if mark is not None else ""
        raise ConfigError(f"{path}: not valid YAML{at}: {getattr(exc, 'problem', exc)}") from None
    if data is None:
        data = {}
    if not isinstance(data, dict):
        raise ConfigError(f"{path}: expected a mapping of keys to values, got {type(data).__name__}")
    return data


def config_dir() -> Path:
    """The ``config/`` directory (package data; ``SAPLEG_CONFIG_DIR`` overrides it)."""
    from sap_leg.resources import config_dir as package_config_dir

    return package_config_dir()


def resolve_scenario_path(name_or_path: str, base: Path | None = None) -> Path:
    """A scenario name (a file in ``config/scenarios/``) or a path to a scenario file."""
    base = base or config_dir()
    candidate = Path(name_or_path)
    if candidate.suffix in (".yaml", ".yml") or candidate.parent != Path("."):
        return candidate
    return base / "scenarios" / f"{name_or_path}.yaml"


def load_scenario(name_or_path: str, *, base: Path | None = None) -> Scenario:
    """Load the base block files and apply the scenario's overrides.

    Raises:
        ConfigError: any bad file, key or value, naming the file and key.
    """
    base = base or config_dir()
    path = resolve_scenario_path(name_or_path, base)
    if not path.is_file():
        known = sorted(p.stem for p in (base / "scenarios").glob("*.yaml"))
        raise ConfigError(f"{path}: scenario file not found; known scenarios: {', '.join(known)}")
    overrides = read_yaml_mapping(path)
    for key in overrides:
        if key not in Scenario.SCENARIO_KEYS:
            raise ConfigError(f"{path}: unknown key '{key}'; allowed keys: {', '.join(Scenario.SCENARIO_KEYS)}")
    description = overrides.get("description", "")
    if not isinstance(description, str):
        raise ConfigError(f"{path}: key 'description': value {description!r} is not allowed; expected text")
    blocks: dict[str, Any] = {}
    for block, cls in BLOCKS.items():
        block_file = base / f"{block}.yaml"
        values = read_yaml_mapping(block_file)
        where = str(block_file)
        section = overrides.get(block, {}) or {}
        if not isinstance(section, dict):
            raise ConfigError(f"{path}: key '{block}': expected a mapping of {block} keys to values, got {section!r}")
        fields = {f.name for f in dataclasses.fields(cls)}
        for key in section:
            if key not in fields:
                raise ConfigError(f"{path}: unknown key '{block}.{key}'; allowed keys: {', '.join(sorted(fields))}")
        if section:
            # an override is reported against the scenario file, a base value against its own file
            block_from_mapping(cls, values, where)
            values = {**values, **section}
            where = f"{path} ({block})"
        blocks[block] = block_from_mapping(cls, values, where)
    return Scenario(name=path.stem, description=description, source=str(path), **blocks)


def with_settings(scenario: Scenario, settings: list[str], where: str = "--set") -> Scenario:
    """``scenario`` with ``block.key=VALUE`` settings applied (VALUE read as YAML), each validated as a
    scenario file's override is.

    Raises:
        ConfigError: a malformed setting, an unknown block or key, or a value the block refuses.
    """
    blocks: dict[str, dict[str, Any]] = {}
    for item in settings:
        key, sep, text = item.partition("=")
        block, dot, name = key.partition(".")
        if not sep or not dot or not block or not name:
            raise ConfigError(f"{where} {item!r}: expected block.key=VALUE, e.g. controller.gamma_mass=4.0")
        if block not in BLOCKS:
            raise ConfigError(f"{where} {item!r}: unknown block '{block}'; expected one of {', '.join(BLOCKS)}")
        fields = {f.name for f in dataclasses.fields(BLOCKS[block])}
        if name not in fields:
            raise ConfigError(
                f"{where} {item!r}: unknown key '{block}.{name}'; allowed keys: {', '.join(sorted(fields))}"
            )
        try:
            value = yaml.safe_load(text)
        except yaml.YAMLError:
            value = text
        blocks.setdefault(block, dataclasses.asdict(scenario.block(block)))[name] = value
    changed = {
        block: block_from_mapping(BLOCKS[block], values, f"{where} ({block})") for block, values in blocks.items()
    }
    return dataclasses.replace(scenario, **changed)
