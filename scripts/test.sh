#!/usr/bin/env bash
# Set up (if needed), run the gates (ruff, mypy, the docs' strict build) and the test suite; extra arguments go to pytest.
#   scripts/test.sh           the whole suite (what CI runs: .ci/run), in two parts: every test but the
#                             realtime ones on both cores (pytest-xdist, -n 2 --dist worksteal), then the
#                             realtime ones alone (a realtime graph beside another test would not hold
#                             realtime: its verdict says so)
#   scripts/test.sh --quick   between edits: the unit tests and one lockstep graph (-m "unit or smoke", -n 2)
# --dist worksteal: a worker that has run its share takes tests queued for the other. xdist's default (load)
# queues tests for a worker ahead and never moves them: in a fresh clone of c93678f the part took 1005 s, and
# a second run showed why: one worker had finished its tests at 212 s and idled while the other ran the graph
# tests alone (62 still queued for it at 760 s); worksteal, same clone: 683 s, both workers done within 5 s.
# --quick (unit tests, one graph) is balanced either way (worksteal/load 0.98 and 1.20 in two alternating
# pairs), so it keeps the default.
# Exit status: 0 when every part passed, else 1 (a gate, a part that failed, or nothing collected at all).
# Each part lists its 15 slowest tests (--durations) and says how long it took.
set -uo pipefail
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
quick=0
if [ "${1:-}" = --quick ]; then
  quick=1; shift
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
# the documentation site, strictly: a broken link or anchor, a page out of the navigation, a config key with
# no meaning or unit, a docstring of sap_leg.core the API reference cannot read
echo "[test] scripts/docs.sh --build"
if ! "$root/scripts/docs.sh" --build; then
  echo "[test] the docs' strict build failed: its WARNING lines say where" >&2
  exit 1
fi
failed=0 collected=0
part() {  # name, pytest arguments...: one run of pytest; a part that collects nothing is not a failure
  local name=$1 started status; shift
  started=$(date +%s)
  echo "[test] $name: pytest $*"
  "$root/.venv/bin/python" -m pytest test --durations=15 "$@"
  status=$?
  echo "[test] $name: pytest status $status in $(( $(date +%s) - started )) s"
  case "$status" in 0) collected=1;; 5) ;; *) collected=1; failed=1;; esac
}
if [ "$quick" = 1 ]; then
  part quick -n 2 -m "unit or smoke" "$@"
else
  part "everything but realtime" -n 2 --dist worksteal -m "not realtime" "$@"
  part realtime -m realtime "$@"
fi
if [ "$collected" = 0 ]; then
  echo "[test] pytest collected no tests: counted as a failure" >&2
  exit 1
fi
exit "$failed"
