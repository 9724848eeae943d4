"""`natprog serve` refuses API processes whose pools alone exceed Postgres's connections.

Why: under a burst each API process opens up to NATPROG_DB_POOL_SIZE + NATPROG_DB_MAX_OVERFLOW
connections; past max_connections Postgres answers "too many clients" and participants get
503s. Refused at start, the operator sees the arithmetic instead.
"""

from __future__ import annotations

from concurrent.futures import ThreadPoolExecutor

import pytest
import typer
from fastapi.testclient import TestClient

from natprog.api.main import create_app
from natprog.cli.server import _check_connection_budget
from natprog.db import make_engine
from natprog.db.base import connection_limit
from natprog.settings import Settings
from tests.api.conftest import make_settings
from tests.jobs.rq_fixtures import launch, pg_url  # noqa: F401 -- fixture


def _settings(url: str, pool: int, overflow: int) -> Settings:
    return Settings(DATABASE_URL=url, NATPROG_DB_POOL_SIZE=pool, NATPROG_DB_MAX_OVERFLOW=overflow)  # type: ignore[call-arg]


def test_the_limit_is_max_connections_less_the_reserved(pg_url: str) -> None:  # noqa: F811
    engine = make_engine(pg_url, pool_size=1, max_overflow=0)
    try:
        with engine.connect() as conn:
            total = int(conn.exec_driver_sql("SHOW max_connections").scalar_one())
        limit = connection_limit(engine)
    finally:
        engine.dispose()
    assert limit is not None and 0 < limit < total


def test_pools_beyond_the_limit_are_refused_with_the_arithmetic(pg_url: str) -> None:  # noqa: F811
    engine = make_engine(pg_url, pool_size=1, max_overflow=0)
    limit = connection_limit(engine)
    engine.dispose()
    assert limit is not None
    with pytest.raises(typer.BadParameter) as err:
        _check_connection_budget(_settings(pg_url, limit // 2, 1), processes=2)
    assert f"more than the {limit} Postgres accepts" in str(err.value)
    # The documented deployment (2 processes × the default 5 + 5) fits.
    _check_connection_budget(_settings(pg_url, 5, 5), processes=2)


def test_sqlite_is_not_checked(tmp_path) -> None:
    _check_connection_budget(_settings(f"sqlite:///{tmp_path}/x.db", 500, 500), processes=1)


def test_a_burst_on_the_entry_page_does_not_exhaust_a_small_pool(pg_url: str) -> None:  # noqa: F811
    """60 first-page loads at once on 2 connections: every one answered. The page's session
    was a yield dependency, closed in a thread-pool call of its own; with the threads all
    waiting for a connection, nobody could close one, and each load failed with a 503 after
    the pool timeout (the 200-participant run's 70 errors)."""
    settings = make_settings(
        pg_url, NATPROG_DB_POOL_SIZE=2, NATPROG_DB_MAX_OVERFLOW=0, NATPROG_DB_POOL_TIMEOUT=3
    )
    with TestClient(create_app(settings)) as client:
        exp = launch(client)
        with ThreadPoolExecutor(60) as pool:
            codes = list(
                pool.map(
                    lambda _: client.get(f"/api/experiments/{exp}/public").status_code, range(60)
                )
            )
    assert codes == [200] * 60, {c: codes.count(c) for c in set(codes)}
