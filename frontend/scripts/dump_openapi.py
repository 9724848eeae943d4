"""Write the server's OpenAPI schema, as the app builds it, to a file (no server, no database).

Used by `make client` to regenerate the TypeScript client, and by scripts/check-client.sh to
fail the tests when the committed client no longer matches the server.
"""

import json
import sys
from pathlib import Path
from typing import Any

from natprog.api.main import create_app


def name_split_schemas(schema: dict[str, Any]) -> dict[str, Any]:
    """FastAPI writes a model that is both sent and received (ExperimentConfig, Question) as
    two schemas, `X-Input` (defaults optional: a client may omit them) and `X-Output` (every
    field required: the server always sends it). `-` makes an invalid TypeScript name, so the
    client calls them `XInput` (request bodies) and `X` (what the app reads)."""
    names = schema.get("components", {}).get("schemas", {})
    renames = {
        old: old.removesuffix("-Output")
        if old.endswith("-Output")
        else old[: -len("-Input")] + "Input"
        for old in names
        if old.endswith(("-Input", "-Output"))
    }
    clash = [new for new in renames.values() if new in names]
    if clash:
        raise SystemExit(
            f"dump_openapi: renamed schemas clash with existing ones: {clash}"
        )
    text = json.dumps(schema)
    for old, new in renames.items():
        text = text.replace(
            f'"#/components/schemas/{old}"', f'"#/components/schemas/{new}"'
        )
    renamed = json.loads(text)
    schemas = renamed["components"]["schemas"]
    renamed["components"]["schemas"] = {
        renames.get(k, k): v for k, v in schemas.items()
    }
    return renamed


def main(out: str) -> None:
    schema = name_split_schemas(create_app().openapi())
    Path(out).write_text(
        json.dumps(schema, indent=2, sort_keys=True, ensure_ascii=False) + "\n"
    )


if __name__ == "__main__":
    main(sys.argv[1])
