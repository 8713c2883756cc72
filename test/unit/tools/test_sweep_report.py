"""``sapleg sweep-report`` of a robot scenario's sweep: its rows carry each leg's metrics and the body's
(sap_leg.tools.sweep.run._robot_row); the report judges a run by its worst leg and maps the body."""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pandas as pd

from sap_leg.tools.sweep.report import _varied, _with_worst_leg, write_sweep_report


def _robot_frame() -> pd.DataFrame:
    rng = np.random.default_rng(3)
    rows = []
    for i, (start, length) in enumerate((a, b) for a in (5.0, 5.5, 6.0) for b in (0.05, 0.3)):
        forces = rng.uniform(-0.4, 0.4, 4)
        if length == 0.3:
            forces[i % 4] = 2.0 * (-1) ** i  # one leg far off: the run fails, whichever leg and sign
        row = {"run_id": f"r{i}", "seed": 1, "error": "", "wall_s": 1.0}
        row.update({"faults.0.from_s": start, "faults.0.for_s": length, "robot.trunk_mass_kg": 3.0 + (i % 2)})
        row.update({f"{leg}.force_err_last_N": f for leg, f in zip(("lf", "rf", "lh", "rh"), forces)})
        row.update({"body.pitch_max_abs_deg": 1.4 + 30 * (length == 0.3), "body.height_max_abs_error_m": 0.002})
        rows.append(row)
    return pd.DataFrame(rows)


def test_the_worst_leg_is_the_largest_magnitude_with_its_sign() -> None:
    frame = _robot_frame()
    legs = frame[[f"{leg}.force_err_last_N" for leg in ("lf", "rf", "lh", "rh")]].to_numpy()
    expected = legs[np.arange(len(legs)), np.argmax(np.abs(legs), axis=1)]
    assert np.array_equal(_with_worst_leg(frame)["force_err_last_N"].to_numpy(), expected)
    leg_sweep = pd.DataFrame({"force_err_last_N": [0.1, 3.0]})  # a leg's sweep: left as it is
    assert _with_worst_leg(leg_sweep) is leg_sweep


def test_a_robot_sweep_varies_its_robot_keys_and_fails_by_the_worst_leg(tmp_path: Path) -> None:
    frame = _robot_frame()
    assert _varied(frame) == ["faults.0.from_s", "faults.0.for_s", "robot.trunk_mass_kg"]
    frame.to_parquet(tmp_path / "results.parquet")
    page = write_sweep_report(tmp_path).read_text()
    failed = int((frame["faults.0.for_s"] == 0.3).sum())  # the runs with a leg 2 N off, and only those
    assert re.search(
        rf"6 runs; 0 with an error; {failed} failed \(an error, or \|force_err_last\| of the worst leg", page
    )
    assert (tmp_path / "map_faults.0.from_s__faults.0.for_s.png").is_file()
