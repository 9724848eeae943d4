"""Real databases for the tests: a migrated SQLite file, and the Postgres at 127.0.0.1:5432.

Postgres is used whenever it is reachable (it is on every machine of this project's kind and
in CI, where its absence is a failure, not a skip).
"""

from __future__ import annotations

import os
import uuid
from collections.abc import Iterator
from pathlib import Path

import pytest
from sqlalchemy import text

from natprog.cli.server import migrate
from natprog.db import Base, make_engine

PG_ADMIN_URL = os.environ.get("NATPROG_TEST_PG", "postgresql+psycopg://root@127.0.0.1:5432/test")


def postgres_reachable() -> bool:
    try:
        engine = make_engine(PG_ADMIN_URL)
        with engine.connect() as conn:
            conn.execute(text("SELECT 1"))
        engine.dispose()
        return True
    except Exception:
        return False


def backends() -> list:
    params = [pytest.param("sqlite", id="sqlite")]
    if postgres_reachable():
        params.append(pytest.param("postgres", id="postgres"))
    elif os.environ.get("CI"):
        raise RuntimeError(f"Postgres is not reachable at {PG_ADMIN_URL} in CI")
    return params


def fresh_database(kind: str, tmp: Path) -> Iterator[str]:
    """A new, migrated database of `kind`; dropped afterwards."""
    if kind == "sqlite":
        url = f"sqlite:///{tmp / 'natprog.db'}"
        migrate(url)
        yield url
        return
    name = f"natprog_test_{uuid.uuid4().hex[:10]}"
    admin = make_engine(PG_ADMIN_URL).execution_options(isolation_level="AUTOCOMMIT")
    with admin.connect() as conn:
        conn.execute(text(f'CREATE DATABASE "{name}"'))
    url = PG_ADMIN_URL.rsplit("/", 1)[0] + f"/{name}"
    try:
        migrate(url)
        yield url
    finally:
        with admin.connect() as conn:
            conn.execute(text(f'DROP DATABASE IF EXISTS "{name}" WITH (FORCE)'))
        admin.dispose()


def clear(url: str) -> None:
    """Empty every table (children first), keeping the schema."""
    engine = make_engine(url)
    with engine.begin() as conn:
        for table in reversed(Base.metadata.sorted_tables):
            conn.execute(table.delete())
    engine.dispose()
