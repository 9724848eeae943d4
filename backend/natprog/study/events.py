"""Appending events: every interaction, with server time and time into the task.

Events are appended with one Core INSERT each, not as ORM objects: an event is never read
back or changed in the transaction that writes it, so the ORM's unit of work (identity map,
flush ordering, attribute events) bought nothing and cost a third of an event write's
database time (docs/decisions.md D13). The insert runs at once, in the caller's transaction,
so it commits or rolls back with everything else the unit of work does.
"""

from __future__ import annotations

from collections.abc import Iterable
from datetime import datetime, timedelta
from typing import Any, Protocol

from sqlalchemy import insert
from sqlalchemy.orm import Session

from natprog.db.models import Event, utcnow
from natprog.db.unit_of_work import wrote


class OfSession(Protocol):
    """What an event reads of its session: a `StudySession`, or the scalars a lease write
    returned (`sessions.access.Lease`)."""

    @property
    def id(self) -> int: ...

    @property
    def task_started_at(self) -> datetime | None: ...


_INSERT = insert(Event)  # run on the connection: Core, not the ORM's bulk insert


def row(
    experiment_id: str,
    kind: str,
    payload: dict[str, Any],
    session: OfSession | None = None,
    *,
    ago: timedelta | None = None,
) -> dict[str, Any]:
    """The event's columns; `ago`: it happened that long before now (a batched UI event)."""
    at: datetime = utcnow() if ago is None else utcnow() - ago
    session_time = None
    if session is not None and session.task_started_at is not None:
        session_time = round((at - session.task_started_at).total_seconds(), 3)
    return {
        "experiment_id": experiment_id,
        "session_id": None if session is None else session.id,
        "kind": kind,
        "payload": payload,
        "server_time": at,
        "session_time": session_time,
    }


def log(
    db: Session,
    experiment_id: str,
    kind: str,
    payload: dict[str, Any],
    session: OfSession | None = None,
) -> int:
    """Append one event; its id."""
    if db.new:
        db.flush()
    result = db.connection().execute(_INSERT, row(experiment_id, kind, payload, session))
    wrote(db)
    key = result.inserted_primary_key
    assert key is not None  # one row inserted
    return int(key[0])


def log_rows(db: Session, rows: Iterable[dict[str, Any]]) -> None:
    """Append `rows` (`row`'s) in order, in one statement (executemany for several).

    Objects added to `db` and not yet flushed (a new session, experiment or participant
    whose id an event names) are flushed first, so the rows the events point at exist."""
    rows = list(rows)
    if not rows:
        return
    if db.new:
        db.flush()
    db.connection().execute(_INSERT, rows if len(rows) > 1 else rows[0])
    wrote(db)
