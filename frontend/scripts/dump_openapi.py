"""Write the server's OpenAPI schema, as the app builds it, to a file (no server, no database).

Used by `make client` to regenerate the TypeScript client, and by scripts/check-client.sh to
fail the tests when the committed client no longer matches the server.
"""

import json
import sys
from pathlib import Path

from natprog.api.main import create_app


def main(out: str) -> None:
    schema = create_app().openapi()
    Path(out).write_text(json.dumps(schema, indent=2, sort_keys=True, ensure_ascii=False) + "\n")


if __name__ == "__main__":
    main(sys.argv[1])
