"""Stage II (eqs 36, 38, 46) and the steady states of eqs (6), (31) and (45) on a 1-DOF stand-in.

The stand-in is the vertical axis in contact with the impedance imposed exactly (what stage I aims at):
M_r e'' + B_r e' + K_r e = F_d - F_e with e = y_d - y, against a ground F_e = K_e (y_e - y). Its
reference y_d is the project's coordinator's (sap_leg.core.coordinator: eq 36 from the ground estimate it
holds, stage II by eq 46 when enabled), run every h = 3 ms on the stand-in's foot height and force, in a
planned contact long enough to settle, with a constant force reference F_dy = F_dy0.
"""

from __future__ import annotations

import dataclasses
import math

import pytest

from sap_leg.core.coordinator import Coordinator
from sap_leg.core.ground_estimator import ground_prediction, stage2_update
from sap_leg.core.signals import Phase
from foot_samples import foot_sample

M_R, B_R, K_R = 1.0, 30.0, 225.0
K_E, Y_E = 3.333e4, -0.48
H = 3e-3
TICK = 1e-3


def _coordinator(stage12, *, f_d: float, y_e_hat: float, k_e_hat: float, stage2: bool) -> Coordinator:
    """The project's coordinator in a planned contact of 60 s from t = 3 s, F_dy = ``f_d``, F_dx = 0."""
    params = dataclasses.replace(
        stage12.coordinator,
        contact_s=60.0,
        force_base_n=f_d,
        force_amplitude_n=0.0,
        force_x_ratio_per_s=0.0,
        believed_ground_height_m=y_e_hat,
        believed_stiffness_n_per_m=k_e_hat,
        stage2_enabled=stage2,
    )
    return Coordinator(params, H, TICK)


def run_one_dof(
    stage12, *, f_d: float, y_e_hat: float, k_e_hat: float, stage2: bool, seconds: float
) -> tuple[float, float, float, float]:
    """Semi-implicit Euler at 0.1 ms; the coordinator runs every 3 ms on the foot's height and force.

    Returns:
        (F_e (N), the last y_d (m), y_e_hat (m), K_e_hat (N/m)).
    """
    coordinator = _coordinator(stage12, f_d=f_d, y_e_hat=y_e_hat, k_e_hat=k_e_hat, stage2=stage2)
    y, v = Y_E, 0.0
    dt, steps_per_h = 1e-4, 30
    first_tick = 3001  # the first control tick of the contact (t = 3 s is its start)
    y_d = math.nan
    for k in range(int(seconds / dt)):
        f_e = max(0.0, K_E * (Y_E - y))
        if k % steps_per_h == 0:
            tick = first_tick + 3 * (k // steps_per_h)
            x_d = -0.05 + 0.1 - 0.1 / 60.0 * (tick * TICK - 3.0)  # eq (33): the foot on the belt's reference
            sample = foot_sample(tick, (x_d, y), coordinator, f_e)
            ref, _ = coordinator.step(sample)
            assert ref.phase == Phase.CONTACT and ref.f_d_n[1] == f_d
            y_d = float(ref.x_d_m[1])
        acc = (K_R * (y_d - y) + B_R * (0.0 - v) - (f_d - f_e)) / M_R
        v += dt * acc
        y += dt * v
    return max(0.0, K_E * (Y_E - y)), y_d, coordinator.height_hat, coordinator.stiffness_hat


def eq6(f_d: float, x_e: float, x_d: float) -> float:
    return K_E / (K_R + K_E) * f_d + K_R * K_E / (K_R + K_E) * (x_e - x_d)


@pytest.mark.parametrize("f_d", [5.0, 20.0, 40.0])
def test_fixed_reference_settles_at_eq6(stage12, f_d: float) -> None:
    """Ground believed 2 cm low, stage II off: the coordinator's y_d is eq (36) with the believed ground,
    and the force settles at eq (6) for that y_d."""
    f_e, y_d, y_e_hat, k_e_hat = run_one_dof(stage12, f_d=f_d, y_e_hat=-0.50, k_e_hat=K_E, stage2=False, seconds=3.0)
    assert (y_e_hat, k_e_hat) == (-0.50, K_E)  # stage II off: the belief held
    assert y_d == pytest.approx(-0.50 - f_d / K_E, abs=1e-12)  # (36)
    assert f_e == pytest.approx(eq6(f_d, Y_E, y_d), abs=1e-3)
    assert f_e - f_d == pytest.approx(K_R * K_E / (K_R + K_E) * 0.02, abs=0.01)  # the ~4.47 N of a 2 cm error


def test_exact_ground_gives_the_desired_force_eq32(stage12) -> None:
    """The ground known exactly: the coordinator's y_d is eq (32) and the force is F_d."""
    f_e, y_d, _, _ = run_one_dof(stage12, f_d=30.0, y_e_hat=Y_E, k_e_hat=K_E, stage2=False, seconds=3.0)
    assert y_d == pytest.approx(Y_E - 30.0 / K_E, abs=1e-12)
    assert f_e == pytest.approx(30.0, abs=1e-3)


@pytest.mark.parametrize("k_e_hat0", [K_E, 0.5 * K_E, 2.0 * K_E])
def test_stage2_removes_the_force_error_eq45(stage12, k_e_hat0: float) -> None:
    """Whatever K_e_hat (> 0) ends at, (45) forces F_e = F_d and F_e_hat = F_e."""
    f_e, _, y_e_hat, k_e_hat = run_one_dof(stage12, f_d=30.0, y_e_hat=-0.50, k_e_hat=k_e_hat0, stage2=True, seconds=6.0)
    assert f_e == pytest.approx(30.0, abs=0.02)
    y = Y_E - f_e / K_E
    assert ground_prediction(k_e_hat, y_e_hat, y) == pytest.approx(f_e, abs=0.02)


def test_stage2_with_the_papers_gains_finds_a_static_grounds_height() -> None:
    """Foot pressed 1 mm into a static ground of known stiffness: y_e_hat converges from 2 cm off."""
    k_true, y_true = 3.333e4, -0.48
    k_hat, y_hat = k_true, -0.50
    y = y_true - 1e-3
    for _ in range(int(2.0 / H)):
        k_hat, y_hat, _, err = stage2_update(
            stiffness_hat_n_per_m=k_hat,
            height_hat_m=y_hat,
            foot_y_m=y,
            force_n=k_true * (y_true - y),
            gamma_e1=10.0,
            gamma_e2=10.0,
            h_s=H,
        )
    assert abs(err) < 1e-6
    assert y_hat == pytest.approx(y_true - (k_hat - k_true) / k_hat * (y_true - y), abs=1e-9)  # F_e_hat = F_e
    assert k_hat == pytest.approx(k_true, rel=0.01)  # barely moves: [-y, 1] is constant here


def test_stage2_identifies_both_parameters_under_persistent_excitation() -> None:
    """A thought experiment where K_e is identifiable: a surface 2 cm under the origin, the foot swept
    +-2 cm around 3 cm at 5 Hz (force linear in y). Both K_e and y_e converge from 33% and 2 cm off.

    Identifiability needs var(y) comparable to mean(y)^2 in the regressor [-y, 1]; on the leg (y ~ -0.48 m,
    ~1 mm of motion in contact) it is ~1e-5 and K_e_hat stays near its start, as DESIGN.md section 5 says.
    Gains satisfy h (gamma_e1 y^2 + gamma_e2) < 2 (a stable Euler step).
    """
    k_true, y_true = 3.0e4, -0.02
    k_hat, y_hat = 2.0e4, -0.04
    for k in range(int(60.0 / H)):
        y = -0.03 - 0.02 * math.sin(2 * math.pi * 5.0 * k * H)
        k_hat, y_hat, _, _ = stage2_update(
            stiffness_hat_n_per_m=k_hat,
            height_hat_m=y_hat,
            foot_y_m=y,
            force_n=k_true * (y_true - y),
            gamma_e1=1.0e4,
            gamma_e2=3.0,
            h_s=H,
        )
    assert k_hat == pytest.approx(k_true, rel=1e-6)
    assert y_hat == pytest.approx(y_true, abs=1e-9)


def test_stage2_update_is_eq46() -> None:
    k, y_hat, y, f = 3.0e4, -0.50, -0.481, 20.0
    k1, y1, f_hat, err = stage2_update(
        stiffness_hat_n_per_m=k, height_hat_m=y_hat, foot_y_m=y, force_n=f, gamma_e1=10.0, gamma_e2=10.0, h_s=H
    )
    assert f_hat == pytest.approx(k * (y_hat - y))
    assert err == pytest.approx(f_hat - f)
    assert k1 == pytest.approx(k + H * 10.0 * y * err)
    assert y1 == pytest.approx(y_hat + H * err / k * (-10.0 - 10.0 * y * y_hat))
