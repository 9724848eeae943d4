#!/usr/bin/env bash
# End-to-end tests from a fresh clone, given the repository's .venv (make test / make run
# creates it): installs this package, builds the web app when it is missing or older than its
# sources, and runs Playwright against the real server with the system Chromium.
#   e2e/run.sh                    all tests (perf figures included, printed and in artifacts/perf.json)
#   e2e/run.sh console.spec.ts    one file; any Playwright arguments pass through
#   e2e/run.sh --project=perf --no-deps   only the performance figures
set -euo pipefail
cd "$(dirname "$0")"
HERE=$(pwd)
ROOT=$(cd .. && pwd)

if [ ! -x "$ROOT/.venv/bin/natprog" ]; then
  echo "e2e: $ROOT/.venv/bin/natprog is missing: create the server's venv first (make test)" >&2
  exit 1
fi
if [ ! -x "${CHROMIUM:-/usr/bin/chromium}" ]; then
  echo "e2e: installing Debian's chromium (Playwright's own browser downloads do not work here)"
  if [ "$(id -u)" = 0 ]; then apt-get update -qq && apt-get install -y -qq chromium; else sudo apt-get update -qq && sudo apt-get install -y -qq chromium; fi
fi

# The test package (Playwright 1.66 without its browsers, adm-zip), exactly as locked.
if [ ! -d node_modules/@playwright/test ] || [ package-lock.json -nt node_modules/.package-lock.json ]; then
  PLAYWRIGHT_SKIP_BROWSER_DOWNLOAD=1 npm ci --no-audit --no-fund
fi

# The web app the server serves from frontend/dist.
FRONTEND="$ROOT/frontend"
if [ ! -f "$FRONTEND/dist/index.html" ] || [ -n "$(find "$FRONTEND/src" "$FRONTEND/index.html" "$FRONTEND/package.json" "$FRONTEND/vite.config.ts" -newer "$FRONTEND/dist/index.html" -print -quit)" ]; then
  echo "e2e: building the web app"
  (cd "$FRONTEND" && { [ -d node_modules ] || npm ci --no-audit --no-fund; } && npm run build)
fi

# A fresh database (and data folder) for this run, removed afterwards.
rm -rf "$HERE/artifacts"
export NATPROG_E2E_DIR
NATPROG_E2E_DIR=$(mktemp -d "${TMPDIR:-/tmp}/natprog-e2e-XXXXXX")
trap 'rm -rf "$NATPROG_E2E_DIR"' EXIT
npx playwright test "$@"
