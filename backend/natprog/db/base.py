"""Engines and sessions for SQLite (embedded default) and Postgres (production).

SQLite allows one writer at a time; connections use WAL and a busy timeout so concurrent API
threads wait for the lock instead of failing, and writes that must be serialised (slot
assignment) take the lock up front with BEGIN IMMEDIATE.
"""

from __future__ import annotations

import time
from pathlib import Path
from typing import Any

from sqlalchemy import Executable, MetaData, create_engine, event, exc
from sqlalchemy.engine import CursorResult, Engine
from sqlalchemy.orm import DeclarativeBase, Session, sessionmaker

NAMING = {
    "ix": "ix_%(column_0_label)s",
    "uq": "uq_%(table_name)s_%(column_0_name)s",
    "ck": "ck_%(table_name)s_%(constraint_name)s",
    "fk": "fk_%(table_name)s_%(column_0_name)s_%(referred_table_name)s",
    "pk": "pk_%(table_name)s",
}


class Base(DeclarativeBase):
    metadata = MetaData(naming_convention=NAMING)


def is_sqlite(url: str) -> bool:
    return url.startswith("sqlite")


def make_engine(
    url: str,
    *,
    read_only: bool = False,
    pool_size: int = 5,
    max_overflow: int = 5,
    pool_timeout: float = 30.0,
) -> Engine:
    """An engine for `url`. On SQLite, `read_only` engines begin deferred transactions: they
    read a consistent WAL snapshot without taking the write lock, so polls and exports never
    hold up a participant's write (on Postgres the flag changes nothing). On Postgres the
    engine holds at most `pool_size + max_overflow` connections: every process's share of
    the server's max_connections."""
    if is_sqlite(url):
        path = url.split("///", 1)[-1]
        if path and path != ":memory:":
            Path(path).parent.mkdir(parents=True, exist_ok=True)
        engine = create_engine(
            url,
            connect_args={"check_same_thread": False, "timeout": 30},
            pool_size=20,  # as many as FastAPI's threadpool runs at once, near enough
            max_overflow=20,
        )

        @event.listens_for(engine, "connect")
        def _sqlite_pragmas(dbapi_conn, _record) -> None:  # type: ignore[no-untyped-def]
            dbapi_conn.isolation_level = None  # let SQLAlchemy's BEGIN below take over
            cur = dbapi_conn.cursor()
            cur.execute("PRAGMA journal_mode=WAL")
            cur.execute("PRAGMA foreign_keys=ON")
            cur.execute("PRAGMA busy_timeout=30000")
            cur.close()

        @event.listens_for(engine, "begin")
        def _sqlite_begin(conn) -> None:  # type: ignore[no-untyped-def]
            # Writers take the write lock at the start of every transaction: read-then-write
            # transactions (assignment, state updates) can then never deadlock on upgrade.
            conn.exec_driver_sql("BEGIN" if read_only else "BEGIN IMMEDIATE")

        return engine
    engine = create_engine(
        url,
        pool_size=pool_size,
        max_overflow=max_overflow,
        pool_timeout=pool_timeout,
        # Last in, first out: under load the same few connections serve every request (and
        # skip the ping below); the rest stay idle and are pinged when next used.
        pool_use_lifo=True,
    )
    _ping_when_idle(engine)
    return engine


# A pooled connection unused for longer than this is pinged before it is handed out.
PING_AFTER_IDLE_SECONDS = 1.0


def _ping_when_idle(engine: Engine) -> None:
    """SQLAlchemy's `pool_pre_ping`, only for connections that have been idle a while.

    Why: pre-ping costs a round trip to Postgres on every checkout — one per transaction,
    one to three per request — and under load each round trip waits for a core. A
    connection broken by a Postgres restart or an idle timeout has sat unused in the pool;
    one in use a moment ago is almost surely alive, and if not, the request's statement
    fails as a 503 (api/errors.py: nothing was saved, try again) and SQLAlchemy then
    invalidates every connection of the pool, so the next checkout of each is fresh."""

    @event.listens_for(engine, "checkin")
    def _checked_in(_dbapi_conn, record) -> None:  # type: ignore[no-untyped-def]
        record.info["idle_since"] = time.monotonic()

    @event.listens_for(engine, "checkout")
    def _checked_out(dbapi_conn, record, _proxy) -> None:  # type: ignore[no-untyped-def]
        since = record.info.pop("idle_since", None)
        if since is None or time.monotonic() - since < PING_AFTER_IDLE_SECONDS:
            return  # just connected, or in use a moment ago
        try:
            engine.dialect.do_ping(dbapi_conn)
        except engine.dialect.loaded_dbapi.Error as err:
            if engine.dialect.is_disconnect(err, dbapi_conn, None):
                # The pool discards this connection and checks out another (a new one).
                raise exc.DisconnectionError(str(err)) from err
            raise


def session_factory(engine: Engine) -> sessionmaker:
    return sessionmaker(engine, expire_on_commit=False)


def connection_limit(engine: Engine) -> int | None:
    """How many connections Postgres takes from non-superusers (max_connections less the
    reserved ones); None on SQLite. Every API process and planner worker draws on it."""
    if engine.dialect.name != "postgresql":
        return None
    with engine.connect() as conn:
        total = int(conn.exec_driver_sql("SHOW max_connections").scalar_one())
        reserved = int(conn.exec_driver_sql("SHOW superuser_reserved_connections").scalar_one())
    return total - reserved


def columns(db: Session, statement: Executable, params: dict[str, Any]) -> CursorResult[Any]:
    """A statement of plain columns (no ORM entity), run on `db`'s connection, in its
    transaction, past the ORM's execution layer: for the reads of the most frequent requests,
    where that layer cost more than the statement (docs/decisions.md D14). What `db` has
    added or changed and not yet flushed is flushed first, as the ORM's autoflush would."""
    if db.new or db.dirty or db.deleted:
        db.flush()
    return db.connection().execute(statement, params)
