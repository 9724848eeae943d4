"""The planner's worker processes must start in milliseconds: no torch behind their imports."""

from __future__ import annotations

import subprocess
import sys

CHECK = """
import sys
import natprog.craftlite, natprog.systems, natprog.planning.search, natprog.planning.baseline
import natprog.embeddings  # cheap too: the model is only loaded on first use
print(",".join(m for m in sys.argv[1:] if m in sys.modules) or "clean")
"""


def _loaded(*modules: str) -> str:
    out = subprocess.run(
        [sys.executable, "-c", CHECK, *modules],
        capture_output=True,
        text=True,
        check=True,
        timeout=60,
    )
    return out.stdout.strip()


def test_core_and_embeddings_import_without_torch() -> None:
    assert _loaded("torch", "sentence_transformers", "transformers") == "clean"


def test_the_check_sees_what_was_imported() -> None:
    # Guards the test above against passing vacuously: numpy is imported by the embedder module.
    assert _loaded("torch", "numpy") == "numpy"
