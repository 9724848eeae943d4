#!/usr/bin/env bash
# Fails when the committed client (src/client/openapi.json, schema.ts) is stale: the server's
# schema changed and `make client` was not run. Run by `make test-frontend` and `make lint`.
set -euo pipefail
cd "$(dirname "$0")/.."
TMP=$(mktemp -d)
trap 'rm -rf "$TMP"' EXIT
bash scripts/gen-client.sh "$TMP"
status=0
for f in openapi.json schema.ts defaults.ts; do
  if ! diff -q "src/client/$f" "$TMP/$f" >/dev/null 2>&1; then
    echo "check-client: src/client/$f is stale: the server's API changed; run 'make client' and commit it" >&2
    diff -u "src/client/$f" "$TMP/$f" | head -40 >&2 || true
    status=1
  fi
done
[ $status -eq 0 ] && echo "check-client: src/client matches the server's OpenAPI schema"
exit $status
