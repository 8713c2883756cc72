#!/usr/bin/env bash
# Set up (if needed) and run the whole test suite; extra arguments go to pytest.
# Exit status is pytest's, except that "no tests collected" (pytest's 5) counts as a failure.
set -uo pipefail
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
"$root/scripts/setup.sh" || exit 1
cd "$root"
"$root/.venv/bin/python" -m pytest test "$@"
status=$?
if [ "$status" -eq 5 ]; then
  echo "[test] pytest collected no tests: counted as a failure" >&2
  exit 1
fi
exit "$status"
