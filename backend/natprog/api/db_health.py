"""Is the database taking writes? What `/api/health` and `/api/ready` report about it.

`SELECT 1` succeeds on a database whose disk is full, so health said "ok" while every write
failed. Two checks answer the real question:

- the outcome of the real writes: every OperationalError (disk full, locked, unreachable)
  is noted, every commit that succeeds clears it. Until a write succeeds again after a
  failure, the database is reported failing, with the error;
- on SQLite, the file's own limits: free space on its file system, and `max_page_count`.
"""

from __future__ import annotations

import shutil
import threading
import time
from dataclasses import dataclass
from pathlib import Path

from sqlalchemy import event, exc, text
from sqlalchemy.engine import Engine
from sqlalchemy.orm import sessionmaker

from natprog.api.errors import database_problem
from natprog.db.unit_of_work import WROTE

MIN_FREE_BYTES = 1024 * 1024  # below this, the next WAL checkpoint or new page may not fit


@dataclass
class Failure:
    message: str
    error: str
    at: float  # time.monotonic()


class DatabaseState:
    """The last write failure not yet followed by a successful commit."""

    def __init__(self) -> None:
        self._lock = threading.Lock()
        self._failure: Failure | None = None

    def watch(self, engine: Engine, sessions: sessionmaker) -> None:
        """Follow every error on `engine` and every commit of `sessions`."""

        @event.listens_for(engine, "handle_error")
        def _on_error(context) -> None:  # type: ignore[no-untyped-def]
            err = context.sqlalchemy_exception
            if isinstance(err, exc.OperationalError | exc.TimeoutError):
                self.failed(err)

        # Only a commit that wrote something proves writes work again: on a full disk, a
        # transaction that only read commits fine.
        @event.listens_for(sessions, "after_flush")
        def _on_flush(session, _context) -> None:  # type: ignore[no-untyped-def]
            session.info[WROTE] = True

        @event.listens_for(sessions, "do_orm_execute")
        def _on_execute(state) -> None:  # type: ignore[no-untyped-def]
            if state.is_insert or state.is_update or state.is_delete:
                state.session.info[WROTE] = True

        @event.listens_for(sessions, "after_commit")
        def _on_commit(session) -> None:  # type: ignore[no-untyped-def]
            if session.info.pop(WROTE, False):
                self.succeeded()

        @event.listens_for(sessions, "after_rollback")
        def _on_rollback(session) -> None:  # type: ignore[no-untyped-def]
            session.info.pop(WROTE, None)

    def failed(self, err: BaseException) -> None:
        message = database_problem(err)
        detail = str(getattr(err, "orig", err) or err).splitlines()[0][:200]
        with self._lock:
            self._failure = Failure(message, f"{type(err).__name__}: {detail}", time.monotonic())

    def succeeded(self) -> None:
        if self._failure is not None:
            with self._lock:
                self._failure = None

    def problem(self) -> str | None:
        """Why writes are failing now, or None."""
        failure = self._failure
        if failure is None:
            return None
        ago = time.monotonic() - failure.at
        return f"failing: {failure.error} ({ago:.0f} s ago; no write has succeeded since)"


def sqlite_problem(engine: Engine) -> str | None:
    """On SQLite: a file system too full for the next write, or a file at its page limit."""
    path = engine.url.database
    if not path or path == ":memory:":
        return None
    folder = Path(path).resolve().parent
    try:
        free = shutil.disk_usage(folder).free
    except OSError as err:
        return f"failing: cannot stat {folder}: {err}"
    if free < MIN_FREE_BYTES:
        return f"failing: disk full ({free // 1024} kB free where the database is)"
    with engine.connect() as conn:
        pages = conn.execute(text("PRAGMA page_count")).scalar_one()
        limit = conn.execute(text("PRAGMA max_page_count")).scalar_one()
        free_pages = conn.execute(text("PRAGMA freelist_count")).scalar_one()
        conn.rollback()
    if pages >= limit and free_pages == 0:
        return f"failing: database full (at its limit of {limit} pages)"
    return None
