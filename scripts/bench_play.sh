#!/usr/bin/env bash
# Benchmark of bag play (a full realtime recording at 1x and 2x: rate achieved, how late each message
# went out), replay (wall time for the 8 s lockstep recording, per node) and the Foxglove server (its CPU
# beside a realtime graph, with and without a client). Takes about 3 minutes.
set -euo pipefail
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
"$root/scripts/setup.sh" > /dev/null
exec "$root/.venv/bin/sapleg" bench play "$@"
