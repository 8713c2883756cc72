#!/usr/bin/env bash
# Benchmark of the node graph in one run: realtime (rates by receive time, samples answered once, latency,
# safe-state currents, CPU, analysis) at normal priority and SCHED_FIFO 20, for one process per node and
# --composed (and a git revision's graph with --before REV); lockstep wall and identity; the floors
# (ping-pong, the graph's messaging with no work); tools beside a realtime graph. About 10 minutes
# (15 with --before). Options go to sapleg bench graph (--help).
set -euo pipefail
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
"$root/scripts/setup.sh" > /dev/null
exec "$root/.venv/bin/sapleg" bench graph "$@"
