#!/usr/bin/env bash
# Benchmark of the reference run: median wall time and real-time factor of the 8 s stage12 scenario
# over several runs in one process (numba compilation excluded). Usage: bench_simulate.sh [RUNS] [SCENARIO]
set -euo pipefail
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
"$root/scripts/setup.sh" > /dev/null
exec "$root/.venv/bin/sapleg" bench simulate --runs "${1:-9}" --scenario "${2:-stage12}"
