#!/usr/bin/env bash
# Benchmark of the quadruped's graph: the whole launch_graph.sh --robot quadruped of 8 s of quadruped_trot
# in lockstep, recorded, in each process layout (10 processes, --composed-legs, --composed), 3 times each
# (about 2.5 minutes a round here), each leg against the in-process robot.
# Usage: bench_robot.sh [sapleg bench robot options, e.g. --runs 1]
set -euo pipefail
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
"$root/scripts/setup.sh" > /dev/null
exec "$root/.venv/bin/sapleg" bench robot "$@"
