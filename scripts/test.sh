#!/usr/bin/env bash
# Set up (if needed), run the gates (ruff, mypy) and the whole test suite; extra arguments go to pytest.
# Exit status is pytest's, except that "no tests collected" (pytest's 5) counts as a failure.
set -uo pipefail
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
"$root/scripts/setup.sh" || exit 1
cd "$root"
# the gates before the tests: lint and format (ruff), types (mypy: strict on core, checked on the package)
for gate in "ruff check ." "ruff format --check ." "mypy --strict src/sap_leg/core" "mypy"; do
  echo "[test] $gate"
  # shellcheck disable=SC2086  # the gate's words are its arguments
  if ! "$root/.venv/bin/"$gate; then
    echo "[test] '$gate' failed: fix it before the tests run (ruff format . rewrites the layout)" >&2
    exit 1
  fi
done
"$root/.venv/bin/python" -m pytest test "$@"
status=$?
if [ "$status" -eq 5 ]; then
  echo "[test] pytest collected no tests: counted as a failure" >&2
  exit 1
fi
exit "$status"
