#!/usr/bin/env bash
# The documentation site (docs/, mkdocs.yml):
#   scripts/docs.sh            build it and serve it on http://127.0.0.1:8000 (rebuilt on every change)
#   scripts/docs.sh --build    build it into out/site/ strictly (what scripts/test.sh runs: a broken link, an
#                              anchor that is not there, a page missing from the navigation fails it)
set -euo pipefail
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
[ -x "$root/.venv/bin/mkdocs" ] || "$root/scripts/setup.sh" >&2
cd "$root"
case "${1:-}" in
  --build) exec "$root/.venv/bin/mkdocs" build --strict --clean ;;
  "") exec "$root/.venv/bin/mkdocs" serve --strict --dev-addr 127.0.0.1:8000 ;;
  *) echo "docs.sh: unknown argument '$1'; expected --build or nothing" >&2; exit 2 ;;
esac
