"""Appending events: every interaction, with server time and time into the task."""

from __future__ import annotations

from typing import Any

from sqlalchemy.orm import Session

from natprog.db.models import Event, StudySession, utcnow


def log(
    db: Session,
    experiment_id: str,
    kind: str,
    payload: dict[str, Any],
    session: StudySession | None = None,
) -> Event:
    now = utcnow()
    session_time = None
    if session is not None and session.task_started_at is not None:
        session_time = round((now - session.task_started_at).total_seconds(), 3)
    event = Event(
        experiment_id=experiment_id,
        session_id=None if session is None else session.id,
        kind=kind,
        payload=payload,
        server_time=now,
        session_time=session_time,
    )
    db.add(event)
    return event
