#!/usr/bin/env bash
# Benchmark of the recorder (loss in lockstep and realtime) and of `sapleg analyze` on a 60 s realtime
# recording against the floor of merely iterating the bag with rosbags. Takes about 2 minutes.
set -euo pipefail
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
"$root/scripts/setup.sh" > /dev/null
exec "$root/.venv/bin/sapleg" bench tools "$@"
