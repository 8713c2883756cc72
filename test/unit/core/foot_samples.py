"""What the coordinator's tests feed it: a still sample of the foot at a position, with a tared force."""

from __future__ import annotations

import numpy as np

from sap_leg.core.coordinator import Coordinator
from sap_leg.core.leg import inverse_kinematics
from sap_leg.core.signals import SensorSample

__all__ = ["foot_sample"]


def foot_sample(tick: int, foot_m, coordinator: Coordinator, force_y_tared_n: float = 0.0) -> SensorSample:
    """The sample of ``tick`` with the foot at ``foot_m`` (m; the coordinator's own inverse kinematics), at
    rest, and a tared normal force ``force_y_tared_n`` (N): the raw reading has the pad's weight taken off."""
    weight = coordinator.params.pad_mass_kg * coordinator.params.gravity_m_s2
    return SensorSample(
        tick=tick,
        q_rad=inverse_kinematics(np.asarray(foot_m, float), coordinator.geom),
        qd_rad_s=np.zeros(2),
        tau_n_m=np.zeros(2),
        pressure_pa=np.zeros(2),
        wrench_raw_n=np.array([0.0, force_y_tared_n - weight]),
        in_contact=False,
        slipping=False,
        belt_position_m=0.0,
    )
