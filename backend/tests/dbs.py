"""Real databases for the tests: a migrated SQLite file, and the Postgres at 127.0.0.1:5432.

Postgres is used whenever it is reachable (it is on every machine of this project's kind and
in CI, where its absence is a failure, not a skip).

Each test process migrates one database of each kind with Alembic, as `natprog migrate`
does, and every fresh database after that is a copy of it: a file copy for SQLite, `CREATE
DATABASE … TEMPLATE` for Postgres. A copy takes milliseconds where a migration took 0.2 s
of CPU on SQLite and more on Postgres, and some tests ask for a new database each
(bench/RESULTS.md §18b). Every run still migrates both kinds from empty to head at least
once per xdist worker, and tests/study/test_stable_codes.py migrates step by step.
"""

from __future__ import annotations

import atexit
import os
import shutil
import sqlite3
import tempfile
import threading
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


_template_lock = threading.Lock()
_sqlite_template: Path | None = None
_postgres_template: str | None = None


def _pg_url(name: str) -> str:
    return PG_ADMIN_URL.rsplit("/", 1)[0] + f"/{name}"


def _drop_postgres(name: str) -> None:
    admin = make_engine(PG_ADMIN_URL).execution_options(isolation_level="AUTOCOMMIT")
    with admin.connect() as conn:
        conn.execute(text(f'DROP DATABASE IF EXISTS "{name}" WITH (FORCE)'))
    admin.dispose()


def sqlite_template() -> Path:
    """This process's migrated SQLite file (made on first use, removed at exit): checkpointed
    and closed, so that copying the one file copies the whole database."""
    global _sqlite_template
    with _template_lock:
        if _sqlite_template is None:
            folder = Path(tempfile.mkdtemp(prefix="natprog-template-"))
            atexit.register(shutil.rmtree, folder, ignore_errors=True)
            path = folder / "template.db"
            migrate(f"sqlite:///{path}")
            conn = sqlite3.connect(path)
            conn.execute("PRAGMA wal_checkpoint(TRUNCATE)")
            conn.close()
            _sqlite_template = path
        return _sqlite_template


def migrated_sqlite_file(path: Path) -> str:
    """A new SQLite database at `path` at the latest schema (a copy of this process's
    migrated template); its URL."""
    shutil.copyfile(sqlite_template(), path)
    return f"sqlite:///{path}"


def postgres_template() -> str:
    """The name of this process's migrated Postgres database (made on first use, dropped at
    exit). Nothing stays connected to it, as CREATE DATABASE … TEMPLATE requires."""
    global _postgres_template
    with _template_lock:
        if _postgres_template is None:
            name = f"natprog_template_{uuid.uuid4().hex[:10]}"
            admin = make_engine(PG_ADMIN_URL).execution_options(isolation_level="AUTOCOMMIT")
            with admin.connect() as conn:
                conn.execute(text(f'CREATE DATABASE "{name}"'))
            admin.dispose()
            atexit.register(_drop_postgres, name)
            migrate(_pg_url(name))  # disposes its engine: no connection is left open
            _postgres_template = name
        return _postgres_template


def fresh_database(kind: str, tmp: Path) -> Iterator[str]:
    """A new, migrated database of `kind`; dropped afterwards."""
    if kind == "sqlite":
        yield migrated_sqlite_file(tmp / "natprog.db")
        return
    template = postgres_template()
    name = f"natprog_test_{uuid.uuid4().hex[:10]}"
    admin = make_engine(PG_ADMIN_URL).execution_options(isolation_level="AUTOCOMMIT")
    with admin.connect() as conn:
        conn.execute(text(f'CREATE DATABASE "{name}" TEMPLATE "{template}"'))
    url = _pg_url(name)
    try:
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
