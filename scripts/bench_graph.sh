#!/usr/bin/env bash
# Benchmark of the node graph (lockstep speed, realtime rates/jitter/latency/CPU, ping-pong floor).
# Takes about a minute. Options go to python -m sap_leg.tools.bench_graph (--help).
set -euo pipefail
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
"$root/scripts/setup.sh" > /dev/null
exec "$root/.venv/bin/python" -m sap_leg.tools.bench_graph "$@"
