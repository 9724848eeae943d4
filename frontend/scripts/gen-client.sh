#!/usr/bin/env bash
# Regenerate the typed API client from the server's OpenAPI schema:
#   scripts/gen-client.sh [OUT_DIR]    (default src/client; OUT_DIR lets the check write elsewhere)
# The schema is dumped from the FastAPI app itself (no server needed), then openapi-typescript
# writes the types that src/client/index.ts (openapi-fetch) and the rest of the app use.
set -euo pipefail
cd "$(dirname "$0")/.."
OUT=${1:-src/client}
PY=${PYTHON:-../.venv/bin/python}
mkdir -p "$OUT"
"$PY" scripts/dump_openapi.py "$OUT/openapi.json"
npx --no-install openapi-typescript "$OUT/openapi.json" -o "$OUT/schema.ts" --alphabetize --root-types --root-types-no-schema-prefix --root-types-keep-casing --enum-values >/dev/null
node scripts/gen-defaults.mjs "$OUT/openapi.json" "$OUT/defaults.ts"
