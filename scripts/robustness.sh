#!/usr/bin/env bash
# Robustness of the control (issue 5): stage12 against sensor noise, 1 ms of extra torque_command
# delay, a ground stiffness step 2e5 -> 5e4 N/m mid-run and the ground 3 cm off, each an 8 s reference
# run on the graph's schedule; prints the table of the README and writes out/robustness/robustness.json.
#   scripts/robustness.sh [--duration S] [--out DIR] [--stress: also harder cases, to show the margins]
set -euo pipefail
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
"$root/scripts/setup.sh" > /dev/null
cd "$root"
exec "$root/.venv/bin/sapleg" robustness "$@"
