"""Stage II: on-line estimation of the ground's stiffness and height (eqs 38, 41, 46).

Prediction (38): F_e_hat = K_e_hat (y_e_hat - y). Adaptation (46), Euler-integrated over h:
K_e_hat' = gamma_e1 y (F_e_hat - F_e),  y_e_hat' = (F_e_hat - F_e) / K_e_hat (-gamma_e2 - gamma_e1 y y_e_hat).
Eq (39) defines Gamma_e but (46) uses it as Gamma_e^-1: gamma_e1, gamma_e2 are read as entries of
Gamma_e^-1 (DESIGN.md section 5). y is the foot height (m), F_e the tared normal force (N). K_e_hat is
the effective stiffness of sensor + ground seen from the foot.
"""

from __future__ import annotations

from numba import njit

__all__ = ["ground_prediction", "stage2_kernel", "stage2_update"]


@njit(cache=True)
def ground_prediction(stiffness_hat_n_per_m: float, height_hat_m: float, foot_y_m: float) -> float:
    """Eq (38): the predicted normal force F_e_hat (N)."""
    return stiffness_hat_n_per_m * (height_hat_m - foot_y_m)


def stage2_update(
    *,
    stiffness_hat_n_per_m: float,
    height_hat_m: float,
    foot_y_m: float,
    force_n: float,
    gamma_e1: float,
    gamma_e2: float,
    h_s: float,
) -> tuple[float, float, float, float]:
    """One step of eq (46).

    Returns:
        (K_e_hat(k+1) (N/m), y_e_hat(k+1) (m), F_e_hat(k) (N), prediction error F_e_hat - F_e (N)).
    """
    return stage2_kernel(stiffness_hat_n_per_m, height_hat_m, foot_y_m, force_n, gamma_e1, gamma_e2, h_s)


@njit(cache=True)
def stage2_kernel(
    stiffness_hat_n_per_m: float,
    height_hat_m: float,
    foot_y_m: float,
    force_n: float,
    gamma_e1: float,
    gamma_e2: float,
    h_s: float,
) -> tuple[float, float, float, float]:
    """:func:`stage2_update` with positional arguments (the compiled kernel)."""
    f_hat = ground_prediction(stiffness_hat_n_per_m, height_hat_m, foot_y_m)
    err = f_hat - force_n
    k_dot = gamma_e1 * foot_y_m * err
    y_dot = err / stiffness_hat_n_per_m * (-gamma_e2 - gamma_e1 * foot_y_m * height_hat_m)
    return stiffness_hat_n_per_m + h_s * k_dot, height_hat_m + h_s * y_dot, f_hat, err
