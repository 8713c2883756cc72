#!/usr/bin/env bash
# The main job: set up (if needed), run the paper's scenarios and write the reports under out/demo/.
#   out/demo/<scenario>/metrics.json, trace.npz, *.png   for exact, fixed, stage1, stage12
# Extra arguments go to every `sapleg simulate` (e.g. --duration 12).
set -euo pipefail
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
"$root/scripts/setup.sh"
cd "$root"
for scenario in exact fixed stage1 stage12; do
  "$root/.venv/bin/sapleg" simulate --scenario "$scenario" --out "out/demo/$scenario" "$@"
done
"$root/.venv/bin/python" -m sap_leg.tools.summary out/demo/exact out/demo/fixed out/demo/stage1 out/demo/stage12
echo "[demo] reports in $root/out/demo/"
