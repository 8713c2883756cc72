"""The quadruped's plant on MuJoCo: a trunk carrying four of the paper's legs on the paper's belt.

Planar, as the SAP's legs move in the sagittal plane: the trunk slides in height and turns in pitch (its x
is held by a boom, as a legged robot on a treadmill); each leg is the bench's leg (sap_leg.core.plant_mujoco:
the same links, actuators, sensor pad and contact, from the leg scenario's plant block) at its hip on the
trunk. The belt's surface is at y = 0; a leg's measurements are in its hip's frame (the trunk's), so each
leg's controller and coordinator see what they see on the bench, with the ground at -trunk height.
"""

from __future__ import annotations

import math

import mujoco
import numpy as np
from numba import njit

from sap_leg.core.config.robot import LEGS, RobotParams
from sap_leg.core.config import PlantParams
from sap_leg.core.plant_mujoco import MujocoLegs, belt_xml, contact_xml, leg_xml, option_xml
from sap_leg.core.robot_description import TRUNK_SIZE_M
from sap_leg.core.signals import SensorSample

__all__ = [
    "BodyState",
    "QuadrupedPlant",
    "body_of_odometry",
    "measured_body",
    "odometry_of_body",
    "pitch_of_quaternion",
    "pitch_quaternion",
    "quadruped_mjcf",
]

TRUNK_Y, TRUNK_PITCH = 0, 1  # the trunk's dofs
START_CLEARANCE_M = 0.001  # the pads start 1 mm above the belt: the robot is set down, not dropped
TRUNK_HALF_SIZE_M = (TRUNK_SIZE_M[0] / 2, TRUNK_SIZE_M[1] / 2)  # the plate of core.robot_description, for pictures only


def quadruped_mjcf(plant: PlantParams, robot: RobotParams, timestep_s: float) -> str:
    """The MJCF text of the robot (SI units, radians): trunk, four legs named lf_, rf_, lh_, rh_, the belt."""
    legs = "\n".join(
        f'<body name="{leg}_hip" pos="{x!r} 0 0">{leg_xml(plant, f"{leg}_")}</body>'
        for leg, x in zip(LEGS, robot.hip_x_m)
    )
    i = robot.trunk_pitch_inertia_kg_m2
    return f"""<mujoco model="sap_quadruped">
  {option_xml(plant, timestep_s)}
  <worldbody>
    <body name="trunk" pos="0 {robot.trunk_height_m!r} 0">
      <joint name="trunk_y" type="slide" axis="0 1 0"/>
      <joint name="trunk_pitch" type="hinge" axis="0 0 1"/>
      <inertial pos="0 0 0" mass="{robot.trunk_mass_kg!r}" diaginertia="{i!r} {i!r} {i!r}"/>
      <geom name="trunk" type="box" size="{TRUNK_HALF_SIZE_M[0]!r} {TRUNK_HALF_SIZE_M[1]!r} 0.05" contype="0"
            conaffinity="0" mass="0"/>
      {legs}
    </body>
    {belt_xml(plant, 0.0)}
  </worldbody>
  {contact_xml(plant, [f"{leg}_pad" for leg in LEGS])}
</mujoco>
"""


@njit(cache=True)
def pitch_quaternion(pitch_rad: float) -> tuple[float, float]:
    """The trunk's orientation as odometry gives it (REP 103: x forward, y left, z up): (y, w) of the
    quaternion of a nose-up pitch, a turn of -pitch about y (x and z are 0)."""
    return math.sin(-0.5 * pitch_rad), math.cos(-0.5 * pitch_rad)


@njit(cache=True)
def pitch_of_quaternion(y: float, w: float) -> float:
    """The nose-up pitch (rad) of an orientation about y only: the inverse of :func:`pitch_quaternion`."""
    return -2.0 * math.atan2(y, w)


@njit(cache=True)
def odometry_of_body(
    height_m: float, pitch_rad: float, height_rate_m_s: float, pitch_rate_rad_s: float
) -> tuple[float, float, float, float, float, float]:
    """The trunk's state as nav_msgs/Odometry carries it (odom -> base_link, REP 103 and 105): position z,
    the orientation's (y, w), and the twist in base_link: linear x and z (the world's vertical speed
    turned into the trunk's frame) and angular y (a nose-up pitch rate is a negative turn about y)."""
    y, w = pitch_quaternion(pitch_rad)
    # R(q) for q = (0, y, 0, w): [[1 - 2y^2, 0, 2wy], [0, 1, 0], [-2wy, 0, 1 - 2y^2]]; v_base = R^T (0, 0, vz)
    return height_m, y, w, -2.0 * w * y * height_rate_m_s, (1.0 - 2.0 * y * y) * height_rate_m_s, -pitch_rate_rad_s


@njit(cache=True)
def body_of_odometry(
    z_m: float, y: float, w: float, vx_m_s: float, vz_m_s: float, wy_rad_s: float
) -> tuple[float, float, float, float]:
    """The inverse of :func:`odometry_of_body`: height (m), pitch (rad), height rate (m/s), pitch rate (rad/s)."""
    return z_m, pitch_of_quaternion(y, w), -2.0 * w * y * vx_m_s + (1.0 - 2.0 * y * y) * vz_m_s, -wy_rad_s


@njit(cache=True)
def measured_body(
    height_m: float, pitch_rad: float, height_rate_m_s: float, pitch_rate_rad_s: float
) -> tuple[float, float, float, float]:
    """The body the body level reads: the true state through the odometry and back (the pitch through its
    quaternion, the vertical speed through the trunk's frame), the same last bits in process and on the
    graph (/sap/body/odometry)."""
    z, y, w, vx, vz, wy = odometry_of_body(height_m, pitch_rad, height_rate_m_s, pitch_rate_rad_s)
    return body_of_odometry(z, y, w, vx, vz, wy)


class BodyState:
    """The trunk's height above the belt (m), pitch (rad, nose up > 0) and their rates at one tick."""

    __slots__ = ("height_m", "pitch_rad", "height_rate_m_s", "pitch_rate_rad_s")

    def __init__(self, height_m: float, pitch_rad: float, height_rate_m_s: float, pitch_rate_rad_s: float) -> None:
        self.height_m, self.pitch_rad = height_m, pitch_rad
        self.height_rate_m_s, self.pitch_rate_rad_s = height_rate_m_s, pitch_rate_rad_s

    def measured(self) -> BodyState:
        """The body as its odometry tells it (:func:`measured_body`)."""
        return BodyState(*measured_body(self.height_m, self.pitch_rad, self.height_rate_m_s, self.pitch_rate_rad_s))

    def odometry(self) -> tuple[float, float, float, float, float, float]:
        """:func:`odometry_of_body` of this state."""
        return odometry_of_body(self.height_m, self.pitch_rad, self.height_rate_m_s, self.pitch_rate_rad_s)


class QuadrupedPlant(MujocoLegs):
    """``samples()`` (one SensorSample a leg, LF, RF, LH, RH), ``body()``, ``step(currents (4, 2))``."""

    def __init__(self, plant: PlantParams, robot: RobotParams, tick_s: float, feet_m: np.ndarray) -> None:
        """``feet_m``: each leg's foot tip at t = 0 in its hip's frame (m, shape (4, 2)); the trunk is set
        so that the lowest pad is START_CLEARANCE_M above the belt, level."""
        self.robot = robot
        self._feet = np.asarray(feet_m, dtype=np.float64)
        xml = quadruped_mjcf(plant, robot, tick_s / plant.integration_substeps)
        super().__init__(plant, tick_s, xml, [f"{leg}_" for leg in LEGS])
        # the treadmill starts once the robot stands: a belt running under feet that stand still would drag
        # them back, and the boom would turn that into a pitching moment
        self.belt_start_s = robot.initial_phase_s
        self.reset()

    def reset(self) -> None:
        mujoco.mj_resetData(self.model, self.data)
        p = self.params
        sag = p.pad_mass_kg * p.gravity_m_s2 / p.sensor_stiffness_n_per_m
        for leg in range(len(LEGS)):
            self.place_leg(leg, self._feet[leg])
        lowest = float(np.min(self._feet[:, 1])) - sag  # the lowest pad centre below the hips
        # the trunk body sits at trunk_height_m; its slide makes up the difference to the start height
        self.data.qpos[TRUNK_Y] = START_CLEARANCE_M - lowest - self.robot.trunk_height_m
        self._start()

    def samples(self) -> list[SensorSample]:
        return [self.leg_sample(leg) for leg in range(len(LEGS))]

    def body(self) -> BodyState:
        d = self.data
        return BodyState(
            self.robot.trunk_height_m + float(d.qpos[TRUNK_Y]),
            float(d.qpos[TRUNK_PITCH]),
            float(d.qvel[TRUNK_Y]),
            float(d.qvel[TRUNK_PITCH]),
        )

    def step(self, currents_a: np.ndarray) -> list[SensorSample]:
        """Integrate one tick with every leg's currents (A, shape (4, 2)) held; the next tick's samples."""
        self.step_legs(currents_a)
        return self.samples()

    def frame(self) -> np.ndarray:
        """:meth:`points` as one vector: the trunk's ends, then each leg's hip, knee and pad (x, y), world (m)."""
        points = self.points()
        return np.concatenate([points["trunk"].ravel()] + [points[leg].ravel() for leg in LEGS])

    def points(self) -> dict[str, np.ndarray]:
        """Where the trunk's ends, each hip, knee, foot tip and pad are (world frame, m): a stick figure."""
        d = self.data
        pitch = float(d.qpos[TRUNK_PITCH])
        c, s = math.cos(pitch), math.sin(pitch)
        centre = np.array([0.0, self.body().height_m])
        half = TRUNK_HALF_SIZE_M[0]
        out = {"trunk": np.array([centre + half * np.array([-c, -s]), centre + half * np.array([c, s])])}
        m = self.model
        for leg in LEGS:
            ids = [mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, f"{leg}_{b}") for b in ("thigh", "shank", "pad")]
            out[leg] = np.array([d.xpos[b][:2] for b in ids])
        return out
