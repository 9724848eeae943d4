"""Per-phase deadlines (DESIGN.md §6): when a session must have left the phase it is in.

Consent and instructions together count from entry, the task from its start (its length
plus the grace), the questionnaire from when it began; the absolute deadline (Prolific's
maximum time) counts from entry and caps them all. Activity never moves a deadline, so an
open tab's heartbeats cannot hold a chain's slot for longer than these.
"""

from __future__ import annotations

from dataclasses import dataclass
from datetime import datetime, timedelta

from natprog.db.models import StudySession
from natprog.states import Phase
from natprog.study.config import ExperimentConfig
from natprog.study.sessions.access import Lease


@dataclass(frozen=True)
class Deadline:
    at: datetime
    phase: str  # the phase it bounds, or "absolute"


def current(session: StudySession | Lease, config: ExperimentConfig) -> Deadline | None:
    """The earliest deadline that applies to the session now; None once it is done."""
    if session.phase == Phase.DONE:
        return None
    absolute = Deadline(session.created_at + timedelta(minutes=config.max_minutes), "absolute")
    phase: Deadline | None = None
    if session.phase in (Phase.CONSENT, Phase.INSTRUCTIONS):
        phase = Deadline(
            session.created_at + timedelta(minutes=config.consent_minutes), session.phase
        )
    elif session.phase == Phase.TASK and session.task_started_at is not None:
        phase = Deadline(
            session.task_started_at + timedelta(seconds=config.task_deadline_seconds), Phase.TASK
        )
    elif session.phase == Phase.QUESTIONNAIRE:
        start = session.phase_started_at or session.task_ends_at or session.created_at
        phase = Deadline(
            start + timedelta(minutes=config.questionnaire_minutes), Phase.QUESTIONNAIRE
        )
    if phase is None or absolute.at <= phase.at:
        return absolute
    return phase


def overdue(
    session: StudySession | Lease, config: ExperimentConfig, now: datetime
) -> Deadline | None:
    """The deadline the session has passed, if it has."""
    deadline = current(session, config)
    if deadline is not None and now >= deadline.at:
        return deadline
    return None
