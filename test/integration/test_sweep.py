"""``sapleg sweep`` on Dask: the nominal row is ``sapleg simulate``'s metrics; a worker killed with kill -9
loses no run and none is written twice; --resume runs only what is missing; an existing cluster (dask
scheduler + two dask workers) gives the same rows as a LocalCluster; sweep-report writes the maps."""

from __future__ import annotations

import math
import os
import re
import signal
import subprocess
from pathlib import Path

import pandas as pd
import pytest
from conftest import ROOT, background

SAPLEG = str(ROOT / ".venv" / "bin" / "sapleg")
DASK = str(ROOT / ".venv" / "bin" / "dask")
METRICS = [
    "pos_rms_free_m",
    "pos_max_free_m",
    "force_err_last_N",
    "slip_fraction",
    "current_peak_A",
    "theta_hat_final[1]",
    "mass_hat_min_kg",
]


def _spec(tmp_path: Path, text: str) -> Path:
    path = tmp_path / "spec.yaml"
    path.write_text(text)
    return path


def _sweep(spec: Path, out: Path, *args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [SAPLEG, "sweep", str(spec), "--out", str(out), *args], capture_output=True, text=True, timeout=600, check=False
    )


def _rows(out: Path) -> pd.DataFrame:
    return pd.read_parquet(out / "results.parquet").sort_values("run_id").reset_index(drop=True)


def _same(a: float, b: float) -> bool:
    return (math.isnan(a) and math.isnan(b)) or abs(a - b) <= 1e-12


def test_the_nominal_row_is_simulates_metrics_and_the_maps_are_written(tmp_path: Path) -> None:
    import json

    spec = _spec(
        tmp_path,
        "scenario: stage12\nduration_s: 8\nseeds: [1]\ngrid:\n  plant.velocity_noise_rad_s: [0.0, 0.05]\n"
        "  plant.force_noise_n: [0.0, 0.3]\n",
    )
    result = _sweep(spec, tmp_path / "out", "--workers", "2")
    assert result.returncode == 0, result.stderr
    rows = _rows(tmp_path / "out")
    assert len(rows) == 4 and (rows["error"] == "").all()
    simulated = subprocess.run(
        [SAPLEG, "simulate", "--scenario", "stage12", "--out", str(tmp_path / "sim")],
        capture_output=True,
        text=True,
        timeout=300,
        check=False,
    )
    assert simulated.returncode == 0, simulated.stderr
    metrics = json.loads((tmp_path / "sim" / "metrics.json").read_text())
    nominal = rows[(rows["plant.velocity_noise_rad_s"] == 0.0) & (rows["plant.force_noise_n"] == 0.0)].iloc[0]
    for name in ("pos_rms_free_m", "force_err_last_N", "slip_fraction", "current_peak_A", "no_contact_fraction"):
        assert _same(float(nominal[name]), float(metrics[name])), name
    assert [float(nominal[f"theta_hat_final[{i}]"]) for i in range(4)] == pytest.approx(
        metrics["theta_hat_final"], abs=1e-12
    )
    for name in ("map_plant.force_noise_n__plant.velocity_noise_rad_s.png", "failure_share.png", "report.html"):
        assert (tmp_path / "out" / name).stat().st_size > 5_000, name
    assert (tmp_path / "out" / "report.html").read_text().count("data:image/png;base64,") >= 2


def test_a_worker_killed_mid_sweep_loses_no_run_and_writes_none_twice(tmp_path: Path) -> None:
    """kill -9 of a worker while runs are left: the sweep names the worker and the runs it had in flight, Dask
    runs those again on another worker, and every run is in the results once."""
    spec = _spec(
        tmp_path, "scenario: stage12\nduration_s: 20\nseeds: 8\ngrid:\n  plant.force_noise_n: [0.0, 0.3, 0.6]\n"
    )
    killed = None
    lines: list[str] = []
    with background([SAPLEG, "sweep", str(spec), "--out", str(tmp_path / "out"), "--workers", "2"]) as proc:
        assert proc.stderr is not None
        pids: list[int] = []
        for line in proc.stderr:  # to the end: the sweep's report of the lost worker comes after the kill
            lines.append(line)
            match = re.search(r"worker pids (\d+) (\d+)", line)
            if match:
                pids = [int(match.group(1)), int(match.group(2))]
            if pids and killed is None and re.search(r"\b([1-9]|1\d)/24\b", line):  # some done, most to come
                killed = pids[0]
                os.kill(killed, signal.SIGKILL)
        proc.wait(timeout=600)
    err = "".join(lines)
    assert killed is not None, err  # the kill happened
    assert proc.returncode == 0, err
    lost = re.search(rf"worker \S+ \(pid {killed}\) left the cluster with (\d+) runs in flight: ([^;]*);", err)
    assert lost is not None, err
    in_flight = [key.removeprefix("run-") for key in lost.group(2).split()]
    assert int(lost.group(1)) == len(in_flight) >= 1
    rows = _rows(tmp_path / "out")
    assert len(rows) == 24 and rows["run_id"].is_unique and (rows["error"] == "").all()
    redone = rows[rows["run_id"].isin(in_flight)]
    # run again elsewhere (a run the worker finished as it died may be in the list with its own row)
    assert len(redone) == len(in_flight) and (redone["worker_pid"] != killed).any(), redone[["run_id", "worker_pid"]]


def test_resume_runs_only_what_is_missing(tmp_path: Path) -> None:
    first = _spec(tmp_path, "scenario: stage12\nduration_s: 1\nseeds: 2\ngrid:\n  plant.force_noise_n: [0.0, 0.3]\n")
    assert _sweep(first, tmp_path / "out", "--workers", "1").returncode == 0
    before = _rows(tmp_path / "out")
    refused = _sweep(first, tmp_path / "out", "--workers", "1")
    assert refused.returncode == 2 and "give --resume" in refused.stderr
    more = _spec(tmp_path, "scenario: stage12\nduration_s: 1\nseeds: 3\ngrid:\n  plant.force_noise_n: [0.0, 0.3]\n")
    resumed = _sweep(more, tmp_path / "out", "--workers", "1", "--resume")
    assert resumed.returncode == 0, resumed.stderr
    assert "(4 done already, 2 to run)" in resumed.stderr and "2 runs in" in resumed.stdout
    after = _rows(tmp_path / "out")
    assert len(after) == 6 and after["run_id"].is_unique
    kept = after[after["run_id"].isin(before["run_id"])].reset_index(drop=True)
    assert kept[METRICS].equals(before[METRICS])


def test_an_existing_cluster_gives_the_same_rows_as_a_local_one(tmp_path: Path) -> None:
    spec = _spec(
        tmp_path, "scenario: stage12\nduration_s: 2\nseeds: 2\ngrid:\n  plant.velocity_noise_rad_s: [0.0, 0.05]\n"
    )
    assert _sweep(spec, tmp_path / "local", "--workers", "2").returncode == 0
    scheduler = subprocess.Popen(
        [DASK, "scheduler", "--host", "127.0.0.1", "--port", "0", "--no-dashboard"],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        start_new_session=True,
    )
    workers: list[subprocess.Popen[str]] = []
    try:
        assert scheduler.stderr is not None
        address = None
        for line in scheduler.stderr:
            match = re.search(r"Scheduler at:\s+(tcp://\S+)", line)
            if match:
                address = match.group(1)
                break
        assert address is not None
        workers = [
            subprocess.Popen(
                [DASK, "worker", address, "--nworkers", "1", "--nthreads", "1", "--no-dashboard"],
                stdout=subprocess.DEVNULL,
                stderr=subprocess.DEVNULL,
                start_new_session=True,
            )
            for _ in range(2)
        ]
        remote = _sweep(spec, tmp_path / "remote", "--scheduler", address)
        assert remote.returncode == 0, remote.stderr
    finally:
        for proc in (*workers, scheduler):
            if proc.poll() is None:
                os.killpg(proc.pid, signal.SIGTERM)
        for proc in (*workers, scheduler):
            try:
                proc.wait(timeout=30)
            except subprocess.TimeoutExpired:
                os.killpg(proc.pid, signal.SIGKILL)
                proc.wait()
    local, remote_rows = _rows(tmp_path / "local"), _rows(tmp_path / "remote")
    assert list(local["run_id"]) == list(remote_rows["run_id"]) and len(local) == 4
    for name in METRICS:
        assert all(_same(float(a), float(b)) for a, b in zip(local[name], remote_rows[name])), name


def test_sweep_report_of_a_directory_without_results_exits_2(tmp_path: Path) -> None:
    result = subprocess.run(
        [SAPLEG, "sweep-report", str(tmp_path)], capture_output=True, text=True, timeout=60, check=False
    )
    assert result.returncode == 2 and "no results.parquet" in result.stderr
