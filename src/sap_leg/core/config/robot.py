"""The quadruped's parameters (``config/robot/robot.yaml``) and its scenarios (``config/robot/<name>.yaml``).

A robot scenario names a leg scenario (``leg_scenario``: its controller, coordinator, valve loop, plant and
schedule values are each leg's: four of the paper's legs) and overrides robot keys (``robot:``) and leg
keys (``leg: {block: {key: value}}``, the same for the four legs). Errors are one line naming the key.
"""

from __future__ import annotations

import dataclasses
import json
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from sap_leg.core.config.blocks import Fault, Scenario, _Block
from sap_leg.core.config.loading import (
    block_with_section,
    config_dir,
    fault_setting,
    faults_from,
    load_scenario,
    read_yaml_mapping,
    settings_applied,
    with_settings,
)
from sap_leg.core.config.schema import ConfigError
from sap_leg.core.config.schema import spec as _spec

__all__ = [
    "LEGS",
    "GAIT_OFFSETS",
    "ROBOT_FAULT_BLOCKS",
    "RobotFault",
    "RobotParams",
    "RobotScenario",
    "is_robot_scenario",
    "load_robot_scenario",
]

LEGS = ("lf", "rf", "lh", "rh")
"""Left front, right front, left hind, right hind: the leg order of every per-leg vector."""
GAIT_OFFSETS = {
    "trot": (0.0, 0.5, 0.5, 0.0),  # diagonal pairs LF+RH, RF+LH half a cycle apart
    "walk": (0.25, 0.75, 0.0, 0.5),  # lift-offs LH, RF, RH, LF a quarter cycle apart: one leg in the air at a time
}
"""How far into its gait cycle (swing, then contact) each leg (LF, RF, LH, RH) is when the robot's initial
phase (a) ends, as a fraction of the cycle (sap_leg.core.coordinator.gait_phase): a leg first lifts off
(1 - offset) mod 1 of a cycle after the end of phase (a). The trot's diagonal pairs lift off at once and
half a cycle later; the walk's legs at 0 (LH), 0.25 (RF), 0.5 (RH) and 0.75 (LF) of a cycle, a diagonal
sequence (checked in a 4 s quadruped_walk: lift-offs at 1.0, 1.8, 2.6 and 3.4 s)."""
SCENARIO_KEYS = ("description", "leg_scenario", "robot", "leg", "faults")
ROBOT_FAULT_BLOCKS = ("controller", "valve_loop")
"""The blocks one leg owns on the robot (the gait coordinator is every leg's: stopping it is not one leg's fault)."""


@dataclass(frozen=True)
class RobotParams(_Block):
    """The trunk, where the legs sit on it, the gait and the body level's gains (Fig. 6's coordinator
    level for four legs)."""

    trunk_mass_kg: float = _spec(unit="kg", doc="trunk mass (legs not included)", low=0.0, low_open=True, high=1.0e3)
    trunk_pitch_inertia_kg_m2: float = _spec(
        unit="kg m^2", doc="trunk inertia about the pitch axis through its COM", low=0.0, low_open=True, high=1.0e3
    )
    hip_x_m: tuple[float, float, float, float] = _spec(
        unit="m", doc="hip positions along the trunk from its COM (LF, RF, LH, RH)", low=-2.0, high=2.0, length=4
    )
    trunk_height_m: float = _spec(
        unit="m", doc="target height of the hips (and trunk COM) above the belt", low=0.0, low_open=True, high=2.0
    )
    gait: str = _spec(unit="-", doc="trot (diagonal pairs) or walk (three legs on the belt)", choices=("trot", "walk"))
    cycle_s: float = _spec(unit="s", doc="gait cycle: one swing and one contact of a leg", low=0.1, high=60.0)
    swing_s: float = _spec(unit="s", doc="swing of a leg (the cycloid)", low=0.05, high=30.0)
    initial_phase_s: float = _spec(
        unit="s", doc="all four legs stand (phase (a)) before the first lift-off", low=0.0, low_open=True, high=60.0
    )
    load_ramp_s: float = _spec(
        unit="s",
        doc="a leg's share of the weight ramps up after touchdown and down before lift-off",
        low=0.0,
        high=10.0,
    )
    height_stiffness_n_per_m: float = _spec(
        unit="N/m", doc="body level: trunk height error to force", low=0.0, high=1e6
    )
    height_damping_n_s_per_m: float = _spec(
        unit="N s/m", doc="body level: trunk vertical speed to force", low=0.0, high=1e5
    )
    pitch_stiffness_n_m_per_rad: float = _spec(
        unit="N m/rad", doc="body level: pitch error to moment", low=0.0, high=1e5
    )
    pitch_damping_n_m_s_per_rad: float = _spec(
        unit="N m s/rad", doc="body level: pitch rate to moment", low=0.0, high=1e4
    )
    integration_substeps: int = _spec(
        unit="-",
        doc="MuJoCo steps in a 1 ms tick for the robot (its legs' plant.integration_substeps)",
        low=1,
        high=1000,
    )
    pitch_integral_n_m_per_rad_s: float = _spec(
        unit="N m/(rad s)", doc="body level: integral of the pitch error to moment", low=0.0, high=1e5
    )
    limp_force_n: float = _spec(
        unit="N", doc="support: the least share (N) over which a stance leg's shortfall is judged", low=0.0, high=1e4
    )
    limp_force_ratio: float = _spec(
        unit="-", doc="support: a leg carrying less than this fraction of its share does not carry", low=0.0, high=1.0
    )
    limp_detect_s: float = _spec(
        unit="s",
        doc="support: how long a shortfall lasts before the leg's share goes to the others",
        low=0.0,
        high=10.0,
    )
    limp_probe_s: float = _spec(
        unit="s",
        doc="support: a leg that does not carry, standing on its gait's contact, is given its share again this often",
        low=0.0,
        low_open=True,
        high=10.0,
    )
    landing_s: float = _spec(
        unit="s",
        doc="support: the other leg at the hip lands in this long to stand in",
        low=0.0,
        low_open=True,
        high=10.0,
    )
    catch_up_factor: float = _spec(
        unit="-",
        doc="a leg back to its gait lands on its contact line within this many times the swing's limits",
        low=1.0,
        high=10.0,
    )

    @property
    def contact_s(self) -> float:
        return self.cycle_s - self.swing_s

    def check(self) -> tuple[str, Any, str] | None:
        if self.swing_s >= self.cycle_s:
            return "swing_s", self.swing_s, f"< cycle_s = {self.cycle_s} s (a leg needs a contact)"
        if 2.0 * self.load_ramp_s > self.contact_s:
            return "load_ramp_s", self.load_ramp_s, f"<= half the contact, {self.contact_s / 2:g} s"
        front, hind = max(self.hip_x_m), min(self.hip_x_m)
        if not front > 0.0 > hind:
            return "hip_x_m", list(self.hip_x_m), "hips in front of (> 0) and behind (< 0) the trunk's COM"
        return None


@dataclass(frozen=True)
class RobotFault(_Block):
    """One leg's block stopped for a window in the robot's reference run, as that leg's node is stopped on
    the graph (sap_leg.core.config.blocks.Fault, with the leg it stops): its consumers' watchdogs put that
    leg in its safe state while the other three go on."""

    leg: str = _spec(unit="-", doc="the leg whose block stops", choices=LEGS)
    block: str = _spec(unit="-", doc="the leg's block that stops", choices=ROBOT_FAULT_BLOCKS)
    from_s: float = _spec(
        unit="s", doc="graph time at which it stops (after its first run)", low=0.0, low_open=True, high=86400.0
    )
    for_s: float = _spec(unit="s", doc="how long it stays stopped", low=0.0, low_open=True, high=86400.0)
    kind: str = _spec(unit="-", doc="freeze (state kept) or restart (state reset)", choices=("freeze", "restart"))

    def leg_fault(self) -> Fault:
        """The same window as the bench's fault of that leg's block."""
        return Fault(block=self.block, from_s=self.from_s, for_s=self.for_s, kind=self.kind)


@dataclass(frozen=True)
class RobotScenario:
    """A quadruped run: the robot's values, the leg scenario each of the four legs runs, and the legs' blocks
    stopped for a window (in process; a graph's faults are real)."""

    name: str
    description: str
    source: str
    robot: RobotParams
    leg: Scenario
    faults: tuple[RobotFault, ...] = ()

    def leg_scenario(self, leg: str) -> Scenario:
        """The bench's scenario of one leg: the legs' scenario with that leg's faults."""
        return dataclasses.replace(self.leg, faults=tuple(f.leg_fault() for f in self.faults if f.leg == leg))

    @property
    def step_length_m(self) -> float:
        """The belt's travel during a contact: the stride each foot follows back (eq 33)."""
        return abs(self.leg.plant.belt_speed_m_s) * self.robot.contact_s


def robot_dir(base: Path | None = None) -> Path:
    return (base or config_dir()) / "robot"


def is_robot_scenario(name_or_path: str, base: Path | None = None) -> bool:
    """Does ``name_or_path`` name a robot scenario (config/robot/NAME.yaml, or a path to one with leg_scenario)?"""
    path = Path(name_or_path)
    if path.suffix in (".yaml", ".yml") and path.is_file():
        try:
            return "leg_scenario" in read_yaml_mapping(path)
        except ConfigError:
            return False
    return name_or_path != "robot" and (robot_dir(base) / f"{name_or_path}.yaml").is_file()


def load_robot_scenario(
    name_or_path: str, *, base: Path | None = None, settings: list[str] | None = None
) -> RobotScenario:
    """The robot scenario: config/robot/robot.yaml with its ``robot:`` overrides, and its leg scenario with
    the ``leg:`` overrides and each leg's gait (swing, contact, stride) from the robot's. ``settings``:
    ``robot.KEY=VALUE`` or ``BLOCK.KEY=VALUE`` (a leg block, for the four legs), applied last (--set).

    Raises:
        ConfigError: a bad file, key or value, naming the file and the key; a leg that cannot reach the belt.
    """
    path = Path(name_or_path)
    if not (path.suffix in (".yaml", ".yml") and path.is_file()):
        path = robot_dir(base) / f"{name_or_path}.yaml"
    if not path.is_file():
        known = sorted(p.stem for p in robot_dir(base).glob("*.yaml") if p.stem != "robot")
        raise ConfigError(f"{path}: robot scenario not found; known robot scenarios: {', '.join(known)}")
    overrides = read_yaml_mapping(path)
    for key in overrides:
        if key not in SCENARIO_KEYS:
            raise ConfigError(f"{path}: unknown key '{key}'; allowed keys: {', '.join(SCENARIO_KEYS)}")
    if not isinstance(overrides.get("leg_scenario"), str):
        raise ConfigError(f"{path}: key 'leg_scenario': expected the name of a leg scenario (e.g. stage12)")
    robot = block_with_section(RobotParams, robot_dir(base) / "robot.yaml", overrides.get("robot"), path, "robot")
    fault_settings = [item for item in settings or [] if item.partition("=")[0].partition(".")[0] == "faults"]
    robot_settings = [item for item in settings or [] if item.startswith("robot.")]
    leg_settings = [item for item in settings or [] if item not in robot_settings + fault_settings]
    if robot_settings:
        robot = settings_applied(
            {"robot": RobotParams}, lambda _: robot, robot_settings, "--set", "robot.trunk_mass_kg=4.0"
        )["robot"]
    leg = load_scenario(overrides["leg_scenario"], base=base)
    if leg.faults:
        raise ConfigError(
            f"{path}: key 'leg_scenario': {leg.name} has faults; a robot's faults name their leg: give them "
            "in the robot scenario's faults ({leg, block, from_s, for_s[, kind]})"
        )
    faults = [dataclasses.asdict(f) for f in faults_from(overrides.get("faults"), str(path), RobotFault)]
    for item in fault_settings:
        key, _, text = item.partition("=")
        faults = fault_setting(
            faults,
            item,
            key.partition(".")[2] or None,
            text,
            "--set",
            "{leg: lf, block: valve_loop, from_s: ..., for_s: ...}",
        )
    robot_faults = faults_from(faults, f"{path} faults" if not fault_settings else "--set faults", RobotFault)
    file_settings = []
    leg_section = overrides.get("leg") or {}
    if not isinstance(leg_section, dict):
        raise ConfigError(f"{path}: key 'leg': expected a mapping of blocks to their overrides, got {leg_section!r}")
    for block, keys in leg_section.items():
        if not isinstance(keys, dict):
            raise ConfigError(f"{path}: key 'leg.{block}': expected a mapping of keys to values, got {keys!r}")
        file_settings += [f"{block}.{key}={json.dumps(value)}" for key, value in keys.items()]
    leg = with_settings(leg, file_settings, f"{path} (leg)")
    leg = with_settings(leg, leg_settings)
    stride = abs(leg.plant.belt_speed_m_s) * robot.contact_s
    gait = [
        f"coordinator.swing_s={robot.swing_s!r}",
        f"coordinator.contact_s={robot.contact_s!r}",
        f"coordinator.step_length_m={stride!r}",
        f"coordinator.swing_start_x_m={-stride / 2.0!r}",  # strides centred under the hip
        f"coordinator.initial_phase_s={robot.initial_phase_s!r}",
        f"plant.integration_substeps={robot.integration_substeps!r}",
        # the truth under each foot in its hip's frame, with the trunk at its target height (the metrics'),
        # and the bench's start above it (the robot's plant places its legs itself)
        f"plant.ground_height_m={-robot.trunk_height_m!r}",
        f"plant.initial_foot_position_m={[-stride / 2.0, -robot.trunk_height_m + 0.01]!r}",
    ]
    _check_reach(robot, leg, stride, path)
    leg = with_settings(leg, gait, f"{path} (the robot's gait)")
    name = path.stem
    return RobotScenario(name, str(overrides.get("description", "")), str(path), robot, leg, robot_faults)


def _check_reach(robot: RobotParams, leg: Scenario, stride: float, path: Path) -> None:
    """Every foot reaches the belt at the ends of its stride, standing at the trunk's target height."""
    reach = sum(leg.plant.link_lengths_m)
    far = math.hypot(stride / 2.0, robot.trunk_height_m)
    if far >= 0.999 * reach:
        raise ConfigError(
            f"{path} (robot): key 'trunk_height_m': value {robot.trunk_height_m!r} is not allowed; expected a "
            f"height from which a leg reaches the belt at the ends of its {stride:.3g} m stride: "
            f"sqrt(({stride / 2:.3g} m)^2 + h^2) < 0.999 x {reach:g} m (the leg's reach)"
        )
