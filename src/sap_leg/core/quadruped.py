"""The quadruped in process: Fig. 6's coordinator level for four legs, and the robot's reference run.

The body level (:class:`BodyLevel`) is the robot's coordinator: the gait (each leg's place in the cycle,
sap_leg.core.config.robot.GAIT_OFFSETS), one trajectory generator and stage II estimator per leg (the
paper's :class:`~sap_leg.core.coordinator.Coordinator`, unchanged but for where its contact force
reference comes from) and the stance legs' force references: the robot's weight, plus a PD on the trunk's
height and pitch, shared among the legs on the belt,

    F = W A^T (A W A^T)^-1 [W_g + K_h (h* - h) - B_h h',  -K_p theta - B_p theta' - K_i int theta],
    A = [1 ...; x_i ...],

the least sum of F_i^2 / w_i that carries the body (w_i: a leg's stance weight, 1 in stance, ramped over
``load_ramp_s`` after touchdown and before lift-off, 0 in swing; x_i: its foot along the trunk). Each leg
keeps its own stage I controller and valve loop, the bench's. The body level reads the trunk as its
odometry gives it (/sap/body/odometry on the graph): the pitch through the orientation's quaternion, the
vertical speed through the trunk's frame (sap_leg.core.plant_quadruped.measured_body), in process as on
the graph. :func:`simulate_quadruped` steps the robot
on one schedule (sap_leg.core.schedule), as the reference run steps the bench. A robot scenario's faults
(sap_leg.core.config.robot.RobotFault) stop one leg's controller or valve loop for a window, and that leg's
watchdogs act as the bench's reference run's do (sap_leg.core.reference_run): that leg alone goes to its safe
state. The body level's support (:func:`support_kernel`) finds a leg that does not carry its share (a limp
one), takes the share off it and has the other leg at its hip stand in (it lands, or stays, on the belt)
until that leg carries again; a leg off its gait steps back onto its contact line (a catch-up). In a nominal
run it never acts: the references are the same, bit for bit.
"""

from __future__ import annotations

import dataclasses
import math
import time
from dataclasses import dataclass
from typing import Any

import numpy as np
from numba import njit

from sap_leg.core.config import FAULT_BLOCKS, CoordinatorParams, PlantParams
from sap_leg.core.config.robot import GAIT_OFFSETS, LEGS, RobotParams, RobotScenario
from sap_leg.core.coordinator import (
    C_L1,
    C_L2,
    C_PAD_WEIGHT,
    C_T0,
    S_FORCE_DY,
    S_FORCE_Y,
    S_HOLD,
    S_HOLD_ASKED,
    S_HOLD_T0,
    S_RECOVERING,
    Coordinator,
    coordinator_kernel,
    gait_phase,
)
from sap_leg.core.gait import cycloid_kernel, phase_kernel
from sap_leg.core.impedance import ImpedanceController, controller_kernel, tare_by_weight
from sap_leg.core.leg import fk_scalar
from sap_leg.core.metrics import flag_spans, scenario_metrics
from sap_leg.core.plant_mujoco import leg_measure
from sap_leg.core.plant_quadruped import BodyState, QuadrupedPlant, measured_body
from sap_leg.core.reference_run import (
    _CONTROLLER,
    _NEVER,
    _RESTARTING,
    _RUNNING,
    _VALVE,
    FaultGate,
    FaultWindows,
    _fault_at,
    _stale,
)
from sap_leg.core.reference_run import write_trace_row
from sap_leg.core.schedule import Schedule
from sap_leg.core.signals import (
    GroundEstimate,
    ParameterEstimate,
    Phase,
    Reference,
    SensorSample,
    TorqueCommand,
    ValveCommand,
)
from sap_leg.core.trace import TRACE_WIDTH, TraceRecorder, trace_from_matrix
from sap_leg.core.valve_loop import ValveLoop, _valve_kernel, torque_from_pressure
from sap_leg.core.wiring import ROBOT_GRAPH

__all__ = [
    "BodyLevel",
    "HIP_PARTNER",
    "allocate_kernel",
    "support_kernel",
    "support_limits",
    "support_state",
    "gait_starts",
    "weight_of",
    "stance_weights_kernel",
    "QuadrupedResult",
    "leg_starts",
    "quadruped_metrics",
    "robot_weight_n",
    "simulate_quadruped",
    "simulate_quadruped_blocks",
]


_CONTACT = Phase.CONTACT  # an int numba can freeze
_INITIAL = Phase.INITIAL
BODY_SETTLE_S = 1.0  # s: the body's metrics start after the first second (the robot is set down on its feet)


def robot_weight_n(scenario: RobotScenario) -> float:
    """The whole robot's weight (N): trunk, and each leg's links and pad."""
    return weight_of(scenario.leg.plant, scenario.robot)


def weight_of(p: PlantParams, robot: RobotParams) -> float:
    """:func:`robot_weight_n` from the leg's plant block and the robot's block (N)."""
    leg = sum(p.link_masses_kg) + p.pad_mass_kg
    return (robot.trunk_mass_kg + len(LEGS) * leg) * p.gravity_m_s2


def leg_starts(scenario: RobotScenario) -> list[tuple[float, float]]:
    """Each leg's (gait offset (s), foot x at the end of phase (a) (m)): where its gait puts its foot when
    it enters the cycle that far in, so it stands there in phase (a) and the gait goes on from it."""
    return gait_starts(scenario.robot, scenario.leg.coordinator)


def gait_starts(r: RobotParams, c: CoordinatorParams) -> list[tuple[float, float]]:
    """:func:`leg_starts` from the robot's block and the legs' coordinator block."""
    out = []
    for fraction in GAIT_OFFSETS[r.gait]:
        offset = fraction * r.cycle_s
        if offset <= r.swing_s:  # in its swing: on the cycloid, tau s after lift-off
            ref = np.empty((3, 2))
            cycloid_kernel(c.step_length_m, c.swing_s, c.swing_start_x_m, 0.0, offset, ref)
            x = float(ref[0, 0])
        else:  # in its contact: following the belt back from touchdown, eq (33)
            x = c.swing_start_x_m + c.step_length_m - c.step_length_m / c.contact_s * (offset - r.swing_s)
        out.append((offset, x))
    return out


@njit(cache=True)
def _smoothstep(x: float) -> float:
    x = min(max(x, 0.0), 1.0)
    return x * x * (3.0 - 2.0 * x)


@njit(cache=True)
def stance_weights_kernel(t_s: float, offsets: np.ndarray, gait: np.ndarray, out: np.ndarray) -> None:
    """Each leg's share weight at ``t_s`` into ``out``: 1 standing in phase (a), 0 in swing, in contact
    ramped (smoothstep) over the load ramp after touchdown and before lift-off. ``gait``: initial phase,
    swing, contact, load ramp (s); ``offsets``: each leg's place in the cycle (s)."""
    t0, swing, contact, ramp = gait[0], gait[1], gait[2], gait[3]
    for leg in range(offsets.shape[0]):
        if t_s < t0:
            out[leg] = 1.0
            continue
        phase, _, start = phase_kernel(t_s + offsets[leg], t0, swing, contact)
        if phase != _CONTACT:
            out[leg] = 0.0
            continue
        tau = t_s + offsets[leg] - start
        if ramp <= 0.0:
            out[leg] = 1.0
        else:
            out[leg] = min(_smoothstep(tau / ramp), _smoothstep((contact - tau) / ramp))


@njit(cache=True)
def allocate_kernel(w: np.ndarray, x: np.ndarray, lift_n: float, moment_n_m: float, out: np.ndarray) -> None:
    """F = W A^T (A W A^T)^+ [lift, moment], A = [1 ...; x_i ...], clipped at 0 (a foot only pushes), into
    ``out``: the least sum of F_i^2 / w_i with sum F_i = lift and sum x_i F_i = moment. The 2 x 2 pseudo-
    inverse: the inverse, or, when the stance legs stand at one x (rank 1), M / trace(M)^2."""
    m00 = m01 = m11 = 0.0
    for i in range(w.shape[0]):
        m00 += w[i]
        m01 += w[i] * x[i]
        m11 += w[i] * x[i] * x[i]
    det = m00 * m11 - m01 * m01
    if det > 1e-9 * m00 * m11 and det > 0.0:
        p00, p01, p11 = m11 / det, -m01 / det, m00 / det
    else:
        trace = m00 + m11
        scale = 1.0 / (trace * trace) if trace > 0.0 else 0.0
        p00, p01, p11 = m00 * scale, m01 * scale, m11 * scale
    y0 = p00 * lift_n + p01 * moment_n_m
    y1 = p01 * lift_n + p11 * moment_n_m
    for i in range(w.shape[0]):
        out[i] = max(w[i] * (y0 + x[i] * y1), 0.0)


# a leg's support state (support_kernel): does not carry (0/1), control ticks of shortfall so far, on its
# gait's contact at the last control tick (0/1), its hold began on the belt (1) or in the air (0), its
# share weight at the last control tick, when it was last found not to carry (s), control ticks it has
# followed its share at full weight in a row, in a recovery step at the last control tick (0/1), when it
# last landed from one (s)
SUP_OUT, SUP_SHORT, SUP_ON, SUP_FROM_BELT, SUP_W, SUP_T_OUT, SUP_OK, SUP_REC, SUP_T_BACK = range(9)
SUP_SIZE = 9
HIP_PARTNER = np.array([LEGS.index(x) for x in ("rf", "lf", "rh", "lh")], dtype=np.int64)
"""Each leg's other leg at its hip (LF-RF, LH-RH): in the sagittal plane the two stand at the same x."""
L_FORCE, L_RATIO, L_PERIODS, L_LANDING, L_PROBE = range(5)
"""support_limits' entries."""
_LONG_AGO_S = -1.0e9


def support_limits(r: RobotParams, control_period_s: float) -> np.ndarray:
    """:func:`support_kernel`'s limits (L_*): the least share judged (N), the fraction of it carried under
    which a leg does not carry, for how many control periods (limp_detect_s, rounded up), the landing (s),
    how often a leg that does not carry is given its share again to try (s)."""
    periods = math.ceil(r.limp_detect_s / control_period_s - 1e-9)
    return np.array([r.limp_force_n, r.limp_force_ratio, float(max(periods, 1)), r.landing_s, r.limp_probe_s])


def support_state(legs: int) -> np.ndarray:
    """:func:`support_kernel`'s state at the start of a run: every leg carries, standing (phase (a))."""
    support = np.zeros((legs, SUP_SIZE))
    support[:, SUP_ON] = 1.0
    support[:, SUP_T_OUT] = support[:, SUP_T_BACK] = _LONG_AGO_S
    return support


@njit(cache=True)
def support_kernel(
    t_s: float,
    gait_w: np.ndarray,
    shares_n: np.ndarray,
    wrench_raw_n: np.ndarray,
    coord_c: np.ndarray,
    coord_state: np.ndarray,
    support: np.ndarray,
    limits: np.ndarray,
    out: np.ndarray,
) -> None:
    """The body level's support, once a control tick before the allocation: which legs carry, which stand
    in for them, and each leg's share weight into ``out``.

    - From the end of phase (a) (the robot set down on its feet), a leg at full weight whose share
      (``shares_n``, the last allocation) is at least L_FORCE and which carries (its tared normal force) less
      than L_RATIO of it for L_PERIODS control periods does not carry (a stopped valve loop or controller
      leaves it limp): its weight is 0. It is given its share again at its next touchdown on its gait (from a
      swing or a recovery step) and, while it stands on its gait's contact, every L_PROBE s; each time the
      same test judges it. It stands in for no other leg.
    - While a leg does not carry, or is off its gait in a recovery step, the other leg at its hip
      (:data:`HIP_PARTNER`: in the sagittal plane they stand at one x) is asked to hold
      (sap_leg.core.coordinator: it stays on the belt, or lands where it is, instead of lifting off) and
      carries with weight 1 (ramped over the landing, L_LANDING s, when it lands from the air). It is let go
      once that leg stands on its gait's contact at full weight and has followed its share (within
      (1 - L_RATIO) / 2 of it: a limp leg's held pressure may push more than L_RATIO of a small share, but does
      not follow it; a share under L_FORCE counts for a leg that has stepped back onto its gait since it was
      last found not to carry) for L_PERIODS control periods; it then steps back onto its own gait's contact
      line (a catch-up, sap_leg.core.coordinator.recovery_plan).
    - A leg in a recovery step is in the air (its force reference is zero): its weight is 0; from its landing
      its weight ramps up over L_LANDING (no faster than the gait's own).

    In a run where every leg carries and none leaves its gait, nothing here acts: ``out`` is ``gait_w``.

    Args:
        t_s: graph time (s).
        gait_w: the gait's share weights (stance_weights_kernel).
        shares_n: the last allocation (N); zeros before the first.
        wrench_raw_n: each leg's raw force reading (N), legs x 2.
        coord_c, coord_state: the legs' coordinators (sap_leg.core.coordinator), legs x C_SIZE and S_SIZE;
            each state's S_HOLD_ASKED is set here.
        support: legs x SUP_SIZE (SUP_*, :func:`support_state` at the start), updated in place.
        limits: :func:`support_limits`.
        out: the share weights, legs.
    """
    n = gait_w.shape[0]
    for i in range(n):
        c, st = coord_c[i], coord_state[i]
        phase, _, _ = gait_phase(t_s, c)  # standing in phase (a) counts as on its contact
        on = (phase == _CONTACT or phase == _INITIAL) and st[S_RECOVERING] == 0.0 and st[S_HOLD] == 0.0
        landed = on and support[i, SUP_ON] == 0.0
        if landed and support[i, SUP_REC] != 0.0:
            support[i, SUP_T_BACK] = t_s
        if support[i, SUP_OUT] != 0.0 and on:
            if landed or t_s - support[i, SUP_T_OUT] >= limits[L_PROBE] - 1e-9:  # its share again, to try
                support[i, SUP_OUT], support[i, SUP_SHORT] = 0.0, 0.0
        if st[S_HOLD] == 0.0:
            support[i, SUP_FROM_BELT] = support[i, SUP_ON]  # where a hold that begins at this tick begins
        support[i, SUP_ON] = 1.0 if on else 0.0
        support[i, SUP_REC] = st[S_RECOVERING]
        loaded = support[i, SUP_W] >= 1.0 - 1e-9  # a leg landing or loading is not judged by its share yet
        carried = tare_by_weight(wrench_raw_n[i], c[C_PAD_WEIGHT])[1]  # as the coordinator tares it
        settled = t_s >= c[C_T0]  # phase (a) sets the robot down on its feet: no leg carries its share yet
        judged = support[i, SUP_OUT] == 0.0 and settled and loaded and shares_n[i] >= limits[L_FORCE]
        if judged and carried < limits[L_RATIO] * shares_n[i]:
            support[i, SUP_SHORT] += 1.0
            if support[i, SUP_SHORT] >= limits[L_PERIODS]:
                support[i, SUP_OUT], support[i, SUP_T_OUT] = 1.0, t_s
        else:
            support[i, SUP_SHORT] = 0.0
        follows = judged and abs(carried - shares_n[i]) <= 0.5 * (1.0 - limits[L_RATIO]) * shares_n[i]
        # a share too small to judge proves nothing, but a leg that stepped back onto its gait under control
        # since it was last found not to carry (its step would have been re-planned otherwise) may count it
        stepped_back = support[i, SUP_T_BACK] > support[i, SUP_T_OUT]
        small = support[i, SUP_OUT] == 0.0 and settled and loaded and shares_n[i] < limits[L_FORCE] and stepped_back
        support[i, SUP_OK] = support[i, SUP_OK] + 1.0 if follows or small else 0.0
    for i in range(n):
        p, st = HIP_PARTNER[i], coord_state[i]
        partner_out = support[p, SUP_OUT] != 0.0 or coord_state[p, S_RECOVERING] != 0.0
        partner_back = (
            not partner_out
            and support[p, SUP_ON] != 0.0
            and gait_w[p] >= 1.0 - 1e-9
            and support[p, SUP_OK] >= limits[L_PERIODS]
        )
        holding = st[S_HOLD] != 0.0
        asked = support[i, SUP_OUT] == 0.0 and (partner_out or (holding and not partner_back))
        st[S_HOLD_ASKED] = 1.0 if asked else 0.0
        if support[i, SUP_OUT] != 0.0 or st[S_RECOVERING] != 0.0:
            out[i] = 0.0
        elif not asked:
            out[i] = min(gait_w[i], _smoothstep((t_s - support[i, SUP_T_BACK]) / limits[L_LANDING]))
        elif holding and support[i, SUP_FROM_BELT] == 0.0:
            out[i] = _smoothstep((t_s - st[S_HOLD_T0]) / limits[L_LANDING])
        elif holding or support[i, SUP_ON] != 0.0 or support[i, SUP_FROM_BELT] != 0.0:
            out[i] = 1.0  # it stays loaded while the other leg at its hip does not carry
        else:
            out[i] = 0.0  # in the air: its hold (a landing) begins at this tick
        support[i, SUP_W] = out[i]


class BodyLevel:
    """``step(samples, body) -> [(Reference, GroundEstimate) a leg]`` once per control period."""

    def __init__(
        self,
        robot: RobotParams,
        coordinator: CoordinatorParams,
        weight_n: float,
        schedule: Schedule,
        reentry_gap_s: float = math.inf,
    ) -> None:
        """The body level of a robot (``robot``) whose legs' coordinators run ``coordinator``, carrying
        ``weight_n`` (N: :func:`weight_of`), on ``schedule``. ``reentry_gap_s``: a gap in its runs longer
        than this (s) means it was stopped, and each leg re-enters from its measured foot, as the bench's
        coordinator does (the gait coordinator node's inputs' longest watchdog timeout,
        sap_leg.core.wiring; infinite: never, a level stepped by hand at any ticks)."""
        self.robot = r = robot
        c = coordinator
        self.weight_n = weight_n
        self.tick_s = schedule.tick_s
        self.coordinators = []
        self.starts = gait_starts(r, c)
        for offset, x in self.starts:
            params = dataclasses.replace(c, initial_foot_position_m=(x, -r.trunk_height_m))
            self.coordinators.append(
                Coordinator(
                    params,
                    schedule.control_period_s,
                    schedule.tick_s,
                    reentry_gap_s,
                    external_force=True,
                    gait_offset_s=offset,
                    phase_a_end_x_m=x,
                    catch_up=r.catch_up_factor,
                    landing_s=r.landing_s,
                )
            )
        self.offsets = np.array([offset for offset, _ in self.starts])
        self.gait = np.array([r.initial_phase_s, r.swing_s, r.contact_s, r.load_ramp_s])
        self._last_forces: np.ndarray | None = None
        self._pitch_integral = 0.0  # rad s
        self._h = schedule.control_period_s
        self.forces_n = np.zeros(len(LEGS))
        self.support = support_state(len(LEGS))
        """Each leg's support state (:func:`support_kernel`)."""
        self.limits = support_limits(r, schedule.control_period_s)

    @classmethod
    def of(cls, scenario: RobotScenario, schedule: Schedule) -> BodyLevel:
        """The body level of a robot scenario, re-entering after a gap as the gait coordinator node does."""
        gap = ROBOT_GRAPH.reentry_gap_s("coordinator", scenario.leg.safety)
        return cls(scenario.robot, scenario.leg.coordinator, robot_weight_n(scenario), schedule, gap)

    def support_flags(self) -> tuple[np.ndarray, np.ndarray]:
        """Each leg's flags after the last :meth:`step`: carrying its share (not found not to), holding in its
        hip partner's stead."""
        carrying = self.support[:, SUP_OUT] == 0.0
        holding = np.array([c.state[S_HOLD] != 0.0 for c in self.coordinators])
        return carrying, holding

    def stance_weights(self, t_s: float) -> np.ndarray:
        """Each leg's share weight at graph time ``t_s``: 1 standing, 0 in swing, ramped in contact."""
        w = np.zeros(len(LEGS))
        stance_weights_kernel(t_s, self.offsets, self.gait, w)
        return w

    def allocate(
        self, t_s: float, body: BodyState, feet_x_m: np.ndarray, weights: np.ndarray | None = None
    ) -> np.ndarray:
        """The stance legs' vertical force references (N) at ``t_s`` for the trunk's state ``body``, shared by
        ``weights`` (default: the gait's, :meth:`stance_weights`)."""
        r = self.robot
        w = self.stance_weights(t_s) if weights is None else weights
        height, pitch = body.height_m, body.pitch_rad
        rate, pitch_rate = body.height_rate_m_s, body.pitch_rate_rad_s
        lift = (
            self.weight_n + r.height_stiffness_n_per_m * (r.trunk_height_m - height) - r.height_damping_n_s_per_m * rate
        )
        moment = (
            -r.pitch_stiffness_n_m_per_rad * pitch
            - r.pitch_damping_n_m_s_per_rad * pitch_rate
            - r.pitch_integral_n_m_per_rad_s * self._pitch_integral
        )
        x = (np.asarray(r.hip_x_m) + feet_x_m) * math.cos(pitch)
        forces = np.empty(len(LEGS))
        allocate_kernel(w, x, lift, moment, forces)
        return forces

    def step(self, samples: list[SensorSample], body: BodyState) -> list[tuple[Reference, GroundEstimate]]:
        t = samples[0].tick * self.tick_s
        geom = self.coordinators[0].geom
        feet_x = np.array([fk_scalar(s.q_rad[0], s.q_rad[1], geom[0], geom[1])[0] for s in samples])
        shares = np.zeros(len(LEGS)) if self._last_forces is None else self._last_forces
        coord_c = np.array([c.vector for c in self.coordinators])
        coord_state = np.array([c.state for c in self.coordinators])
        weights = np.empty(len(LEGS))
        wrench = np.array([s.wrench_raw_n for s in samples])
        support_kernel(
            t, self.stance_weights(t), shares, wrench, coord_c, coord_state, self.support, self.limits, weights
        )
        for coordinator, state in zip(self.coordinators, coord_state):
            coordinator.ask_hold(state[S_HOLD_ASKED] != 0.0)
        forces = self.allocate(t, body, feet_x, weights)
        self._pitch_integral += self._h * body.pitch_rad
        rates = np.zeros(len(LEGS)) if self._last_forces is None else (forces - self._last_forces) / self._h
        self._last_forces = forces
        self.forces_n = forces
        out = []
        for coordinator, sample, force, rate in zip(self.coordinators, samples, forces, rates):
            coordinator.set_force(float(force), float(rate))
            out.append(coordinator.step(sample))
        return out


_RECOVERY_KEYS = (
    "safe_state_s",
    "safe_state_periods",
    "recovery_s",
    "recoveries",
    "fault_windows",
    "back_on_gait_s",
    "recovery_time_s",
    "force_err_last_after_recovery_N",
)
"""A leg's metrics of its faults (sap_leg.core.metrics): its safe state, its recovery steps, back on the gait."""


@dataclass(frozen=True)
class QuadrupedResult:
    """Per-leg traces (sap_leg.core.trace fields), the body's trace and the wall time."""

    legs: dict[str, dict[str, np.ndarray]]
    body: dict[str, np.ndarray]
    wall_s: float


def _robot_blocks(
    scenario: RobotScenario, duration_s: float
) -> tuple[Schedule, int, BodyLevel, QuadrupedPlant, list[ImpedanceController]]:
    """The schedule, the number of ticks and the blocks at their start of a robot run (both ways of running it).

    Raises:
        ValueError: a duration that is not > 0 s.
    """
    if not duration_s > 0.0:
        raise ValueError(f"duration must be > 0 s, got {duration_s}")
    leg = scenario.leg
    schedule = Schedule.from_params(leg.schedule)
    level = BodyLevel.of(scenario, schedule)
    feet = np.array([[x, -scenario.robot.trunk_height_m] for _, x in level.starts])
    plant = QuadrupedPlant(leg.plant, scenario.robot, schedule.tick_s, feet)
    controllers = [
        ImpedanceController(
            leg.controller,
            schedule.control_period_s,
            schedule.tick_s,
            ROBOT_GRAPH.reentry_gap_s(f"{name}/controller", leg.safety),  # as that leg's controller node
        )
        for name in LEGS
    ]
    return schedule, schedule.ticks_for(duration_s), level, plant, controllers


def robot_fault_windows(scenario: RobotScenario, tick_s: float) -> FaultWindows:
    """The robot's faults in ticks (sap_leg.core.reference_run.FaultWindows), each block numbered
    ``3 leg + FAULT_BLOCKS.index(block)``: one leg's controller or valve loop."""
    windows = FaultWindows.of(
        dataclasses.replace(scenario.leg, faults=tuple(f.leg_fault() for f in scenario.faults)), tick_s
    )
    legs = np.array([LEGS.index(f.leg) for f in scenario.faults], dtype=np.int64)
    return dataclasses.replace(windows, block=len(FAULT_BLOCKS) * legs + windows.block)


class _Frames:
    """The stick figure (QuadrupedPlant.frame) every ``every_s`` seconds (0: never), for motion.png."""

    def __init__(self, every_s: float, tick_s: float) -> None:
        self.every = max(1, int(round(every_s / tick_s))) if every_s > 0.0 else 0
        self.tick_s = tick_s
        self.frames: list[np.ndarray] = []
        self.times: list[float] = []

    def take(self, tick: int, plant: QuadrupedPlant) -> None:
        if self.every and tick % self.every == 0:
            self.frames.append(plant.frame())
            self.times.append(tick * self.tick_s)

    def into(self, body: dict[str, np.ndarray]) -> None:
        if self.frames:
            body["frames"], body["frame_t"] = np.array(self.frames), np.array(self.times)


def simulate_quadruped_blocks(
    scenario: RobotScenario, duration_s: float, frames_every_s: float = 0.0
) -> QuadrupedResult:
    """:func:`simulate_quadruped` by stepping the block objects one call at a time (slow; the check of the
    compiled tick).

    ``frames_every_s``: also keep the stick figure (sap_leg.core.plant_quadruped.QuadrupedPlant.points)
    every so often (0: never), in ``body["frames"]``.

    Raises:
        ValueError: a non-positive duration; currents that are not finite (a diverged run).
    """
    leg = scenario.leg
    schedule, n, level, plant, controllers = _robot_blocks(scenario, duration_s)
    tick_s, safety = schedule.tick_s, leg.safety
    f = robot_fault_windows(scenario, tick_s)
    valves = [ValveLoop(leg.valve_loop) for _ in LEGS]
    recorders = [TraceRecorder.for_plant(n, schedule.tick_s, leg.plant) for _ in LEGS]
    body_trace = {name: np.zeros(n) for name in ("t", "height", "pitch", "force_sum")}
    body_trace["forces"] = np.zeros((n, len(LEGS)))
    body_trace["carrying"] = np.zeros((n, len(LEGS)), dtype=bool)
    body_trace["holding"] = np.zeros((n, len(LEGS)), dtype=bool)
    frames = _Frames(frames_every_s, schedule.tick_s)
    commands: list[dict[int, np.ndarray]] = [{} for _ in LEGS]
    refs: list[Reference] = []  # each leg's latest, set at tick 0 (a control tick)
    grounds: list[GroundEstimate] = []
    sent: list[TorqueCommand] = [TorqueCommand(tick=0, tau_d_n_m=np.zeros(2)) for _ in LEGS]
    estimates = [ParameterEstimate(tick=0, theta_hat=np.zeros(4), s_m_s=np.zeros(2)) for _ in LEGS]  # before a run
    outputs = [ValveCommand(tick=0, current_a=np.zeros(2), saturated=np.zeros(2, dtype=bool)) for _ in LEGS]
    last_cmd, last_cur = [_NEVER] * len(LEGS), [_NEVER] * len(LEGS)
    safe_output = [False] * len(LEGS)
    samples = plant.samples()
    gate = FaultGate(f, {len(FAULT_BLOCKS) * i + _CONTROLLER: controllers[i].reset for i in range(len(LEGS))})

    def runs(i: int, block: int, k: int) -> bool:
        """Leg ``i``'s ``block`` is not stopped at ``k``; a restarted controller starts from its start."""
        return gate.runs(len(FAULT_BLOCKS) * i + block, k)

    start = time.perf_counter()
    for k in range(n):
        body = plant.body()
        running = [(runs(i, _CONTROLLER, k), runs(i, _VALVE, k)) for i in range(len(LEGS))]  # every tick, as compiled
        if schedule.is_control_tick(k):
            refs, grounds = (list(x) for x in zip(*level.step(samples, body.measured())))
            for i in range(len(LEGS)):
                if running[i][0]:
                    sent[i], estimates[i] = controllers[i].step(samples[i], refs[i])
                    commands[i][k] = sent[i].tau_d_n_m
                    last_cmd[i] = k
        source = schedule.torque_command_source(k)
        currents = np.zeros((len(LEGS), 2))
        for i in range(len(LEGS)):
            if running[i][1]:
                held = [j for j in commands[i] if source is not None and j <= source]
                tau_d = None if not held else commands[i][max(held)]
                for old in [j for j in held if j < max(held)]:
                    del commands[i][old]
                safe_output[i] = tau_d is not None and _stale(k - last_cmd[i], tick_s, safety.torque_command_timeout_s)
                if safe_output[i]:  # its newest command is too old: zero currents, its safe output
                    outputs[i] = ValveCommand(tick=k, current_a=np.zeros(2), saturated=np.zeros(2, dtype=bool))
                else:
                    outputs[i] = valves[i].step(tau_d, samples[i])
                last_cur[i] = k
            applied_stale = _stale(k - last_cur[i], tick_s, safety.current_timeout_s)  # the plant's watchdog
            currents[i] = 0.0 if applied_stale else outputs[i].current_a
            recorders[i].add(
                samples[i],
                refs[i],
                grounds[i],
                sent[i],
                estimates[i],
                outputs[i],
                safe_state=applied_stale or safe_output[i],
            )
        body_trace["t"][k] = k * schedule.tick_s
        body_trace["height"][k], body_trace["pitch"][k] = body.height_m, body.pitch_rad
        body_trace["forces"][k] = level.forces_n
        body_trace["carrying"][k], body_trace["holding"][k] = level.support_flags()
        body_trace["force_sum"][k] = sum(s.wrench_raw_n[1] for s in samples)
        frames.take(k, plant)
        samples = plant.step(currents)
    wall_s = time.perf_counter() - start
    frames.into(body_trace)
    return QuadrupedResult({x: r.arrays() for x, r in zip(LEGS, recorders)}, body_trace, wall_s)


def _support_metrics(body: dict[str, np.ndarray], leg: int, tick_s: float) -> dict[str, Any]:
    """A leg's support by the body level (its trace's ``carrying`` and ``holding``): how long it was judged
    not to carry its share (s) and how often, how long it held for its hip partner (s) and how often. None
    where the trace has no support flags (a recording without /sap/body/support)."""
    if "carrying" not in body:
        return {"not_carrying_s": None, "not_carrying_periods": None, "holding_s": None, "holds": None}
    out = ~np.asarray(body["carrying"][:, leg], dtype=bool)
    hold = np.asarray(body["holding"][:, leg], dtype=bool)
    return {
        "not_carrying_s": float(np.count_nonzero(out) * tick_s),
        "not_carrying_periods": len(flag_spans(out)),
        "holding_s": float(np.count_nonzero(hold) * tick_s),
        "holds": len(flag_spans(hold)),
    }


def quadruped_metrics(result: QuadrupedResult, scenario: RobotScenario, *, duration_s: float) -> dict[str, Any]:
    """The body's metrics (trunk height and pitch about their targets after the first second, their worst
    deviations, the real-time factor) and each leg's (the bench's metrics of its trace, and the ground it
    estimated against the truth under its foot at the end: the belt's height in its hip's frame)."""
    r, body = scenario.robot, result.body
    tick_s = scenario.leg.schedule.tick_s
    settled = body["t"] >= BODY_SETTLE_S - 1e-9
    height_err = body["height"][settled] - r.trunk_height_m
    pitch = body["pitch"][settled]
    final_h, final_pitch = float(body["height"][-1]), float(body["pitch"][-1])
    legs: dict[str, Any] = {}
    for i, leg in enumerate(LEGS):
        m = scenario_metrics(result.legs[leg], scenario.leg_scenario(leg), duration_s=duration_s, wall_s=result.wall_s)
        # the belt (y = 0) seen from the hip, along the hip frame's -y: (h + x_hip sin theta) / cos theta
        truth = -(final_h + r.hip_x_m[i] * math.sin(final_pitch)) / math.cos(final_pitch)
        y_hat = float(result.legs[leg]["ground_hat"][-1, 1])
        legs[leg] = {
            "force_err_last_N": m["force_err_last_N"],
            "pos_rms_free_m": m["pos_rms_free_m"],
            "slip_fraction": m["slip_fraction"],
            "current_peak_A": m["current_peak_A"],
            "torque_peak_N_m": m["torque_peak_N_m"],
            "current_saturation_fraction": m["current_saturation_fraction"],
            "y_e_hat_final_m": y_hat,
            "y_e_true_final_m": truth,
            "y_e_error_final_m": y_hat - truth,
            "theta_hat_final": m["theta_hat_final"],
            **{key: m[key] for key in _RECOVERY_KEYS},
            **_support_metrics(body, i, tick_s),
        }
    nan = float("nan")
    settled_any = bool(height_err.size)  # a run shorter than BODY_SETTLE_S has no settled part: its metrics nan
    return {
        "scenario": scenario.name,
        "gait": r.gait,
        "duration_s": float(duration_s),
        "wall_s": float(result.wall_s),
        "real_time_factor": float(duration_s / result.wall_s) if result.wall_s > 0.0 else None,
        "body": {
            "trunk_height_target_m": r.trunk_height_m,
            "height_rms_m": float(np.sqrt(np.mean(height_err**2))) if settled_any else nan,
            "height_max_abs_error_m": float(np.max(np.abs(height_err))) if settled_any else nan,
            "pitch_rms_deg": float(np.degrees(np.sqrt(np.mean(pitch**2)))) if settled_any else nan,
            "pitch_max_abs_deg": float(np.degrees(np.max(np.abs(pitch)))) if settled_any else nan,
            "weight_N": robot_weight_n(scenario),
        },
        "legs": legs,
    }


# a leg's row of _robot_tick's ``held``: what its coordinator and controller computed on the last control
# tick, for the trace rows of the ticks between
H_REF = 0  # x_d, x_d', x_d'', F_d (m, m/s, m/s^2, N): 4 x 2, row by row
H_PHASE, H_STEP, H_START = 8, 9, 10  # the reference's phase, step index, phase start (s)
H_KE, H_YE, H_ERR, H_ACTIVE = 11, 12, 13, 14  # stage II: K_e_hat (N/m), y_e_hat (m), prediction error (N), active
H_TAU, H_S, H_THETA = 15, 17, 19  # the controller's tau_d (N m, 2), s (m/s, 2), theta_hat used (4)
HELD_WIDTH = 23


@njit(cache=True)
def _robot_tick(  # type: ignore[no-untyped-def]  # a numba kernel: the arrays of simulate_quadruped
    k,
    sched,
    qpos,
    qvel,
    leg_dofs,
    tau,
    sensor,
    noise_rms,
    noise_seed,
    in_contact,
    slipping,
    k0sl,
    belt,
    offsets,
    gait,
    body_gains,
    hip_x,
    level_state,
    forces,
    coord_c,
    coord_state,
    ctrl_c,
    ctrl_state,
    valve_vec,
    commands,
    published,
    held,
    trace_geom,
    tare_n,
    trace,
    body_trace,
    currents,
    fault_block,
    fault_first,
    fault_after,
    fault_restart,
    timeouts,
    last_ticks,
    safe_output,
    restart_due,
    ctrl_start,
    valve_out,
    valve_saturated,
    support,
    support_limits,
):
    """One tick of the robot, every leg: its measurement (sap_leg.core.plant_mujoco.leg_measure), on a control
    tick the body level, the coordinators and the controllers, then the valve loops on the newest commands,
    and the tick's trace rows; the currents into ``currents`` (4 x 2). The same kernels as the blocks, in the
    same order: :func:`simulate_quadruped_blocks` is the check.

    ``sched``: tick (s), control period (ticks), torque command lag (ticks); ``level_state``: the pitch
    integral (rad s), whether forces holds a previous allocation; ``held`` (legs x HELD_WIDTH): each leg's latest
    reference, phase, step, start, K_e_hat, y_e_hat, prediction error, stage II active, tau_d, s and theta
    (the H_* columns). The faults (:func:`robot_fault_windows`) stop a leg's controller or valve
    loop, and the watchdogs act as in sap_leg.core.reference_run's kernel: ``timeouts``: the torque command's
    and the currents' (s); ``last_ticks`` (legs x 2): each leg's last command and currents (tick);
    ``safe_output``: a valve loop sending zero (its command stale); ``restart_due`` (3 a leg); ``ctrl_start``:
    the controllers' start; ``valve_out`` / ``valve_saturated``: each valve loop's last output; ``support`` and
    ``support_limits``: the body level's support (:func:`support_kernel`).
    """
    tick_s, period, lag = sched[0], int(sched[1]), int(sched[2])
    n_legs = leg_dofs.shape[0]
    t = k * tick_s
    running = np.ones((n_legs, 3), dtype=np.bool_)
    for leg in range(n_legs):  # stopped blocks; a restarted one starts from its start at its first run
        for b in (_CONTROLLER, _VALVE):
            fault = _fault_at(3 * leg + b, k, fault_block, fault_first, fault_after, fault_restart)
            if fault != _RUNNING:
                running[leg, b] = False
                restart_due[3 * leg + b] = restart_due[3 * leg + b] or fault == _RESTARTING
    measured = np.empty((n_legs, 4, 2))
    for leg in range(n_legs):
        leg_measure(
            qpos, qvel, leg_dofs[leg], tau[2 * leg : 2 * leg + 2], sensor, noise_rms, noise_seed, k, measured[leg]
        )
    height, pitch = body_gains[0] + qpos[0], qpos[1]
    if k % period == 0:
        _, read, read_rate, read_pitch_rate = measured_body(height, pitch, qvel[0], qvel[1])  # as odometry tells it
        gait_w = np.empty(n_legs)
        stance_weights_kernel(t, offsets, gait, gait_w)
        wrench = np.empty((n_legs, 2))
        for leg in range(n_legs):
            wrench[leg, 0], wrench[leg, 1] = measured[leg, 2, 0], measured[leg, 2, 1]
        w = np.empty(n_legs)
        support_kernel(t, gait_w, forces, wrench, coord_c, coord_state, support, support_limits, w)
        x = np.empty(n_legs)
        for leg in range(n_legs):
            x[leg] = (
                hip_x[leg]
                + fk_scalar(measured[leg, 0, 0], measured[leg, 0, 1], coord_c[leg, C_L1], coord_c[leg, C_L2])[0]
            ) * math.cos(read)
        lift = body_gains[6] + body_gains[1] * (body_gains[0] - height) - body_gains[2] * read_rate
        moment = -body_gains[3] * read - body_gains[4] * read_pitch_rate - body_gains[5] * level_state[0]
        new = np.empty(n_legs)
        allocate_kernel(w, x, lift, moment, new)
        level_state[0] += period * tick_s * read
        h = period * tick_s
        ref = np.empty((4, 2))
        for leg in range(n_legs):
            rate = (new[leg] - forces[leg]) / h if level_state[1] != 0.0 else 0.0
            coord_state[leg, S_FORCE_Y], coord_state[leg, S_FORCE_DY] = new[leg], rate
            phase, step, start, k_now, y_now, _, err, active = coordinator_kernel(
                k, coord_c[leg], coord_state[leg], measured[leg, 0], measured[leg, 2], ref
            )
            hl = held[leg]
            for i in range(4):
                hl[H_REF + 2 * i], hl[H_REF + 2 * i + 1] = ref[i, 0], ref[i, 1]
            hl[H_PHASE], hl[H_STEP], hl[H_START] = phase, step, start
            hl[H_KE], hl[H_YE], hl[H_ERR], hl[H_ACTIVE] = k_now, y_now, err, active
            if not running[leg, _CONTROLLER]:
                continue
            if restart_due[3 * leg + _CONTROLLER]:
                restart_due[3 * leg + _CONTROLLER] = False
                ctrl_state[leg, :] = ctrl_start[leg]
            tau_d, s, theta_used = controller_kernel(
                k,
                phase,
                start,
                measured[leg, 0],
                measured[leg, 1],
                measured[leg, 3],
                measured[leg, 2],
                ref,
                ctrl_c[leg],
                ctrl_state[leg],
            )
            hl[H_TAU], hl[H_TAU + 1], hl[H_S], hl[H_S + 1] = tau_d[0], tau_d[1], s[0], s[1]
            for i in range(4):
                hl[H_THETA + i] = theta_used[i]
            commands[leg, k // period, 0], commands[leg, k // period, 1] = tau_d[0], tau_d[1]
            published[leg, k // period] = True
            last_ticks[leg, 0] = k
        forces[:] = new
        level_state[1] = 1.0
    latest = k - lag
    force_sum = 0.0
    for leg in range(n_legs):
        hl = held[leg]
        q, qd, wrench, tau_leg = measured[leg, 0], measured[leg, 1], measured[leg, 2], measured[leg, 3]
        pressure = tau_leg / k0sl
        measured_tau = torque_from_pressure(pressure, valve_vec[7:9])
        if running[leg, _VALVE]:
            index = (latest - latest % period) // period if latest >= 0 else -1
            while index >= 0 and not published[leg, index]:
                index -= 1
            command = measured_tau if index < 0 else commands[leg, index]  # none yet: hold the present torque
            safe_output[leg] = index >= 0 and _stale(k - last_ticks[leg, 0], tick_s, timeouts[0])
            if safe_output[leg]:  # its newest command is too old: zero currents, its safe output
                valve_out[leg, :] = 0.0
                valve_saturated[leg, :] = False
            else:
                out, sat = _valve_kernel(
                    valve_vec[0],
                    valve_vec[1:3],
                    valve_vec[3:5],
                    valve_vec[5:7],
                    valve_vec[9],
                    command,
                    measured_tau,
                    qd,
                )
                valve_out[leg, :] = out
                valve_saturated[leg, :] = sat
            last_ticks[leg, 1] = k
        applied_stale = _stale(k - last_ticks[leg, 1], tick_s, timeouts[1])  # the plant's watchdog
        current, saturated = valve_out[leg], valve_saturated[leg]
        currents[leg, 0] = 0.0 if applied_stale else current[0]
        currents[leg, 1] = 0.0 if applied_stale else current[1]
        ref = np.empty((4, 2))
        for i in range(4):
            ref[i, 0], ref[i, 1] = hl[H_REF + 2 * i], hl[H_REF + 2 * i + 1]
        write_trace_row(
            trace[leg, k],
            t,
            q,
            qd,
            wrench,
            tau_leg,
            pressure,
            ref,
            hl[H_TAU : H_TAU + 2],
            current,
            saturated,
            hl[H_S : H_S + 2],
            hl[H_THETA : H_THETA + 4],
            trace_geom,
            tare_n,
            in_contact[leg],
            slipping[leg],
            belt,
            int(hl[H_PHASE]),
            int(hl[H_STEP]),
            hl[H_START],
            hl[H_KE],
            hl[H_YE],
            hl[H_ACTIVE] != 0.0,
            hl[H_ERR],
            applied_stale or safe_output[leg],
        )
        force_sum += wrench[1]
    body_trace[k, 0], body_trace[k, 1], body_trace[k, 2], body_trace[k, 3] = t, height, pitch, force_sum
    for leg in range(n_legs):
        body_trace[k, 4 + leg] = forces[leg]
        body_trace[k, 4 + n_legs + leg] = 1.0 if support[leg, SUP_OUT] == 0.0 else 0.0
        body_trace[k, 4 + 2 * n_legs + leg] = 1.0 if coord_state[leg, S_HOLD] != 0.0 else 0.0


def simulate_quadruped(scenario: RobotScenario, duration_s: float, frames_every_s: float = 0.0) -> QuadrupedResult:
    """Run the robot for ``duration_s`` of simulated time on its schedule: a tick is one call of the compiled
    legs' tick (:func:`_robot_tick`), then MuJoCo's steps; the same trace as :func:`simulate_quadruped_blocks`.

    ``frames_every_s``: also keep the stick figure (sap_leg.core.plant_quadruped.QuadrupedPlant.points)
    every so often (0: never), in ``body["frames"]`` (times in ``body["frame_t"]``).

    Raises:
        ValueError: a non-positive duration; currents that are not finite (a diverged run).
    """
    leg, r = scenario.leg, scenario.robot
    schedule, n, level, plant, controllers = _robot_blocks(scenario, duration_s)
    period = schedule.control_period_ticks
    valve, vp = ValveLoop(leg.valve_loop), leg.valve_loop
    valve_vec = np.concatenate(
        [[vp.torque_gain_per_s], valve.b_hat, valve.e_hat, valve.g_n_m_per_a_s, valve.k0sl, [vp.current_limit_a]]
    )
    recorder = TraceRecorder.for_plant(1, schedule.tick_s, leg.plant)  # its foot geometry and tare
    trace = np.zeros((len(LEGS), n, TRACE_WIDTH))
    body = np.zeros((n, 4 + 3 * len(LEGS)))  # t, height, pitch, force sum; each leg's F_dy, carrying, holding
    coord_c = np.array([c.vector for c in level.coordinators])
    coord_state = np.array([c.state for c in level.coordinators])
    ctrl_c = np.array([c.vector for c in controllers])
    ctrl_state = np.array([c.state for c in controllers])
    ctrl_start = ctrl_state.copy()
    sched = np.array([schedule.tick_s, period, schedule.torque_command_lag_ticks], dtype=np.float64)
    gains = np.array(
        [
            r.trunk_height_m,
            r.height_stiffness_n_per_m,
            r.height_damping_n_s_per_m,
            r.pitch_stiffness_n_m_per_rad,
            r.pitch_damping_n_m_s_per_rad,
            r.pitch_integral_n_m_per_rad_s,
            level.weight_n,
        ]
    )
    hip_x = np.asarray(r.hip_x_m, dtype=np.float64)
    level_state, forces, held = np.zeros(2), np.zeros(len(LEGS)), np.zeros((len(LEGS), HELD_WIDTH))
    commands = np.zeros((len(LEGS), n // period + 1, 2))
    published = np.zeros((len(LEGS), n // period + 1), dtype=np.bool_)
    currents = np.zeros((len(LEGS), 2))
    faults = robot_fault_windows(scenario, schedule.tick_s)
    timeouts = np.array([leg.safety.torque_command_timeout_s, leg.safety.current_timeout_s])
    last_ticks = np.full((len(LEGS), 2), _NEVER, dtype=np.int64)
    safe_output = np.zeros(len(LEGS), dtype=np.bool_)
    restart_due = np.zeros(len(LEGS) * len(FAULT_BLOCKS), dtype=np.bool_)
    valve_out, valve_saturated = np.zeros((len(LEGS), 2)), np.zeros((len(LEGS), 2), dtype=np.bool_)
    frames = _Frames(frames_every_s, schedule.tick_s)
    d = plant.data
    start = time.perf_counter()
    for k in range(n):
        belt = plant.belt_position_at(k)
        _robot_tick(
            k,
            sched,
            d.qpos,
            d.qvel,
            plant.leg_dofs,
            plant.tau,
            plant._sensor,
            plant.noise_rms,
            leg.plant.noise_seed,
            plant.in_contact,
            plant.slipping,
            plant.k0sl,
            belt,
            level.offsets,
            level.gait,
            gains,
            hip_x,
            level_state,
            forces,
            coord_c,
            coord_state,
            ctrl_c,
            ctrl_state,
            valve_vec,
            commands,
            published,
            held,
            recorder.geom,
            recorder.tare_n,
            trace,
            body,
            currents,
            faults.block,
            faults.first,
            faults.after,
            faults.restart,
            timeouts,
            last_ticks,
            safe_output,
            restart_due,
            ctrl_start,
            valve_out,
            valve_saturated,
            level.support,
            level.limits,
        )
        frames.take(k, plant)
        plant.step_legs(currents)
    wall_s = time.perf_counter() - start
    body_trace = {"t": body[:, 0], "height": body[:, 1], "pitch": body[:, 2], "force_sum": body[:, 3]}
    n_legs = len(LEGS)
    body_trace["forces"] = body[:, 4 : 4 + n_legs]
    body_trace["carrying"] = body[:, 4 + n_legs : 4 + 2 * n_legs].astype(bool)
    body_trace["holding"] = body[:, 4 + 2 * n_legs :].astype(bool)
    frames.into(body_trace)
    return QuadrupedResult({x: trace_from_matrix(trace[i]) for i, x in enumerate(LEGS)}, body_trace, wall_s)
