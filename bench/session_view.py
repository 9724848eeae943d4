"""How long a DP participant waits for `GET /api/session` and a teach when the chain's
library is as big as the caps allow (issue 8, defect 11).

Why: one participant once taught 150 macros of 10 000 actions each; every later view of
the chain then took 0.8 s and each teach held SQLite's write lock 1.6 s, because loading
the library expanded every macro. The caps (experiment config: 40 macros per session,
400 per chain, 1000 actions per macro) bound the library, and loading now sizes each macro
once. Measured through the real app (TestClient, SQLite file, one process):

- the view and a teach with the chain's library at the cap: 399 committed macros of
  1000 actions each (nested: 10 actions, then 100 × that), plus the session's own;
- the same library loaded the old way (every macro expanded), in-process, for comparison.

Run: .venv/bin/python bench/session_view.py [--samples 30]
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

from fastapi.testclient import TestClient

from api_setup import committed_rows, participant_in_task
from common import Report, ms, summary
from natprog.api.main import create_app
from natprog.cli.server import migrate
from natprog.db.models import StudySession
from natprog.settings import Settings
from natprog.systems import DPLibrary
from natprog.systems.dp import Macro

ADMIN = {"Authorization": "Bearer bench"}
MACROS = 399  # one below the chain cap (400): the measured teach is the last one allowed


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--samples", type=int, default=30)
    args = parser.parse_args()
    started = time.perf_counter()
    tmp = Path(tempfile.mkdtemp())
    url = f"sqlite:///{tmp / 'natprog.db'}"
    migrate(url)
    settings = Settings(
        DATABASE_URL=url, NATPROG_ADMIN_TOKEN="bench", NATPROG_EMBEDDINGS=False,
        NATPROG_WORKERS=1, NATPROG_DATA_DIR=str(tmp),
    )  # fmt: skip
    report = Report(
        "session_view",
        "10. A DP session's view and teach with a library at the caps",
        __doc__.split("\n\n")[1],
    )
    with TestClient(create_app(settings)) as client:
        config = {"name": "bench", "conditions": ["dp"], "proposer": "naive"}
        entry = participant_in_task(client, ADMIN, config, "bench")
        headers = {"Authorization": f"Bearer {entry['token']}"}
        services = client.app.state.services
        with services.sessions() as db:
            session = db.get(StudySession, entry["session_id"])
            rows = [{"name": "base", "steps": ["input wood"] * 10, "meta": {}}]
            rows += [
                {"name": f"m{i}", "steps": ["base"] * 100, "meta": {}} for i in range(MACROS - 1)
            ]
            db.add_all(committed_rows(session, rows, system="dp", generation=1))
            db.commit()
        views = []
        for _ in range(args.samples):
            t0 = time.perf_counter()
            r = client.get("/api/session", headers=headers)
            views.append(time.perf_counter() - t0)
            assert r.status_code == 200 and len(r.json()["library"]) == MACROS
        size_kb = len(r.content) / 1000
        t0 = time.perf_counter()
        taught = client.post(
            "/api/session/dp/teach", json={"name": "mine", "program": ["m0"]}, headers=headers
        )
        teach = time.perf_counter() - t0
        assert taught.status_code == 200, taught.text
        full = client.post(
            "/api/session/dp/teach", json={"name": "more", "program": ["m1"]}, headers=headers
        )
        assert full.status_code == 409 and full.json()["code"] == "library_full", full.text
    macros = [Macro(r["name"], tuple(r["steps"])) for r in rows]
    t0 = time.perf_counter()
    library = DPLibrary(macros)
    load_new = time.perf_counter() - t0
    t0 = time.perf_counter()
    for name in library.macros:
        library.expand([name])
    load_old = time.perf_counter() - t0
    v = summary(views)
    report.table(
        "GET /api/session and teach, 399 macros of 1000 actions in the chain",
        ("figure", "value"),
        [
            ("GET /api/session median / p95", f"{ms(v['p50'])} / {ms(v['p95'])}"),
            ("GET /api/session body", f"{size_kb:.0f} kB"),
            ("teach (the 400th macro)", ms(teach)),
            ("the 401st teach", "409 library_full"),
            ("load the library: sizing each macro once (now)", ms(load_new)),
            ("load the library: expanding every macro (before)", ms(load_old)),
        ],
    )
    report.target("GET /api/session median at the caps", ms(v["p50"]), "< 200 ms",
                  v["p50"] < 0.2)  # fmt: skip
    report.data = {"views": views, "teach": teach, "load_new": load_new, "load_old": load_old,
                   "body_kb": size_kb}  # fmt: skip
    report.note("The machine is shared with other engineers' test runs: times are noisy.")
    report.save(time.perf_counter() - started)


if __name__ == "__main__":
    main()
