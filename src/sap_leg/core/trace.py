"""A 1 kHz trace of a run, built tick by tick from the blocks' signals.

The same recorder is fed by the in-process reference run and (through message conversion) by the
analysis of a recorded bag, so metrics and figures have one source. Fields (SI units, N samples):
``t`` (s); ``q``, ``qd``, ``tau``, ``tau_d``, ``i``, ``pressure`` (N x 2); ``x`` foot tip G(q), ``x_d``
(m); ``F_e`` tared and ``F_raw`` raw sensor force, ``F_d`` (N, N x 2); ``saturated`` (N x 2 bool);
``contact``, ``slip``, ``ground_active`` (N bool); ``phase``, ``step_index`` (N int); ``phase_start``,
``belt`` (N); ``theta_hat`` (N x 4); ``s`` (N x 2, m/s); ``ground_hat`` (N x 2: K_e_hat, y_e_hat);
``prediction_error`` (N, N); ``safe_state`` (N bool): the plant applied the safe zero current at that tick
(the valve loop silent beyond the plant's current_timeout_s, or sending its own safe zero currents).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from sap_leg.core.leg import forward_kinematics, geometry_from
from sap_leg.core.signals import GroundEstimate, ParameterEstimate, Reference, SensorSample, TorqueCommand, ValveCommand

__all__ = ["TRACE_COLUMNS", "TRACE_FIELDS", "TRACE_WIDTH", "TraceRecorder", "trace_from_matrix"]

TRACE_FIELDS: dict[str, tuple[tuple[int, ...], type]] = {
    "t": ((), float),
    "q": ((2,), float),
    "qd": ((2,), float),
    "x": ((2,), float),
    "x_d": ((2,), float),
    "F_e": ((2,), float),
    "F_raw": ((2,), float),
    "F_d": ((2,), float),
    "tau": ((2,), float),
    "tau_d": ((2,), float),
    "i": ((2,), float),
    "saturated": ((2,), bool),
    "pressure": ((2,), float),
    "contact": ((), bool),
    "slip": ((), bool),
    "phase": ((), int),
    "step_index": ((), int),
    "phase_start": ((), float),
    "belt": ((), float),
    "theta_hat": ((4,), float),
    "s": ((2,), float),
    "ground_hat": ((2,), float),
    "ground_active": ((), bool),
    "prediction_error": ((), float),
    "safe_state": ((), bool),
}


def _columns() -> dict[str, int]:
    offsets, at = {}, 0
    for name, (shape, _) in TRACE_FIELDS.items():
        offsets[name] = at
        at += int(np.prod(shape, dtype=int))
    return offsets


TRACE_COLUMNS = _columns()
"""The first column of each field in a trace matrix (one row a tick, every field as float64)."""
TRACE_WIDTH = sum(int(np.prod(shape, dtype=int)) for shape, _ in TRACE_FIELDS.values())
"""Columns of a trace matrix."""


def trace_from_matrix(matrix: np.ndarray) -> dict[str, np.ndarray]:
    """The trace fields of a trace matrix (N x TRACE_WIDTH; bools as 0/1, ints as exact floats)."""
    out: dict[str, np.ndarray] = {}
    for name, (shape, kind) in TRACE_FIELDS.items():
        at = TRACE_COLUMNS[name]
        width = int(np.prod(shape, dtype=int))
        out[name] = matrix[:, at : at + width].reshape((matrix.shape[0], *shape)).astype(kind)
    return out


class TraceRecorder:
    """Preallocated trace of ``n`` ticks.

    Args:
        n: number of ticks.
        tick_s: tick period (s).
        geom: leg geometry for the foot position x = G(q) (sap_leg.core.leg layout).
        tare_n: force added to the raw reading to tare it (N), shape (2,).
    """

    def __init__(self, n: int, tick_s: float, geom: np.ndarray, tare_n: np.ndarray) -> None:
        self.n = n
        self.tick_s = tick_s
        self.geom = geom
        self.tare_n = tare_n
        self.data: dict[str, np.ndarray] = {
            name: np.zeros((n, *shape), dtype=kind) for name, (shape, kind) in TRACE_FIELDS.items()
        }
        self.count = 0

    @classmethod
    def for_plant(cls, n: int, tick_s: float, plant: Any) -> TraceRecorder:
        """A recorder whose foot position and tare use the plant's truth (``PlantParams``)."""
        from sap_leg.core.impedance import tare_wrench

        geom = geometry_from(plant.link_lengths_m, plant.com_fraction, plant.gravity_m_s2)
        return cls(n, tick_s, geom, tare_wrench(np.zeros(2), plant.pad_mass_kg, plant.gravity_m_s2))

    def add(
        self,
        sample: SensorSample,
        ref: Reference,
        ground: GroundEstimate,
        command: TorqueCommand | None,
        estimate: ParameterEstimate,
        valve: ValveCommand,
        safe_state: bool = False,
    ) -> None:
        """Record one tick: the plant's sample and the latest value of every other signal (``safe_state``:
        the plant applied the safe zero current)."""
        k = self.count
        d = self.data
        d["t"][k] = sample.tick * self.tick_s
        d["q"][k] = sample.q_rad
        d["qd"][k] = sample.qd_rad_s
        d["x"][k] = forward_kinematics(sample.q_rad, self.geom)
        d["x_d"][k] = ref.x_d_m
        d["F_raw"][k] = sample.wrench_raw_n
        d["F_e"][k] = sample.wrench_raw_n + self.tare_n
        d["F_d"][k] = ref.f_d_n
        d["tau"][k] = sample.tau_n_m
        if command is not None:
            d["tau_d"][k] = command.tau_d_n_m
        d["i"][k] = valve.current_a
        d["saturated"][k] = valve.saturated
        d["pressure"][k] = sample.pressure_pa
        d["contact"][k] = sample.in_contact
        d["slip"][k] = sample.slipping
        d["phase"][k] = ref.phase
        d["step_index"][k] = ref.step_index
        d["phase_start"][k] = ref.phase_start_s
        d["belt"][k] = sample.belt_position_m
        d["theta_hat"][k] = estimate.theta_hat
        d["s"][k] = estimate.s_m_s
        d["ground_hat"][k] = (ground.stiffness_hat_n_per_m, ground.height_hat_m)
        d["ground_active"][k] = ground.active
        d["prediction_error"][k] = ground.prediction_error_n
        d["safe_state"][k] = safe_state
        self.count += 1

    def arrays(self) -> dict[str, np.ndarray]:
        """The recorded part of every field."""
        return {name: value[: self.count] for name, value in self.data.items()}
