"""What a node's process loads before the graph starts: every node imports its module and runs its block's
compiled kernel once (as it does to load numba's cache). Nothing heavy that the 1 kHz path never uses may
come in with it: scipy costs 0.35 s of CPU at each node's start once installed (numba imports it, and its
first cached kernel loads scipy.linalg), so the venv must not hold it (requirements-nodeps.txt says how)."""

from __future__ import annotations

import subprocess
import sys

HEAVY = ("scipy", "matplotlib", "pandas", "dask", "mujoco", "yourdfpy", "trimesh")

PROBE = """
import sys
import numpy as np
from sap_leg.core.config import load_scenario
import sap_leg.nodes.controller, sap_leg.nodes.coordinator, sap_leg.nodes.plant, sap_leg.nodes.valve_loop
from sap_leg.core.plant import make_plant
s = load_scenario("stage12")
make_plant(s.plant, 1e-3).step(np.zeros(2))  # the first cached kernel: numba's target is set up here
print(" ".join(sorted({m.split(".")[0] for m in sys.modules})))
"""


def test_no_node_loads_scipy_or_other_heavy_packages_at_start() -> None:
    result = subprocess.run([sys.executable, "-c", PROBE], capture_output=True, text=True, check=False, timeout=120)
    assert result.returncode == 0, result.stderr
    loaded = set(result.stdout.split())
    assert "numba" in loaded and "rclpy" in loaded  # the probe did load what a node loads
    assert loaded.isdisjoint(HEAVY), sorted(loaded & set(HEAVY))
