#!/usr/bin/env bash
# Benchmark of the plant backends: median wall time and real-time factor of the 8 s stage12 scenario on
# the numba plant (compiled loop, blocks stepped) and on the MuJoCo plant, alternating in one process.
# Usage: bench_backends.sh [RUNS] [SCENARIO]
set -euo pipefail
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
"$root/scripts/setup.sh" > /dev/null
exec "$root/.venv/bin/sapleg" bench backends --runs "${1:-5}" --scenario "${2:-stage12}"
