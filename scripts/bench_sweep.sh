#!/usr/bin/env bash
# Benchmark of sapleg sweep: the 120-run sweep config/sweeps/bench_120.yaml on --workers 1 and
# --workers 2 (wall time of the whole command: process and worker start-up included), runs/s, and the
# ratio. Takes about 1.5 minutes.
set -euo pipefail
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
"$root/scripts/setup.sh" > /dev/null
work=$(mktemp -d "${TMPDIR:-/tmp}/sapleg-bench-sweep.XXXXXX")
trap 'rm -rf "$work"' EXIT
declare -A wall
for n in 1 2; do
  start=$(date +%s.%N)
  "$root/.venv/bin/sapleg" sweep "$root/config/sweeps/bench_120.yaml" --out "$work/w$n" --workers "$n" > "$work/w$n.txt" 2> /dev/null
  head -1 "$work/w$n.txt"
  wall[$n]=$(awk -v s="$start" -v e="$(date +%s.%N)" 'BEGIN{printf "%.1f", e - s}')
  echo "--workers $n: 120 runs in ${wall[$n]} s wall (command start to end, report included): $(awk -v w="${wall[$n]}" 'BEGIN{printf "%.2f", 120 / w}') runs/s"
done
echo "ratio --workers 2 / --workers 1: $(awk -v a="${wall[2]}" -v b="${wall[1]}" 'BEGIN{printf "%.2f", a / b}') (target <= 0.67)"
