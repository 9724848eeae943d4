"""Planner-job rows the tests write themselves, as a server that crashed or a submit the test
builds by hand would have left them."""

from __future__ import annotations

import secrets
from typing import Any

from natprog.db import make_engine, session_factory
from natprog.db.models import PlannerJob, StudySession, utcnow


def insert_job(database_url: str, session_id: int, **fields: Any) -> str:
    """Insert a "craft bread" job of the session (np, naive proposer) with `fields` set
    (status, owner, timestamps…) and return its id."""
    engine = make_engine(database_url)
    with session_factory(engine)() as db:
        session = db.get(StudySession, session_id)
        assert session is not None
        values: dict[str, Any] = {
            "goal": "bread",
            "hint": "craft bread",
            "system": "np",
            "proposer": "naive",
            "created_at": utcnow(),
            **fields,
        }
        job = PlannerJob(
            id=secrets.token_hex(8),
            experiment_id=session.experiment_id,
            session_id=session.id,
            **values,
        )
        db.add(job)
        db.commit()
        job_id = job.id
    engine.dispose()
    return job_id
