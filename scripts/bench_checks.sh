#!/usr/bin/env bash
# What the closed graph's checks cost per message: the take with the publisher's gid (rcl via ctypes)
# against rclpy's, the publisher filter, the stamp check (sap_leg.tools.bench.checks). About 10 s.
set -euo pipefail
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
"$root/scripts/setup.sh" > /dev/null
export ROS_AUTOMATIC_DISCOVERY_RANGE=${ROS_AUTOMATIC_DISCOVERY_RANGE:-LOCALHOST}
exec "$root/.venv/bin/sapleg" bench checks "$@"
