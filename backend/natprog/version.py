"""Which software wrote something: the package version and, when known, the git commit.

Exports record it so that an analysis can say which server produced its data. The commit
comes from `NATPROG_GIT_COMMIT` (set it when building an image, which has no .git) or from
the checkout the package runs from; it is None when neither is there.
"""

from __future__ import annotations

import os
import subprocess
from functools import lru_cache
from importlib import metadata
from pathlib import Path

SOURCE = Path(__file__).resolve().parent


def package_version() -> str:
    try:
        return metadata.version("natprog")
    except metadata.PackageNotFoundError:
        return "unknown"


@lru_cache(maxsize=1)
def git_commit() -> str | None:
    from_env = os.environ.get("NATPROG_GIT_COMMIT", "").strip()
    if from_env:
        return from_env
    try:
        out = subprocess.run(
            ["git", "-C", str(SOURCE), "rev-parse", "HEAD"],
            capture_output=True,
            text=True,
            timeout=5,
            check=True,
        )
    except (OSError, subprocess.SubprocessError):
        return None
    commit = out.stdout.strip()
    return commit or None


def software() -> dict[str, str | None]:
    return {"package": "natprog", "version": package_version(), "git_commit": git_commit()}
