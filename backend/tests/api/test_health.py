"""A database that cannot take writes (full disk, full file, locked rows) gets a 503 saying so,
health and readiness report it, and the server recovers by itself (issue 8, defect 12)."""

from __future__ import annotations

import os
import subprocess
import uuid
from collections.abc import Iterator
from pathlib import Path

import pytest
from fastapi.testclient import TestClient
from sqlalchemy import event, text

from natprog.api.main import create_app
from natprog.cli.server import migrate
from tests.api.conftest import ADMIN, Participant, make_settings
from tests.dbs import backends, fresh_database

BIG = "x" * 150_000  # a large (but allowed) workspace: a few of these fill a small disk


@pytest.fixture(params=backends())
def own_app(request, tmp_path) -> Iterator[tuple[str, TestClient]]:
    """A fresh database and a server of its own: the faults below must not leak."""
    for url in fresh_database(request.param, tmp_path):
        with TestClient(create_app(make_settings(url)), raise_server_exceptions=False) as client:
            yield request.param, client


def started_participant(client: TestClient) -> Participant:
    body = {"name": "t", "conditions": ["dp"], "generations": 2, "proposer": "naive"}
    exp = client.post("/api/admin/experiments", json=body, headers=ADMIN).json()["id"]
    assert (
        client.post(
            f"/api/admin/experiments/{exp}/launch", json={"batches": 1}, headers=ADMIN
        ).status_code
        == 200
    )
    p = Participant(client, exp, f"p{uuid.uuid4().hex[:6]}")
    p.start_task()
    return p


def save(p: Participant, rev: int, fill: str = BIG):
    return p.client.put(
        "/api/session/workspace",
        json={"workspace": {"fill": f"{rev}{fill}"}, "base_rev": rev},
        headers=p.headers,
    )


def on_every_connection(client: TestClient, sql: str) -> None:
    """Run `sql` on every new connection of the app's engines, and start afresh."""
    services = client.app.state.services
    for engine in {services.engine, services.read_engine}:
        event.listen(engine, "connect", lambda conn, _rec, sql=sql: conn.cursor().execute(sql))
        engine.dispose()


def test_health_and_ready_say_ok_when_all_is_well(own_app) -> None:
    _, client = own_app
    r = client.get("/api/health")
    assert r.status_code == 200 and r.json()["database"] == "ok", r.text
    r = client.get("/api/ready")
    # embeddings are off in tests: ready as soon as the database is.
    assert r.status_code == 200 and r.json() == {
        "ready": True,
        "database": "ok",
        "embeddings": "disabled",
    }


def test_a_write_the_database_refuses_is_a_503_and_health_says_so(own_app) -> None:
    """SQLite: the database file at its size limit (`PRAGMA max_page_count`, as a full disk
    looks to SQLite: SQLITE_FULL). Postgres: a row another transaction holds, with a lock
    timeout (an OperationalError of Postgres's own)."""
    kind, client = own_app
    p = started_participant(client)
    services = client.app.state.services
    holder = None
    if kind == "sqlite":
        with services.engine.connect() as conn:
            pages = conn.execute(text("PRAGMA page_count")).scalar_one()
            conn.rollback()
        on_every_connection(client, f"PRAGMA max_page_count = {pages + 1}")
    else:
        on_every_connection(client, "SET lock_timeout = '200ms'")
        holder = services.engine.connect()
        holder.execute(text("SELECT id FROM sessions WHERE token = :t FOR UPDATE"), {"t": p.token})
    try:
        r = save(p, 0)
        assert r.status_code == 503, r.text
        assert r.headers["Retry-After"] == "5"
        expected = "storage is full" if kind == "sqlite" else "database is busy"
        assert expected in r.json()["detail"] and "nothing was saved" in r.json()["detail"]
        health = client.get("/api/health")
        assert health.status_code == 503 and health.json()["status"] == "degraded"
        assert health.json()["database"].startswith("failing:"), health.json()
        assert client.get("/api/ready").status_code == 503
        # Reads still work: the participant sees their session.
        assert p.get("/api/session").status_code == 200
    finally:
        if holder is not None:
            holder.rollback()
            holder.close()
    if kind == "sqlite":
        on_every_connection(client, "PRAGMA max_page_count = 1073741823")
    r = save(p, 0)
    assert r.status_code == 200, r.text  # nothing of the refused save was kept: rev 0 → 1
    assert client.get("/api/health").json()["database"] == "ok"
    assert client.get("/api/ready").status_code == 200


def _can_mount() -> bool:
    return os.geteuid() == 0 and Path("/proc/filesystems").read_text().find("tmpfs") >= 0


@pytest.mark.skipif(not _can_mount(), reason="mounting a tmpfs needs root")
def test_sqlite_on_a_really_full_disk(tmp_path) -> None:
    """The real thing: the database on a 4 MB tmpfs that a file fills up; freeing the space
    heals the server without a restart."""
    mount = tmp_path / "disk"
    mount.mkdir()
    subprocess.run(["mount", "-t", "tmpfs", "-o", "size=4m", "tmpfs", str(mount)], check=True)
    try:
        url = f"sqlite:///{mount / 'natprog.db'}"
        migrate(url)
        with TestClient(create_app(make_settings(url)), raise_server_exceptions=False) as client:
            p = started_participant(client)
            assert client.get("/api/health").json()["database"] == "ok"
            filler = mount / "filler"
            free = os.statvfs(mount).f_bavail * os.statvfs(mount).f_frsize
            filler.write_bytes(b"\0" * max(0, free - 400_000))
            rev, statuses = 0, []
            for _ in range(20):
                r = save(p, rev)
                statuses.append(r.status_code)
                if r.status_code != 200:
                    break
                rev = r.json()["workspace_rev"]
            assert statuses[-1] == 503, statuses
            assert "storage is full" in r.json()["detail"]
            health = client.get("/api/health")
            assert health.status_code == 503 and "failing" in health.json()["database"]
            assert p.get("/api/session").status_code == 200
            filler.unlink()
            r = save(p, rev)
            assert r.status_code == 200, r.text
            assert client.get("/api/health").status_code == 200
    finally:
        subprocess.run(["umount", "-l", str(mount)], check=False)


def test_ready_waits_for_the_embedding_model_when_it_is_on(database_url, monkeypatch) -> None:
    """With embeddings on, /api/ready is 503 until the model is loaded (the loading itself is
    stubbed: the real model takes seconds and hundreds of MB)."""
    from natprog.api.services import Services
    from natprog.embeddings import default_embedder

    monkeypatch.setattr(Services, "_warm_embeddings", lambda self: None)
    embedder = default_embedder()
    monkeypatch.setattr(embedder, "_model", None)
    settings = make_settings(database_url).model_copy(update={"embeddings": True})
    with TestClient(create_app(settings)) as client:
        r = client.get("/api/ready")
        assert r.status_code == 503 and r.json()["embeddings"] == "loading", r.text
        assert client.get("/api/health").status_code == 200  # alive, just not ready
        monkeypatch.setattr(embedder, "_model", object())
        r = client.get("/api/ready")
        assert r.status_code == 200 and r.json()["embeddings"] == "ok", r.text
