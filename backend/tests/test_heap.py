"""A started API process leaves its start-up objects out of later garbage collections.

Why: every full collection walks every tracked object while the whole process waits. Under
the 200-participant load an API process's full collections took 140–310 ms each (about
170,000 objects from its imports and app start), and every request in it stalled meanwhile
(bench/RESULTS.md §12d). Run in a fresh interpreter: the test process's own collector state
(pytest, earlier tests' apps) would say nothing about a served process's.
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

BACKEND = Path(__file__).resolve().parents[1]

PROBE = """
import gc, json, sys
from fastapi.testclient import TestClient
from natprog.api.main import create_app
from tests.api.conftest import make_settings
from tests.dbs import migrate

url = "sqlite:///" + sys.argv[1]
migrate(url)
before = gc.get_freeze_count()
with TestClient(create_app(make_settings(url))) as client:
    assert client.get("/api/health").status_code == 200
    frozen = gc.get_freeze_count()
    tracked = len(gc.get_objects())
    with TestClient(create_app(make_settings(url))):  # a second app: frozen once only
        again = gc.get_freeze_count()
print(json.dumps({"before": before, "frozen": frozen, "tracked": tracked, "again": again}))
"""


def test_start_up_objects_are_frozen_once(tmp_path) -> None:
    done = subprocess.run(
        [sys.executable, "-c", PROBE, str(tmp_path / "natprog.db")],
        cwd=BACKEND,
        capture_output=True,
        text=True,
        timeout=120,
        check=False,
    )
    assert done.returncode == 0, done.stderr[-2000:]
    got = json.loads(done.stdout.strip().splitlines()[-1])
    assert got["before"] == 0
    # The imports and the app: tens of thousands of objects, no longer walked by collections;
    # what is still walked is what came after start-up, a fraction of it.
    assert got["frozen"] > 50_000
    assert got["tracked"] < got["frozen"] / 4
    # Not frozen again: the second app's thousands of objects would have joined (frozen
    # objects that refcounting frees leave, so the count may only fall).
    assert got["again"] <= got["frozen"]
