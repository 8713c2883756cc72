#!/usr/bin/env bash
# Benchmark of the failure behaviours on a live realtime graph (about 2 minutes for 3 runs): safe
# state after a controller kill, launch_graph's notice, a restarted controller's rejoin, a killed
# recorder's lost tail. Usage: bench_failures.sh [RUNS]
set -euo pipefail
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
"$root/scripts/setup.sh" > /dev/null
exec "$root/.venv/bin/sapleg" bench failures --runs "${1:-3}"
