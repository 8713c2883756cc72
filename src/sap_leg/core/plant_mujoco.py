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
(:func:`sap_leg.core.plant.measure`'s layout, the same noise stream). Each tick's state is forwarded once,
with the actuators' torques applied: its contacts are the sample's, and the tick's first MuJoCo step only
integrates (mj_step would compute the same forward again).
"""

from __future__ import annotations

import copy
import math
from typing import Any

import mujoco
import numpy as np
from numba import njit

from sap_leg.core.config import PlantParams
from sap_leg.core.leg import geometry_from, inverse_kinematics
from sap_leg.core.noise import standard_normals
from sap_leg.core.signals import SensorSample

__all__ = ["MujocoLegs", "MujocoPlant", "belt_xml", "contact_xml", "leg_xml", "mjcf", "option_xml"]

BELT = 4  # the belt's dof in the bench's model (hip, knee, sensor x, sensor y, belt: one dof per joint)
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


def option_xml(params: PlantParams, timestep_s: float) -> str:
    """MuJoCo's options for our plants: implicitfast (the sensor dampers implicit), elliptic cones, Newton
    with the exact constraint-space inertia (the contact's K_e then holds, see the module's doc)."""
    p = params
    return f"""<compiler angle="radian"/>
  <option timestep="{timestep_s!r}" gravity="0 {-p.gravity_m_s2!r} 0" integrator="implicitfast" cone="elliptic"
          solver="Newton" iterations="100" tolerance="{SOLVER_TOLERANCE!r}" impratio="{p.mujoco_friction_impratio!r}">
    <flag diagexact="enable"/>
  </option>"""


def leg_xml(params: PlantParams, prefix: str = "") -> str:
    """A leg's bodies (thigh, shank, pad on its sensor slides), to be placed at its hip: two hinges about z
    from the parent's x axis, as the numba model's q1, q2; names prefixed (``lf_`` ... for the robot)."""
    p = params
    geom = geometry_from(p.link_lengths_m, p.com_fraction, p.gravity_m_s2)
    l1, l2, lc1, lc2 = (float(v) for v in geom[:4])
    (m1, m2), (i1, i2) = p.link_masses_kg, p.link_inertias_kg_m2
    k, b = p.sensor_stiffness_n_per_m, p.sensor_damping_n_s_per_m
    # inertias about the z axis are the paper's; the out-of-plane ones only have to be valid (no dof uses them)
    return f"""<body name="{prefix}thigh">
      <joint name="{prefix}hip" type="hinge" axis="0 0 1"/>
      <inertial pos="{lc1!r} 0 0" mass="{m1!r}" diaginertia="{i1!r} {i1!r} {i1!r}"/>
      <body name="{prefix}shank" pos="{l1!r} 0 0">
        <joint name="{prefix}knee" type="hinge" axis="0 0 1"/>
        <inertial pos="{lc2!r} 0 0" mass="{m2!r}" diaginertia="{i2!r} {i2!r} {i2!r}"/>
        <body name="{prefix}pad" pos="{l2!r} 0 0">
          <joint name="{prefix}sensor_x" type="slide" axis="1 0 0" stiffness="{k!r}" damping="{b!r}"/>
          <joint name="{prefix}sensor_y" type="slide" axis="0 1 0" stiffness="{k!r}" damping="{b!r}"/>
          <inertial pos="0 0 0" mass="{p.pad_mass_kg!r}" diaginertia="1e-9 1e-9 1e-9"/>
          <geom name="{prefix}pad" type="sphere" size="{p.mujoco_pad_radius_m!r}" contype="0" conaffinity="0"/>
        </body>
      </body>
    </body>"""


def belt_xml(params: PlantParams, surface_y_m: float) -> str:
    """The belt: a heavy body on a slide along x (its speed held), its top at ``surface_y_m`` less the pad's
    radius, so a pad's centre touches at ``surface_y_m``."""
    r = params.mujoco_pad_radius_m
    return f"""<body name="belt">
      <joint name="belt" type="slide" axis="1 0 0"/>
      <inertial pos="0 0 0" mass="{BELT_MASS_KG!r}" diaginertia="1 1 1"/>
      <geom name="ground" type="box" size="1000 0.05 0.5" pos="0 {surface_y_m - r - 0.05!r} 0"
            contype="0" conaffinity="0"/>
    </body>"""


def contact_xml(params: PlantParams, pads: list[str]) -> str:
    """One pad-belt pair a pad: K_e, B_e through the direct solref, friction mu with its creep damper."""
    p = params
    d = p.mujoco_contact_impedance
    ref_n, damp_n, ref_f, damp_f = contact_solref(p, p.ground_stiffness_n_per_m)
    mu = p.friction_coefficient
    pairs = "\n".join(
        f"""    <pair geom1="{pad}" geom2="ground" condim="3" friction="{mu!r} {mu!r} 0 0 0"
          solref="{ref_n!r} {damp_n!r}" solreffriction="{ref_f!r} {damp_f!r}" solimp="{d!r} {d!r} 0.001 0.5 2"/>"""
        for pad in pads
    )
    return f"<contact>\n{pairs}\n  </contact>"


def mjcf(params: PlantParams, timestep_s: float) -> str:
    """The MJCF text of the bench: the leg's hip fixed at the origin, its belt at y_e (SI units, radians)."""
    return f"""<mujoco model="sap_leg_bench">
  {option_xml(params, timestep_s)}
  <worldbody>
    {leg_xml(params)}
    {belt_xml(params, params.ground_height_m)}
  </worldbody>
  {contact_xml(params, ["pad"])}
</mujoco>
"""


@njit(cache=True)
def leg_measure(
    qpos: np.ndarray,
    qvel: np.ndarray,
    dofs: np.ndarray,
    tau: np.ndarray,
    sensor: np.ndarray,
    noise_rms: np.ndarray,
    noise_seed: int,
    tick: int,
    out: np.ndarray,
) -> None:
    """A leg's measurements from MuJoCo's state into ``out`` (4 x 2: q (rad), q' (rad/s), wrench (N) in the
    hip's frame, tau (N m)), with the numba plant's noise. ``dofs``: hip, knee, sensor x, sensor y;
    ``sensor``: K_f (N/m), B_f (N s/m)."""
    hip, knee, sx, sy = dofs[0], dofs[1], dofs[2], dofs[3]
    fx = sensor[0] * qpos[sx] + sensor[1] * qvel[sx]  # the springs' force on the tip, in the shank's frame
    fy = sensor[0] * qpos[sy] + sensor[1] * qvel[sy]
    shank = qpos[hip] + qpos[knee]
    c, s = math.cos(shank), math.sin(shank)
    out[0, 0], out[0, 1] = qpos[hip], qpos[knee]
    out[1, 0], out[1, 1] = qvel[hip], qvel[knee]
    out[2, 0], out[2, 1] = c * fx - s * fy, s * fx + c * fy
    out[3, 0], out[3, 1] = tau[0], tau[1]
    if noise_rms[0] != 0.0 or noise_rms[1] != 0.0 or noise_rms[2] != 0.0:
        noise = np.empty(6)
        standard_normals(noise_seed, tick, noise)
        for j in range(2):
            out[0, j] = out[0, j] + noise_rms[0] * noise[j]
            out[1, j] = out[1, j] + noise_rms[1] * noise[2 + j]
            out[2, j] = out[2, j] + noise_rms[2] * noise[4 + j]


@njit(cache=True)
def pad_contacts(
    efc_force: np.ndarray,
    geom1: np.ndarray,
    dist: np.ndarray,
    address: np.ndarray,
    pad_geoms: np.ndarray,
    mu: float,
    in_contact: np.ndarray,
    slipping: np.ndarray,
) -> None:
    """Each pad's contact from MuJoCo's contacts (elliptic cones: the force is efc_force[address:+3] in the
    contact frame, normal first): touching (distance < 0, active) and sliding (friction at the cone's edge)."""
    in_contact[:] = False
    slipping[:] = False
    for c in range(geom1.shape[0]):
        if dist[c] >= 0.0 or address[c] < 0:
            continue
        for leg in range(pad_geoms.shape[0]):
            if geom1[c] == pad_geoms[leg]:
                a = address[c]
                normal, tangent = efc_force[a], math.hypot(efc_force[a + 1], efc_force[a + 2])
                limit = SLIP_CONE_FRACTION * mu * normal
                in_contact[leg] = True
                slipping[leg] = tangent >= limit and limit > 0.0


@njit(cache=True)
def all_finite(x: np.ndarray) -> bool:
    """No NaN and no inf in ``x`` (a one-pass loop: numpy's isfinite and all cost more than a MuJoCo step here)."""
    for v in x:
        if not math.isfinite(v):
            return False
    return True


@njit(cache=True)
def actuator_apply(tau: np.ndarray, qfrc: np.ndarray, qvel: np.ndarray, actuated: np.ndarray, held: np.ndarray) -> None:
    """Before a MuJoCo step: the actuators' torques onto their joints, and the joints' q' held for eq (2)."""
    for j in range(actuated.shape[0]):
        qfrc[actuated[j]] = tau[j]
        held[j] = qvel[actuated[j]]


@njit(cache=True)
def actuator_substep(
    tau: np.ndarray, qd: np.ndarray, drive: np.ndarray, decay: np.ndarray, gain: np.ndarray, back: np.ndarray
) -> None:
    """Eq (2) over one MuJoCo step with q' held, exactly, in place: tau = e^{-B dt} tau + (1 - e^{-B dt}) / B
    (G i - E q')."""
    for j in range(tau.shape[0]):
        tau[j] = decay[j] * tau[j] + gain[j] * (drive[j] - back[j] * qd[j])


class MujocoLegs:
    """Legs of the paper on MuJoCo, each with its actuators (eq 2, ours), sensor pad and pad-belt contact:
    the bench's one leg (:class:`MujocoPlant`) or the robot's four (sap_leg.core.plant_quadruped).

    ``prefixes``: the legs' name prefixes in the model (its joints ``<prefix>hip``, ``knee``, ``sensor_x``,
    ``sensor_y``; its geom ``<prefix>pad``). A leg's measurements are in its hip's frame (its parent body).
    """

    def __init__(self, params: PlantParams, tick_s: float, xml: str, prefixes: list[str]) -> None:
        self.params = params
        self.tick_s = tick_s
        self.substeps = params.integration_substeps
        self.dt_s = tick_s / params.integration_substeps
        self.geom = geometry_from(params.link_lengths_m, params.com_fraction, params.gravity_m_s2)
        self.k0sl = np.asarray(params.torque_per_pressure_m3, dtype=np.float64)
        self.noise_rms = np.array([params.encoder_noise_rad, params.velocity_noise_rad_s, params.force_noise_n])
        self.model = mujoco.MjModel.from_xml_string(xml)
        self.data = mujoco.MjData(self.model)
        m = self.model

        def dof(name: str) -> int:
            return int(m.jnt_dofadr[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, name)])

        # per leg: dof of hip, knee, sensor x, sensor y; the actuated dofs as one vector (hip, knee, hip, ...)
        self.leg_dofs = np.array([[dof(f"{x}{j}") for j in ("hip", "knee", "sensor_x", "sensor_y")] for x in prefixes])
        self._actuated = self.leg_dofs[:, :2].ravel().astype(np.int64)
        self._held_qd = np.zeros(self._actuated.shape[0])  # q' of the actuated joints at a step's start
        self.belt_dof = dof("belt")
        self._pad_geoms = [mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, f"{x}pad") for x in prefixes]
        self._pad_array = np.array(self._pad_geoms, dtype=np.int64)
        self.in_contact = np.zeros(len(prefixes), dtype=np.bool_)  # each pad's, of the state reached
        self.slipping = np.zeros(len(prefixes), dtype=np.bool_)
        self._sensor = np.array([params.sensor_stiffness_n_per_m, params.sensor_damping_n_s_per_m])
        self._measured = np.empty((4, 2))
        b = np.asarray(params.actuator_B_per_s, dtype=np.float64)
        n = len(prefixes)
        self._decay = np.tile(np.exp(-b * self.dt_s), n)  # eq (2)'s exact step over dt with q' held
        self._gain = np.tile((1.0 - np.exp(-b * self.dt_s)) / b, n)
        self._g = np.tile(np.asarray(params.actuator_G_n_m_per_a_s, dtype=np.float64), n)
        self._e = np.tile(np.asarray(params.actuator_E_n_m_per_rad, dtype=np.float64), n)
        self.belt_start_s = 0.0  # the belt runs from t = 0 (the robot's treadmill starts once it stands)
        self._bind()

    def belt_position_at(self, tick: int) -> float:
        """How far the belt has run (m) at ``tick``: from belt_start_s on."""
        return self.params.belt_speed_m_s * max(0.0, tick * self.tick_s - self.belt_start_s)

    def belt_speed_at(self, tick: int) -> float:
        """The belt's speed (m/s) during the tick from ``tick``."""
        return self.params.belt_speed_m_s if tick * self.tick_s >= self.belt_start_s - 1e-12 else 0.0

    def _bind(self) -> None:
        """Views into the MjData the loop writes and reads (no attribute lookups per MuJoCo step)."""
        self._qfrc, self._qvel = self.data.qfrc_applied, self.data.qvel

    def __deepcopy__(self, memo: dict[int, Any]) -> MujocoLegs:
        """An independent plant in the same state (its own model too: a stiffness step writes the model)."""
        clone = copy.copy(self)
        clone.model = copy.deepcopy(self.model)
        clone.data = copy.deepcopy(self.data)
        clone.tau = self.tau.copy()
        clone.in_contact, clone.slipping = self.in_contact.copy(), self.slipping.copy()
        clone._held_qd = self._held_qd.copy()
        clone._measured = np.empty((4, 2))
        clone._bind()
        return clone

    def _start(self) -> None:
        """After the subclass placed the bodies: the torques that hold them still (inverse dynamics at rest,
        the belt's velocity aside; the sensor slides need none, their springs carry the pads)."""
        m, d, p = self.model, self.data, self.params
        self._set_ground_stiffness(p.ground_stiffness_n_per_m)
        d.qvel[:] = 0.0
        d.qacc[:] = 0.0
        mujoco.mj_inverse(m, d)
        self.tau = d.qfrc_inverse[self._actuated].copy()
        d.qvel[self.belt_dof] = self.belt_speed_at(0)
        self._forward()
        self.tick = 0

    def place_leg(self, leg: int, foot_m: np.ndarray) -> None:
        """Put leg ``leg`` in the posture of its tip at ``foot_m`` (its hip's frame), the pad hanging under it."""
        p, d = self.params, self.data
        q0 = inverse_kinematics(np.asarray(foot_m, dtype=np.float64), self.geom, float(p.knee_sign))
        sag = p.pad_mass_kg * p.gravity_m_s2 / p.sensor_stiffness_n_per_m
        shank = float(q0[0] + q0[1])  # the pad's slides are along the shank's axes
        hip, knee, sx, sy = self.leg_dofs[leg]
        d.qpos[hip], d.qpos[knee] = q0
        d.qpos[sx], d.qpos[sy] = -sag * math.sin(shank), -sag * math.cos(shank)

    def _set_ground_stiffness(self, stiffness_n_per_m: float) -> bool:
        """Set the contacts' stiffness; whether it changed."""
        ref_n, damp_n, _, _ = contact_solref(self.params, stiffness_n_per_m)
        changed = bool(np.any(self.model.pair_solref[:, 0] != ref_n) or np.any(self.model.pair_solref[:, 1] != damp_n))
        self.model.pair_solref[:, 0], self.model.pair_solref[:, 1] = ref_n, damp_n
        return changed

    def _read_contacts(self) -> None:
        """Each pad's contact from MuJoCo's current contacts (after mj_forward): :func:`pad_contacts`."""
        d, c = self.data, self.data.contact
        pad_contacts(
            d.efc_force,
            c.geom1,
            c.dist,
            c.efc_address,
            self._pad_array,
            self.params.friction_coefficient,
            self.in_contact,
            self.slipping,
        )

    def leg_sample(self, leg: int) -> SensorSample:
        """Leg ``leg``'s measurements at the current tick, with the numba plant's noise (a function of
        (noise_seed, tick): the same on every leg)."""
        out = self._measured
        leg_measure(
            self.data.qpos,
            self._qvel,
            self.leg_dofs[leg],
            self.tau[2 * leg : 2 * leg + 2],
            self._sensor,
            self.noise_rms,
            self.params.noise_seed,
            self.tick,
            out,
        )
        tau = out[3].copy()
        return SensorSample(
            tick=self.tick,
            q_rad=out[0].copy(),
            qd_rad_s=out[1].copy(),
            tau_n_m=tau,
            pressure_pa=tau / self.k0sl,
            wrench_raw_n=out[2].copy(),
            in_contact=bool(self.in_contact[leg]),
            slipping=bool(self.slipping[leg]),
            belt_position_m=self.belt_position_at(self.tick),
        )

    def step_legs(self, currents_a: np.ndarray) -> None:
        """Integrate one tick with every leg's valve currents held (A, shape (legs, 2))."""
        currents = np.asarray(currents_a, dtype=np.float64).ravel()
        if not all_finite(currents):
            raise ValueError(f"valve currents must be finite, got {currents_a}")
        p = self.params
        m, d = self.model, self.data
        step, qfrc, qvel, actuated, held = mujoco.mj_step, self._qfrc, self._qvel, self._actuated, self._held_qd
        # the state of this tick is forwarded already, with the actuators' torques applied (:meth:`_forward`):
        # the first MuJoCo step only integrates, unless the contact's stiffness changes now (its impedance
        # comes with the positions' stage)
        fresh = True
        if p.ground_stiffness_step_s > 0.0 and self.tick * self.tick_s >= p.ground_stiffness_step_s:
            fresh = not self._set_ground_stiffness(p.ground_stiffness_after_step_n_per_m)
        drive = self._g * currents
        tau, belt, belt_dof = self.tau, self.belt_speed_at(self.tick), self.belt_dof
        for i in range(self.substeps):
            if i == 0 and fresh:  # mj_step of the forwarded state: its mj_forward is done (the same numbers)
                mujoco.mj_checkAcc(m, d)
                mujoco.mj_implicit(m, d)
            else:
                actuator_apply(tau, qfrc, qvel, actuated, held)
                step(m, d)
            actuator_substep(tau, held, drive, self._decay, self._gain, self._e)
            qvel[belt_dof] = belt
        self._forward()
        if not all_finite(d.qpos):
            raise ValueError(f"the MuJoCo plant diverged at tick {self.tick} (state {d.qpos})")
        self.tick += 1

    def _forward(self) -> None:
        """The state reached, forwarded with the actuators' torques applied (the forces of its first MuJoCo
        step), and each pad's contact read from it (the next sample's)."""
        actuator_apply(self.tau, self._qfrc, self._qvel, self._actuated, self._held_qd)
        mujoco.mj_forward(self.model, self.data)
        self._read_contacts()


class MujocoPlant(MujocoLegs):
    """The bench's leg on MuJoCo; the interface of :class:`sap_leg.core.plant.Plant` (reset, sample, step)."""

    def __init__(self, params: PlantParams, tick_s: float) -> None:
        super().__init__(params, tick_s, mjcf(params, tick_s / params.integration_substeps), [""])
        self.reset()

    def reset(self) -> None:
        """Back to t = 0, at rest in static equilibrium at the initial foot position (as the numba plant)."""
        mujoco.mj_resetData(self.model, self.data)
        self.place_leg(0, np.asarray(self.params.initial_foot_position_m))
        self._start()

    def sample(self) -> SensorSample:
        """Measurements at the current tick (the numba plant's noise stream)."""
        return self.leg_sample(0)

    def step(self, current_a: np.ndarray) -> SensorSample:
        """Integrate one tick with the valve currents (A) held; returns the next tick's sample."""
        self.step_legs(np.asarray(current_a, dtype=np.float64).reshape(1, 2))
        return self.sample()
