"""One process at a time runs the periodic tasks (lease sweep, lost-job sweep).

On Postgres, several API processes share the database: the one holding a session-level
advisory lock is the leader. The lock lives on a connection kept open for that purpose, so a
leader killed outright loses it the moment its connection drops, and another process takes
over at its next attempt. SQLite means a single server process, which always leads.
"""

from __future__ import annotations

import contextlib
import logging
import threading

from sqlalchemy import text
from sqlalchemy.engine import Connection, Engine

# An arbitrary constant shared by every natprog process ("natprog" in ASCII, as an int64).
LOCK_KEY = 0x6E617470726F67

log = logging.getLogger(__name__)


class Leadership:
    def __init__(self, engine: Engine) -> None:
        self._engine = engine
        self._conn: Connection | None = None
        self._lock = threading.Lock()

    def held(self) -> bool:
        """True if this process leads now (taking the lock if it is free)."""
        if self._engine.dialect.name != "postgresql":
            return True
        with self._lock:
            try:
                if self._conn is not None:
                    self._conn.execute(text("SELECT 1"))  # still ours if the connection lives
                    return True
                conn = self._engine.connect().execution_options(isolation_level="AUTOCOMMIT")
                got = conn.execute(text("SELECT pg_try_advisory_lock(:k)"), {"k": LOCK_KEY})
                if got.scalar():
                    self._conn = conn
                    log.info("this process now runs the periodic tasks")
                    return True
                conn.close()
                return False
            except Exception:
                log.exception("could not check the periodic-task lock")
                self._drop()
                return False

    def release(self) -> None:
        with self._lock:
            self._drop()

    def _drop(self) -> None:
        if self._conn is not None:
            with contextlib.suppress(Exception):
                self._conn.invalidate()  # closes it: the lock goes with the session
            self._conn = None
