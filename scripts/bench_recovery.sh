#!/usr/bin/env bash
# Benchmark of recovery on a live realtime graph (about 13 minutes for all cases, 5 runs of each
# restart): each node frozen 0.3, 1 and 2 s, the controller and the valve loop killed and started again
# (by hand, and by launch_graph --respawn); prints the table of the README's "When things go wrong".
# Usage: bench_recovery.sh [sapleg bench recovery options, e.g. --cases valve_loop:freeze:1 --restart-runs 1]
set -euo pipefail
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
"$root/scripts/setup.sh" > /dev/null
exec "$root/.venv/bin/sapleg" bench recovery "$@"
