#!/usr/bin/env bash
# Set up (if needed), run the gates (ruff, mypy) and the test suite; extra arguments go to pytest.
#   scripts/test.sh           the whole suite (what CI runs: .ci/run)
#   scripts/test.sh --quick   between edits: no realtime graph, no fresh install (-m "not realtime and not install")
# Exit status is pytest's, except that "no tests collected" (pytest's 5) counts as a failure. The 15 slowest
# tests are listed at the end (--durations).
set -uo pipefail
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
quick=()
if [ "${1:-}" = --quick ]; then
  quick=(-m "not realtime and not install"); shift
fi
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
started=$(date +%s)
"$root/.venv/bin/python" -m pytest test --durations=15 "${quick[@]}" "$@"
status=$?
echo "[test] pytest took $(( $(date +%s) - started )) s${quick:+ (--quick)}"
if [ "$status" -eq 5 ]; then
  echo "[test] pytest collected no tests: counted as a failure" >&2
  exit 1
fi
exit "$status"
