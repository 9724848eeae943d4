"""Postgres connections are pinged only after sitting idle in the pool (db/base.py).

Why it matters: SQLAlchemy's pool_pre_ping made a round trip to Postgres on every checkout,
one to three per request; a connection that was in use a moment ago needs none. One idle
long enough to have been cut off (a Postgres restart, an idle timeout) must still be found
dead before a request uses it.
"""

from __future__ import annotations

import time
from collections.abc import Iterator

import pytest
from sqlalchemy import text
from sqlalchemy.engine import Engine

from natprog.db import base, make_engine
from tests.dbs import PG_ADMIN_URL, postgres_reachable

pytestmark = pytest.mark.skipif(not postgres_reachable(), reason="needs Postgres")


@pytest.fixture()
def engine() -> Iterator[Engine]:
    engine = make_engine(PG_ADMIN_URL, pool_size=2, max_overflow=0)
    yield engine
    engine.dispose()


def count_pings(engine: Engine, monkeypatch: pytest.MonkeyPatch) -> list[int]:
    pings: list[int] = []
    real = engine.dialect.do_ping

    def counted(dbapi_conn: object) -> bool:
        pings.append(1)
        return real(dbapi_conn)

    monkeypatch.setattr(engine.dialect, "do_ping", counted)
    return pings


def backend_pid(engine: Engine) -> int:
    with engine.connect() as conn:
        return int(conn.execute(text("SELECT pg_backend_pid()")).scalar_one())


def test_a_connection_in_steady_use_is_not_pinged(
    engine: Engine, monkeypatch: pytest.MonkeyPatch
) -> None:
    pings = count_pings(engine, monkeypatch)
    pids = {backend_pid(engine) for _ in range(20)}
    assert len(pids) == 1  # last in, first out: one connection served all 20
    assert pings == []


def test_an_idle_connection_is_pinged_once(engine: Engine, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(base, "PING_AFTER_IDLE_SECONDS", 0.05)
    pings = count_pings(engine, monkeypatch)
    backend_pid(engine)
    time.sleep(0.1)
    backend_pid(engine)
    backend_pid(engine)
    assert len(pings) == 1


def test_an_idle_connection_cut_off_by_the_server_is_replaced(
    engine: Engine, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setattr(base, "PING_AFTER_IDLE_SECONDS", 0.05)
    old = backend_pid(engine)
    admin = make_engine(PG_ADMIN_URL)
    try:
        with admin.connect() as conn:
            conn.execute(text("SELECT pg_terminate_backend(:pid)"), {"pid": old})
    finally:
        admin.dispose()
    time.sleep(0.1)
    new = backend_pid(engine)  # no error: the ping found it dead, a new one was made
    assert new != old
    with engine.begin() as conn:  # and the connection works for a transaction
        assert conn.execute(text("SELECT 1")).scalar_one() == 1
