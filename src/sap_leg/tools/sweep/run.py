"""``sapleg sweep SPEC.yaml --out DIR``: many reference runs of a scenario over a grid and random draws of
its keys and over seeds, as Dask tasks (dask.distributed), the results streamed to ``DIR/results.parquet``.

The spec (YAML)::

    scenario: stage12          # a base scenario (name or file)
    duration_s: 8
    seeds: [0, 1, 2]           # or `seeds: 20` for 0..19: each run's plant.noise_seed
    grid:                      # every combination; keys are scenario keys, block.key
      plant.velocity_noise_rad_s: [0.0, 0.05, 0.5]
    random:                    # optional: `samples` draws, each key from a distribution
      samples: 100
      seed: 0                  # optional: the draws' own seed (default 0), so a resume draws the same
      plant.ground_offset_m: {uniform: [-0.05, 0.05]}   # also normal: [mu, sigma], log_uniform: [lo, hi]

Every run's scenario is built and validated (sap_leg.core.config.with_settings) before anything starts: a
bad key or value exits 2 naming it. A run is identified by its settings and seed (``run_id``); a failed run
is a row with its ``error``; ``--resume`` runs only the ids not yet in the results; the client writes each
id once, whatever Dask retries after a worker died.

``results.parquet`` is a directory of parquet parts (``part-NNNNN.parquet``, each written whole then
renamed), which pandas and pyarrow read as one table: the varied keys in columns named by their keys,
``seed``, ``run_id``, every scalar metric of metrics.json, ``theta_hat_final[i]``, ``mass_hat_min_kg`` (the
smallest m1, m2 estimate over the run), ``wall_s``, ``worker_pid`` and ``error``. A list value (e.g.
``controller.theta_hat_0``) is stored as its JSON text.
"""

from __future__ import annotations

import hashlib
import itertools
import json
import math
import os
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

__all__ = ["FORCE_LIMIT_N", "Run", "SpecError", "SweepSpec", "load_spec", "run_one", "sweep"]

FORCE_LIMIT_N = 1.5
"""|force_err_last| at or above this (N) counts as a failed run in the maps (section 4's force claim)."""
FLUSH_ROWS = 50
"""Rows held before a part is written..."""
FLUSH_PERIOD_S = 2.0
"""...or this long after the last part (s): what a Ctrl-C or a crash can lose at most."""
DISTRIBUTIONS = ("uniform", "normal", "log_uniform")


class SpecError(Exception):
    """A bad spec (one line naming the file and key)."""


@dataclass(frozen=True)
class Run:
    """One run: its settings (``block.key=VALUE`` texts, in key order), the values by key, and its seed."""

    settings: tuple[str, ...]
    values: tuple[tuple[str, Any], ...]
    seed: int

    @property
    def run_id(self) -> str:
        text = json.dumps([list(self.values), self.seed], sort_keys=True, default=float)
        return hashlib.sha1(text.encode()).hexdigest()[:16]


@dataclass
class SweepSpec:
    """A validated spec: the base scenario's name, duration, and every run."""

    path: Path
    scenario: str
    duration_s: float
    runs: list[Run] = field(default_factory=list)
    keys: list[str] = field(default_factory=list)


def _value_text(value: Any) -> str:
    return json.dumps(value) if not isinstance(value, str) else value


def _draw(rng: Any, where: str, key: str, law: Any) -> float:
    if not isinstance(law, dict) or len(law) != 1 or next(iter(law)) not in DISTRIBUTIONS:
        raise SpecError(
            f"{where}: random.{key}: expected one of {{uniform: [lo, hi]}}, {{normal: [mu, sigma]}}, "
            f"{{log_uniform: [lo, hi]}}, got {law!r}"
        )
    ((name, args),) = law.items()
    if not (
        isinstance(args, list)
        and len(args) == 2
        and all(isinstance(a, (int, float)) and not isinstance(a, bool) for a in args)
    ):
        raise SpecError(f"{where}: random.{key}: {name} takes two numbers, got {args!r}")
    a, b = float(args[0]), float(args[1])
    if name == "uniform":
        if not a < b:
            raise SpecError(f"{where}: random.{key}: uniform needs lo < hi, got {args!r}")
        return float(rng.uniform(a, b))
    if name == "normal":
        if not b > 0:
            raise SpecError(f"{where}: random.{key}: normal needs sigma > 0, got {args!r}")
        return float(rng.normal(a, b))
    if not 0 < a < b:
        raise SpecError(f"{where}: random.{key}: log_uniform needs 0 < lo < hi, got {args!r}")
    return float(math.exp(rng.uniform(math.log(a), math.log(b))))


def load_spec(path: Path) -> SweepSpec:
    """Read and validate ``path``; every run's scenario is built once (SpecError naming the key)."""
    import numpy as np

    from sap_leg.core.config import ConfigError, load_scenario, read_yaml_mapping, with_settings

    where = str(path)
    try:
        data = read_yaml_mapping(path)
    except ConfigError as exc:
        raise SpecError(str(exc)) from None
    allowed = ("scenario", "duration_s", "seeds", "grid", "random")
    for key in data:
        if key not in allowed:
            raise SpecError(f"{where}: unknown key '{key}'; allowed keys: {', '.join(allowed)}")
    if "scenario" not in data:
        raise SpecError(f"{where}: key 'scenario' is required (a scenario name or file)")
    from sap_leg.core.config.robot import is_robot_scenario, load_robot_scenario

    robot = is_robot_scenario(str(data["scenario"]))
    try:
        base = None if robot else load_scenario(str(data["scenario"]))
        if robot:
            load_robot_scenario(str(data["scenario"]))
    except ConfigError as exc:
        raise SpecError(f"{where}: scenario: {exc}") from None
    duration = data.get("duration_s", 8.0)
    if isinstance(duration, bool) or not isinstance(duration, (int, float)) or not 0 < duration <= 3600:
        raise SpecError(f"{where}: duration_s: {duration!r} is not allowed; expected a number of seconds in (0, 3600]")
    seeds_spec = data.get("seeds", [0])
    if isinstance(seeds_spec, int) and not isinstance(seeds_spec, bool) and seeds_spec >= 1:
        seeds = list(range(seeds_spec))
    elif (
        isinstance(seeds_spec, list)
        and seeds_spec
        and all(isinstance(s, int) and not isinstance(s, bool) and 0 <= s < 2**31 for s in seeds_spec)
    ):
        seeds = list(dict.fromkeys(seeds_spec))
    else:
        raise SpecError(
            f"{where}: seeds: {seeds_spec!r} is not allowed; expected a count >= 1 or a list of integers in [0, 2^31)"
        )
    grid = data.get("grid") or {}
    if not isinstance(grid, dict):
        raise SpecError(f"{where}: grid: expected a mapping of block.key to a list of values")
    for key, values in grid.items():
        if not isinstance(values, list) or not values:
            raise SpecError(f"{where}: grid.{key}: expected a non-empty list of values, got {values!r}")
    random_spec = data.get("random") or {}
    if not isinstance(random_spec, dict):
        raise SpecError(f"{where}: random: expected a mapping with samples and block.key distributions")
    draws: list[dict[str, Any]] = [{}]
    if random_spec:
        samples = random_spec.get("samples")
        if isinstance(samples, bool) or not isinstance(samples, int) or samples < 1:
            raise SpecError(f"{where}: random.samples: {samples!r} is not allowed; expected an integer >= 1")
        draw_seed = random_spec.get("seed", 0)
        if isinstance(draw_seed, bool) or not isinstance(draw_seed, int) or draw_seed < 0:
            raise SpecError(f"{where}: random.seed: {draw_seed!r} is not allowed; expected an integer >= 0")
        laws = {k: v for k, v in random_spec.items() if k not in ("samples", "seed")}
        if not laws:
            raise SpecError(f"{where}: random: no block.key to draw")
        overlap = sorted(set(laws) & set(grid))
        if overlap:
            raise SpecError(f"{where}: random.{overlap[0]}: also in grid; a key is varied one way")
        rng = np.random.default_rng(draw_seed)
        draws = [{key: _draw(rng, where, key, law) for key, law in laws.items()} for _ in range(samples)]
    keys = [*grid, *(draws[0].keys())]
    if "plant.noise_seed" in keys:
        raise SpecError(f"{where}: plant.noise_seed: set by seeds, not by grid or random")
    spec = SweepSpec(path=path, scenario=str(data["scenario"]), duration_s=float(duration), keys=keys)
    checked: set[tuple[str, ...]] = set()
    for combo in itertools.product(*grid.values()) if grid else [()]:
        for drawn in draws:
            values = tuple(sorted({**dict(zip(grid, combo)), **drawn}.items()))
            settings = tuple(f"{k}={_value_text(v)}" for k, v in values)
            if settings not in checked:
                try:
                    if base is None:  # a robot scenario: robot.KEY or a leg block's KEY (the four legs')
                        load_robot_scenario(str(data["scenario"]), settings=list(settings))
                    else:
                        with_settings(base, list(settings), where=f"{where}: run {dict(values)}")
                except ConfigError as exc:
                    raise SpecError(f"{where}: run {dict(values)}: {exc}" if base is None else str(exc)) from None
                checked.add(settings)
            spec.runs.extend(Run(settings=settings, values=values, seed=seed) for seed in seeds)
    return spec


def run_one(scenario_name: str, duration_s: float, run: Run) -> dict[str, Any]:
    """One reference run (in a worker): its row. A failure is a row with ``error`` set, never a raise."""
    import numpy as np

    row: dict[str, Any] = {
        key: json.dumps(value) if isinstance(value, list) else value for key, value in run.values
    }  # a list as its text
    row.update({"seed": run.seed, "run_id": run.run_id, "error": ""})
    started = time.perf_counter()
    try:
        from sap_leg.core.config import load_scenario, with_settings
        from sap_leg.core.config.robot import is_robot_scenario
        from sap_leg.core.metrics import scenario_metrics
        from sap_leg.core.reference_run import simulate

        if is_robot_scenario(scenario_name):
            row.update(_robot_row(scenario_name, duration_s, run))
            row["wall_s"] = time.perf_counter() - started
            row["worker_pid"] = os.getpid()
            return row
        scenario = with_settings(load_scenario(scenario_name), [*run.settings, f"plant.noise_seed={run.seed}"])
        result = simulate(scenario=scenario, duration_s=duration_s)
        metrics = scenario_metrics(result.trace, scenario, duration_s=duration_s, wall_s=result.wall_s)
        for name, value in metrics.items():
            if isinstance(value, bool) or value is None or isinstance(value, (int, float)):
                row[name] = float("nan") if value is None else value
        for i, value in enumerate(metrics.get("theta_hat_final") or []):
            row[f"theta_hat_final[{i}]"] = value
        theta = result.trace["theta_hat"]
        row["mass_hat_min_kg"] = float(np.min(theta[:, [1, 3]])) if theta.size else float("nan")
    except Exception as exc:  # noqa: BLE001 - a failed run is a row, not the end of the sweep
        row["error"] = f"{type(exc).__name__}: {exc}".splitlines()[0][:500]
    row["wall_s"] = time.perf_counter() - started
    row["worker_pid"] = os.getpid()
    return row


def _robot_row(scenario_name: str, duration_s: float, run: Run) -> dict[str, Any]:
    """The quadruped's metrics as columns: the body's (``body.height_max_abs_error_m``, ...) and each leg's
    (``lf.force_err_last_N``, ...); a failure is an ``error``, as for a leg's run."""
    row: dict[str, Any] = {}
    try:
        from sap_leg.core.config.robot import load_robot_scenario
        from sap_leg.core.quadruped import quadruped_metrics, simulate_quadruped

        scenario = load_robot_scenario(scenario_name, settings=[*run.settings, f"plant.noise_seed={run.seed}"])
        result = simulate_quadruped(scenario, duration_s)
        metrics = quadruped_metrics(result, scenario, duration_s=duration_s)
        row["real_time_factor"] = metrics["real_time_factor"]
        for group in [("body", metrics["body"])] + list(metrics["legs"].items()):
            for name, value in group[1].items():
                if isinstance(value, bool) or value is None or isinstance(value, (int, float)):
                    row[f"{group[0]}.{name}"] = float("nan") if value is None else value
    except Exception as exc:  # noqa: BLE001 - a failed run is a row, not the end of the sweep
        row["error"] = f"{type(exc).__name__}: {exc}".splitlines()[0][:500]
    return row


def _note_lost_workers(
    client: Any, before: dict[str, set[str]], pid_of: dict[str, int], log: Any
) -> dict[str, set[str]]:
    """The runs each worker is processing now; a worker gone since ``before`` is reported on ``log`` with the
    runs it had in flight, which Dask runs again on another worker (the results hold each id once)."""
    now = {address: set(keys) for address, keys in client.processing().items()}
    for address in sorted(set(before) - set(now)):
        runs = sorted(before[address])
        pid = pid_of.get(address)
        print(
            f"[sweep] worker {address}{f' (pid {pid})' if pid else ''} left the cluster with "
            f"{len(runs)} runs in flight: {' '.join(runs) or '-'}; Dask runs them again on another worker",
            file=log,
            flush=True,
        )
    return now


def done_ids(results: Path) -> set[str]:
    """run_ids already in ``results`` (a directory of parquet parts)."""
    import pyarrow.parquet as pq

    ids: set[str] = set()
    for part in sorted(results.glob("part-*.parquet")):
        ids.update(pq.read_table(part, columns=["run_id"]).column("run_id").to_pylist())
    return ids


class _Parts:
    """Rows written as parquet parts, each whole (temporary name, then rename)."""

    def __init__(self, results: Path) -> None:
        self.results = results
        results.mkdir(parents=True, exist_ok=True)
        existing = sorted(results.glob("part-*.parquet"))
        self.next_index = 1 + max((int(p.stem.split("-")[1]) for p in existing), default=-1)
        self.rows: list[dict[str, Any]] = []
        self.flushed = time.monotonic()
        self.written = 0

    def add(self, row: dict[str, Any]) -> None:
        self.rows.append(row)
        if len(self.rows) >= FLUSH_ROWS or time.monotonic() - self.flushed >= FLUSH_PERIOD_S:
            self.flush()

    def flush(self) -> None:
        import pandas as pd

        self.flushed = time.monotonic()
        if not self.rows:
            return
        frame = pd.DataFrame(self.rows)
        path = self.results / f"part-{self.next_index:05d}.parquet"
        tmp = self.results / f".part-{self.next_index:05d}.parquet.tmp"
        frame.to_parquet(tmp, index=False)
        tmp.rename(path)
        self.next_index += 1
        self.written += len(self.rows)
        self.rows = []


def sweep(
    spec: SweepSpec,
    out: Path,
    *,
    workers: int | None = None,
    scheduler: str | None = None,
    resume: bool = False,
    progress: bool = True,
    log: Any = None,
) -> dict[str, Any]:
    """Run the spec's runs on Dask; returns a summary (runs, skipped as done, failed, wall time)."""
    import sys

    from dask.distributed import Client, LocalCluster, as_completed
    from tqdm import tqdm

    log = log or sys.stderr
    results = out / "results.parquet"
    if results.exists() and not resume and any(results.glob("part-*.parquet")):
        raise SpecError(f"{results} exists already; give --resume to run only what is missing, or another --out")
    done = done_ids(results) if resume and results.exists() else set()
    todo = [run for run in spec.runs if run.run_id not in done]
    parts = _Parts(results)
    started = time.monotonic()
    cluster = None
    failed = 0
    interrupted = False
    if scheduler:
        client = Client(scheduler, timeout="20s")
    else:
        n = workers or os.cpu_count() or 1
        cluster = LocalCluster(
            n_workers=n, threads_per_worker=1, processes=True, dashboard_address=None, silence_logs=40
        )
        client = Client(cluster)
    try:
        pid_of = client.run(os.getpid)
        pids = sorted(pid_of.values())
        print(
            f"[sweep] {len(spec.runs)} runs ({len(done)} done already, {len(todo)} to run) on {len(pids)} workers "
            f"({'scheduler ' + scheduler if scheduler else 'a LocalCluster'}; worker pids {' '.join(map(str, pids))})",
            file=log,
            flush=True,
        )
        futures = [
            client.submit(run_one, spec.scenario, spec.duration_s, run, key=f"run-{run.run_id}", pure=False, retries=3)
            for run in todo
        ]
        written: set[str] = set()
        bar = tqdm(total=len(todo), unit="run", disable=not progress, file=log, mininterval=0.5)
        in_flight: dict[str, set[str]] = {}
        try:
            for future in as_completed(futures):
                in_flight = _note_lost_workers(client, in_flight, pid_of, log)
                row = future.result()
                if row["run_id"] in written:
                    continue
                written.add(row["run_id"])
                failed += bool(row["error"])
                parts.add(row)
                bar.update(1)
        except KeyboardInterrupt:
            interrupted = True
        finally:
            bar.close()
            parts.flush()
    finally:
        client.close()
        if cluster is not None:
            cluster.close()
    return {
        "runs": len(spec.runs),
        "done_before": len(done),
        "ran": parts.written,
        "failed": failed,
        "interrupted": interrupted,
        "wall_s": time.monotonic() - started,
        "results": str(results),
    }
