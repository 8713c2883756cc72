"""Robustness of the control itself: the stage12 scenario against sensor noise, an extra tick of delay
on torque_command, a ground stiffness step mid-run and a ground 3 cm off (and all of them at once),
each an in-process reference run on the graph's schedule. Prints a table (markdown) and writes
``robustness.json``: ``sapleg robustness [--duration S] [--out DIR]``.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
from pathlib import Path

__all__ = ["VARIANTS", "main"]

FORCE_ERROR_LIMIT_N = 1.5
VARIANTS = (
    ("stage12", "nominal (section 4.2)"),
    ("stage12_noise", "sensor noise: encoder 2.3e-4 rad, velocity 0.05 rad/s, force 0.3 N rms"),
    ("stage12_lag", "torque_command one tick (1 ms) late"),
    ("stage12_soft_ground", "K_e 2e5 -> 5e4 N/m at 4.5 s"),
    ("stage12_ground_3cm", "ground 3 cm above the belief (y_e = -0.47 m)"),
    ("all", "all four at once"),
)


def _all_at_once():
    from sap_leg.core.config import load_scenario

    noise, lag, soft, high = (
        load_scenario(n) for n in ("stage12_noise", "stage12_lag", "stage12_soft_ground", "stage12_ground_3cm")
    )
    plant = dataclasses.replace(
        high.plant,
        encoder_noise_rad=noise.plant.encoder_noise_rad,
        velocity_noise_rad_s=noise.plant.velocity_noise_rad_s,
        force_noise_n=noise.plant.force_noise_n,
        ground_stiffness_step_s=soft.plant.ground_stiffness_step_s,
        ground_stiffness_after_step_n_per_m=soft.plant.ground_stiffness_after_step_n_per_m,
    )
    return dataclasses.replace(high, name="all", plant=plant, schedule=lag.schedule)


STRESS = (
    ("lag_10_ticks", "torque_command 10 ticks (10 ms) late"),
    ("noise_x10", "10x the sensor noise of stage12_noise"),
    ("ground_5cm", "ground 5 cm above the belief"),
)
"""Beyond the issue's cases (``--stress``): where the margins are."""


def _stressed(name: str):  # a Scenario
    from sap_leg.core.config import load_scenario

    base, noise = load_scenario("stage12"), load_scenario("stage12_noise")
    if name == "lag_10_ticks":
        return dataclasses.replace(
            base, name=name, schedule=dataclasses.replace(base.schedule, torque_command_lag_ticks=10)
        )
    if name == "noise_x10":
        n = noise.plant
        plant = dataclasses.replace(
            n,
            encoder_noise_rad=10 * n.encoder_noise_rad,
            velocity_noise_rad_s=10 * n.velocity_noise_rad_s,
            force_noise_n=10 * n.force_noise_n,
        )
        return dataclasses.replace(base, name=name, plant=plant)
    return dataclasses.replace(base, name=name, plant=dataclasses.replace(base.plant, ground_height_m=-0.45))


def main(argv: list[str] | None = None, prog: str | None = None) -> int:
    """Run every variant, print the table, write robustness.json."""
    parser = argparse.ArgumentParser(prog=prog, description=__doc__)
    parser.add_argument("--duration", type=float, default=8.0, help="simulated time per run (s)")
    parser.add_argument("--out", default="out/robustness", help="output directory")
    parser.add_argument(
        "--stress", action="store_true", help="also run harder cases than the issue's, to show the margins"
    )
    args = parser.parse_args(argv)
    from sap_leg.core.config import load_scenario
    from sap_leg.core.metrics import scenario_metrics
    from sap_leg.core.reference_run import simulate

    rows = []
    print(
        f"| variant | what | force_err_last (N) | < {FORCE_ERROR_LIMIT_N} N | pos_rms_free (mm) | slip | "
        "y_e_hat - y_e (mm) | K_e_hat (N/m) | K_ef true at end (N/m) |"
    )
    print("|---|---|---:|:---:|---:|---:|---:|---:|---:|")
    for name, what in (*VARIANTS, *(STRESS if args.stress else ())):
        if name in dict(STRESS):
            scenario = _stressed(name)
        else:
            scenario = _all_at_once() if name == "all" else load_scenario(name)
        result = simulate(scenario=scenario, duration_s=args.duration)
        m = scenario_metrics(result.trace, scenario, duration_s=args.duration, wall_s=result.wall_s)
        p = scenario.plant
        k_e = (
            p.ground_stiffness_after_step_n_per_m
            if 0.0 < p.ground_stiffness_step_s < args.duration
            else p.ground_stiffness_n_per_m
        )
        k_ef = k_e * p.sensor_stiffness_n_per_m / (k_e + p.sensor_stiffness_n_per_m)
        err = m["force_err_last_N"]
        row = {
            "variant": name,
            "what": what,
            "force_err_last_N": err,
            "passes": err is not None and abs(err) < FORCE_ERROR_LIMIT_N,
            "force_err_contact_N": m["force_err_contact_N"],
            "pos_rms_free_m": m["pos_rms_free_m"],
            "slip_fraction": m["slip_fraction"],
            "y_e_hat_error_m": m["ground_hat_final"]["y_e"] - p.ground_height_m,
            "K_e_hat_n_per_m": m["ground_hat_final"]["K_e"],
            "K_ef_true_n_per_m": k_ef,
        }
        rows.append(row)
        print(
            f"| {name} | {what} | {err:+.2f} | {'yes' if row['passes'] else 'NO'} | "
            f"{1e3 * row['pos_rms_free_m']:.2f} | "
            f"{100 * row['slip_fraction']:.1f}% | {1e3 * row['y_e_hat_error_m']:+.2f} | "
            f"{row['K_e_hat_n_per_m']:.0f} | {k_ef:.0f} |",
            flush=True,
        )
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    (out / "robustness.json").write_text(
        json.dumps({"duration_s": args.duration, "rows": rows}, indent=2) + "\n", encoding="utf-8"
    )
    print(f"wrote {out / 'robustness.json'}")
    return 0
