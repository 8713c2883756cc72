"""The plant block on MuJoCo: the same leg, pad, sensor, belt and actuators as sap_leg.core.plant, with
MuJoCo's multibody dynamics and its soft contact in place of our RK4 model (``plant.backend: mujoco``).

The model is generated from the plant's config (:func:`mjcf`), no second copy of a value:

- the leg: two hinge links in the x-y plane (axis z, gravity along -y), masses, COMs and inertias as given,
  so q1, q2 are the numba model's angles (link 1 from +x, link 2 relative to link 1);
- the force sensor: the pad (mass M_f) on two slide joints at the shank tip, each a spring K_f and damper
  B_f (the joints' own stiffness and damping; axes fixed in the shank, isotropic, so the spring is the
  numba model's K_f (p_pad - p_tip) and differs only in the damper's frame, by omega x (p_pad - p_tip));
- the belt: a heavy body on a slide joint along x held at ``belt_speed_m_s``, its top at y_e;
- the contact: one pad-ground pair, elliptic cone, with the exact constraint-space inertia
  (``diagexact``) and a constant impedance d. MuJoCo then makes the normal force the spring-damper
  (K_e, B_e) on a pad whose apparent mass is M_f / (1 - d); ``solref`` in the direct format is scaled by
  (1 - d) / M_f for that. Friction below the Coulomb limit is a viscous creep (no stick spring: MuJoCo's
  friction has no position memory), at ``mujoco_friction_damping_n_s_per_m``. The friction rows are made
  ``mujoco_friction_impratio`` times less regularised than the normal one: MuJoCo projects the desired
  contact force onto the elliptic cone in the regularised metric, and with equal weights a sliding pad's
  large desired friction force (B v) is projected partly into the normal force, which then pushes the
  pad off the belt (at impratio 1 the bench's pad bounced in every light contact).

The pneumatic actuators stay ours (eq 2: tau' + B tau = G i - E q'): tau is integrated exactly over each
MuJoCo step with q' held and applied as joint torques. The measurements are those of the numba plant
(:func:`sap_leg.core.plant.measure`'s layout, the same noise stream).
"""

from __future__ import annotations

import copy
import math
from typing import Any

import mujoco
import numpy as np

from sap_leg.core.config import PlantParams
from sap_leg.core.leg import geometry_from, inverse_kinematics
from sap_leg.core.noise import standard_normals
from sap_leg.core.signals import SensorSample

__all__ = ["MujocoPlant", "mjcf"]

HIP, KNEE, SENSOR_X, SENSOR_Y, BELT = range(5)  # dof indices of the model (one dof per joint)
BELT_MASS_KG = 1.0e4  # the belt's drive holds its speed; its mass only has to dwarf the pad's
SLIP_CONE_FRACTION = 0.999  # friction within 0.1% of mu F_n: the pad slides on the cone's boundary
SOLVER_TOLERANCE = 1.0e-12  # Newton solver: converged to round-off (a 1-contact problem, 3 rows)


def contact_solref(params: PlantParams, stiffness_n_per_m: float) -> tuple[float, float, float, float]:
    """(normal solref, friction solref) pairs in MuJoCo's direct format for ground stiffness (N/m):
    physical K, B on the pad's apparent mass M_f / (1 - d); the friction rows' damping also over the
    impratio, which makes them that much less regularised (see the module's doc)."""
    scale = (1.0 - params.mujoco_contact_impedance) / params.pad_mass_kg
    return (
        -stiffness_n_per_m * scale,
        -params.ground_damping_n_s_per_m * scale,
        -1.0,  # ignored by MuJoCo for friction rows (no position residual); non-zero so the pair uses its own
        -params.mujoco_friction_damping_n_s_per_m * scale / params.mujoco_friction_impratio,
    )


def mjcf(params: PlantParams, timestep_s: float) -> str:
    """The MJCF text of the bench: leg, sensor pad, belt and their contact (SI units, radians)."""
    p = params
    geom = geometry_from(p.link_lengths_m, p.com_fraction, p.gravity_m_s2)
    l1, l2, lc1, lc2 = (float(v) for v in geom[:4])
    (m1, m2), (i1, i2) = p.link_masses_kg, p.link_inertias_kg_m2
    d = p.mujoco_contact_impedance
    ref_n, damp_n, ref_f, damp_f = contact_solref(p, p.ground_stiffness_n_per_m)
    r = p.mujoco_pad_radius_m
    mu = p.friction_coefficient
    # inertias about the z axis are the paper's; the out-of-plane ones only have to be valid (no dof uses them)
    return f"""<mujoco model="sap_leg_bench">
  <compiler angle="radian"/>
  <option timestep="{timestep_s!r}" gravity="0 {-p.gravity_m_s2!r} 0" integrator="implicitfast" cone="elliptic"
          solver="Newton" iterations="100" tolerance="{SOLVER_TOLERANCE!r}" impratio="{p.mujoco_friction_impratio!r}">
    <flag diagexact="enable"/>
  </option>
  <worldbody>
    <body name="thigh">
      <joint name="hip" type="hinge" axis="0 0 1"/>
      <inertial pos="{lc1!r} 0 0" mass="{m1!r}" diaginertia="{i1!r} {i1!r} {i1!r}"/>
      <body name="shank" pos="{l1!r} 0 0">
        <joint name="knee" type="hinge" axis="0 0 1"/>
        <inertial pos="{lc2!r} 0 0" mass="{m2!r}" diaginertia="{i2!r} {i2!r} {i2!r}"/>
        <body name="pad" pos="{l2!r} 0 0">
          <joint name="sensor_x" type="slide" axis="1 0 0" stiffness="{p.sensor_stiffness_n_per_m!r}"
                 damping="{p.sensor_damping_n_s_per_m!r}"/>
          <joint name="sensor_y" type="slide" axis="0 1 0" stiffness="{p.sensor_stiffness_n_per_m!r}"
                 damping="{p.sensor_damping_n_s_per_m!r}"/>
          <inertial pos="0 0 0" mass="{p.pad_mass_kg!r}" diaginertia="1e-9 1e-9 1e-9"/>
          <geom name="pad" type="sphere" size="{r!r}" contype="0" conaffinity="0"/>
        </body>
      </body>
    </body>
    <body name="belt">
      <joint name="belt" type="slide" axis="1 0 0"/>
      <inertial pos="0 0 0" mass="{BELT_MASS_KG!r}" diaginertia="1 1 1"/>
      <geom name="ground" type="box" size="1000 0.05 0.5" pos="0 {p.ground_height_m - r - 0.05!r} 0"
            contype="0" conaffinity="0"/>
    </body>
  </worldbody>
  <contact>
    <pair geom1="pad" geom2="ground" condim="3" friction="{mu!r} {mu!r} 0 0 0" solref="{ref_n!r} {damp_n!r}"
          solreffriction="{ref_f!r} {damp_f!r}" solimp="{d!r} {d!r} 0.001 0.5 2"/>
  </contact>
</mujoco>
"""


class MujocoPlant:
    """The simulated leg on MuJoCo; the interface of :class:`sap_leg.core.plant.Plant` (reset, sample, step)."""

    def __init__(self, params: PlantParams, tick_s: float) -> None:
        self.params = params
        self.tick_s = tick_s
        self.substeps = params.integration_substeps
        self.dt_s = tick_s / params.integration_substeps
        self.geom = geometry_from(params.link_lengths_m, params.com_fraction, params.gravity_m_s2)
        self.k0sl = np.asarray(params.torque_per_pressure_m3, dtype=np.float64)
        self.noise_rms = np.array([params.encoder_noise_rad, params.velocity_noise_rad_s, params.force_noise_n])
        self.model = mujoco.MjModel.from_xml_string(mjcf(params, self.dt_s))
        self.data = mujoco.MjData(self.model)
        self._b = np.asarray(params.actuator_B_per_s, dtype=np.float64)
        self._g = np.asarray(params.actuator_G_n_m_per_a_s, dtype=np.float64)
        self._e = np.asarray(params.actuator_E_n_m_per_rad, dtype=np.float64)
        self._decay = np.exp(-self._b * self.dt_s)  # eq (2) over one MuJoCo step, q' held
        self._gain = (1.0 - self._decay) / self._b
        # eq (2)'s exact step of tau over dt, q' held: e^{-B dt}, (1 - e^{-B dt}) / B and E of each joint
        self._decay_gain_back = tuple((float(v[0]), float(v[1])) for v in (self._decay, self._gain, self._e))
        self._bind()
        self._force = np.zeros(6)
        self.reset()

    def _bind(self) -> None:
        """Views into the MjData the loop writes and reads (no attribute lookups per MuJoCo step)."""
        self._qfrc, self._qvel = self.data.qfrc_applied, self.data.qvel

    def __deepcopy__(self, memo: dict[int, Any]) -> MujocoPlant:
        """An independent plant in the same state (its own model too: a stiffness step writes the model)."""
        clone = copy.copy(self)
        clone.model = copy.deepcopy(self.model)
        clone.data = copy.deepcopy(self.data)
        clone.tau = self.tau.copy()
        clone._force = np.zeros(6)
        clone._bind()
        return clone

    def reset(self) -> None:
        """Back to t = 0, at rest in static equilibrium at the initial foot position (as the numba plant)."""
        m, d, p = self.model, self.data, self.params
        mujoco.mj_resetData(m, d)
        self._set_ground_stiffness(p.ground_stiffness_n_per_m)
        q0 = inverse_kinematics(np.asarray(p.initial_foot_position_m), self.geom, float(p.knee_sign))
        sag = p.pad_mass_kg * p.gravity_m_s2 / p.sensor_stiffness_n_per_m
        shank = float(q0[0] + q0[1])  # the pad's slides are along the shank's axes
        d.qpos[HIP], d.qpos[KNEE] = q0
        d.qpos[SENSOR_X], d.qpos[SENSOR_Y] = -sag * math.sin(shank), -sag * math.cos(shank)
        d.qvel[BELT] = p.belt_speed_m_s
        # the torques that hold the leg and the hanging pad still: inverse dynamics at rest (the belt's
        # velocity is not the leg's); the sensor slides need none, their springs carry the pad
        d.qacc[:] = 0.0
        saved = d.qvel[BELT]
        d.qvel[BELT] = 0.0
        mujoco.mj_inverse(m, d)
        self.tau = d.qfrc_inverse[[HIP, KNEE]].copy()
        d.qvel[BELT] = saved
        mujoco.mj_forward(m, d)
        self.tick = 0
        self._slipping = False

    def _set_ground_stiffness(self, stiffness_n_per_m: float) -> None:
        ref_n, damp_n, _, _ = contact_solref(self.params, stiffness_n_per_m)
        self.model.pair_solref[0] = (ref_n, damp_n)

    def _contact(self) -> tuple[bool, bool]:
        """(in contact, friction at the Coulomb limit) of the pad, from MuJoCo's current contact forces."""
        d = self.data
        for c in range(d.ncon):
            if d.contact[c].dist < 0.0 and d.contact[c].efc_address >= 0:
                mujoco.mj_contactForce(self.model, d, c, self._force)
                normal, tangent = self._force[0], math.hypot(self._force[1], self._force[2])
                return True, tangent >= SLIP_CONE_FRACTION * self.params.friction_coefficient * normal > 0.0
        return False, False

    def _wrench(self) -> np.ndarray:
        """The force the sensor's springs exert on the shank tip, in the platform frame (N)."""
        qpos, qvel, p = self.data.qpos, self._qvel, self.params
        k, b = p.sensor_stiffness_n_per_m, p.sensor_damping_n_s_per_m
        fx = k * qpos[SENSOR_X] + b * qvel[SENSOR_X]  # in the shank's frame
        fy = k * qpos[SENSOR_Y] + b * qvel[SENSOR_Y]
        shank = qpos[HIP] + qpos[KNEE]
        c, s = math.cos(shank), math.sin(shank)
        return np.array([c * fx - s * fy, s * fx + c * fy])

    def sample(self) -> SensorSample:
        """Measurements at the current tick, with the numba plant's noise (a function of (noise_seed, tick))."""
        d = self.data
        q = d.qpos[[HIP, KNEE]].copy()
        qd = d.qvel[[HIP, KNEE]].copy()
        wrench = self._wrench()
        rms = self.noise_rms
        if rms[0] != 0.0 or rms[1] != 0.0 or rms[2] != 0.0:
            noise = np.empty(6)
            standard_normals(self.params.noise_seed, self.tick, noise)
            q += rms[0] * noise[0:2]
            qd += rms[1] * noise[2:4]
            wrench += rms[2] * noise[4:6]
        in_contact, _ = self._contact()
        tau = self.tau.copy()
        return SensorSample(
            tick=self.tick,
            q_rad=q,
            qd_rad_s=qd,
            tau_n_m=tau,
            pressure_pa=tau / self.k0sl,
            wrench_raw_n=wrench,
            in_contact=in_contact,
            slipping=in_contact and self._slipping,
            belt_position_m=self.params.belt_speed_m_s * self.tick * self.tick_s,
        )

    def step(self, current_a: np.ndarray) -> SensorSample:
        """Integrate one tick with the valve currents (A) held; returns the next tick's sample."""
        if not np.all(np.isfinite(current_a)):
            raise ValueError(f"valve currents must be finite, got {current_a}")
        p = self.params
        if p.ground_stiffness_step_s > 0.0 and self.tick * self.tick_s >= p.ground_stiffness_step_s:
            self._set_ground_stiffness(p.ground_stiffness_after_step_n_per_m)
        m, d = self.model, self.data
        step, qfrc, qvel = mujoco.mj_step, self._qfrc, self._qvel  # views into d: no lookups in the loop
        (a1, a2), (g1, g2), (e1, e2) = self._decay_gain_back
        c1, c2 = (float(c) for c in current_a)
        drive1, drive2 = p.actuator_G_n_m_per_a_s[0] * c1, p.actuator_G_n_m_per_a_s[1] * c2
        t1, t2, belt = float(self.tau[0]), float(self.tau[1]), p.belt_speed_m_s
        for _ in range(self.substeps):
            qfrc[HIP] = t1
            qfrc[KNEE] = t2
            v1, v2 = qvel[HIP], qvel[KNEE]
            step(m, d)
            t1 = a1 * t1 + g1 * (drive1 - e1 * v1)
            t2 = a2 * t2 + g2 * (drive2 - e2 * v2)
            qvel[BELT] = belt
        self.tau = np.array([t1, t2])
        mujoco.mj_forward(m, d)  # the contacts of the state reached (mj_step's are of its start)
        if not np.all(np.isfinite(d.qpos)):
            raise ValueError(f"the MuJoCo plant diverged at tick {self.tick} (state {d.qpos})")
        self._slipping = self._contact()[1]
        self.tick += 1
        return self.sample()

    def state_summary(self) -> dict[str, Any]:
        """The MuJoCo state in SI units, for a report (q, q', pad slides, belt)."""
        d = self.data
        return {"qpos": d.qpos.tolist(), "qvel": d.qvel.tolist(), "tau_n_m": self.tau.tolist()}
