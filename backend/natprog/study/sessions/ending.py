"""How a session ends early, and the checks every change to a session passes first.

The checks are pure: a session found past a deadline is refused (`Overdue`), and the writer
that found it then ends it with an explicit `expire` (api/deps.py::Caller does, in a unit of
work of its own, before answering 409), so no request extends it; `abandon` gives the slot
back and discards the session's library additions.
"""

from __future__ import annotations

from sqlalchemy import select
from sqlalchemy.orm import Session, object_session

from natprog.db.models import PlannerJob, Slot, StudySession, utcnow
from natprog.states import ACTIVE_JOB, LibraryStatus, Phase, SessionStatus, SlotStatus
from natprog.study import events, library_store
from natprog.study.config import ExperimentConfig
from natprog.study.errors import Conflict
from natprog.study.sessions import deadlines
from natprog.study.sessions.access import Lease, config_for, seconds_left

# Why a session ended early, as the participant is told (by `end_reason`).
ENDED = {
    "declined": "you chose not to take part",
    "timed_out": "the time for this part of the study ran out",
    "screened_out": "the comprehension check was not passed",
    "lease": "this session expired after a long time without activity",
    "rejected": "the experimenter withdrew this session",
    "experimenter": "the experimenter ended this session",
    "prolific": "this session was returned or timed out on Prolific",
}


class Overdue(Conflict):
    """The session is past a deadline: refused; the writer that found it calls `expire`."""

    def __init__(self, session_id: int) -> None:
        super().__init__(f"{ENDED['timed_out'].capitalize()}: this session has ended", "expired")
        self.session_id = session_id


def require_active(session: StudySession | Lease, db: Session | None = None) -> None:
    """The session may still change: not ended, and not past a deadline (`Overdue`, which a
    write answers by ending it with `expire`, so a request never extends it — not even a
    heartbeat). Writes nothing. `db`: where a `Lease` was read (an ORM session knows its own)."""
    if session.status == SessionStatus.ACTIVE:
        if db is None and isinstance(session, StudySession):
            db = object_session(session)
        if db is not None and _late(db, session) is not None:
            raise Overdue(session.id)
    if session.status == SessionStatus.ABANDONED:
        text = ENDED.get(session.end_reason or "lease", ENDED["lease"])
        raise Conflict(f"{text[0].upper()}{text[1:]}: this session has ended", "expired")
    if session.status == SessionStatus.COMPLETED:
        raise Conflict("this session is finished", "finished")


def _late(db: Session, session: StudySession | Lease) -> deadlines.Deadline | None:
    return deadlines.overdue(session, config_for(db, session), utcnow())


def expire(db: Session, session: StudySession) -> bool:
    """The transition `Overdue` implies: abandon a session past its deadline (timed out).
    The caller holds the session's lock; False if it has ended or is not overdue (any more)."""
    late = _late(db, session) if session.status == SessionStatus.ACTIVE else None
    if late is None:
        return False
    return abandon(db, session, f"deadline passed: {late.phase}", "timed_out")


def require_task(session: StudySession) -> None:
    """Only a running task may change the state: not before it starts, not after time is up."""
    require_active(session)
    if session.phase != Phase.TASK:
        raise Conflict(f"the task is not running (phase: {session.phase})", "wrong_phase")
    if (seconds_left(session) or 0.0) <= 0.0:
        raise Conflict("time is up: the task has ended, nothing more can be run", "time_up")


# The completion code an abandoned session is shown, by why it ended (others: no place).
END_CODES = {
    "declined": "declined_code",
    "timed_out": "timed_out_code",
    "lease": "timed_out_code",
    "screened_out": "screened_out_code",
}


def end_code(session: StudySession, config: ExperimentConfig) -> str | None:
    """The Prolific code this session's end earns, or None. A pilot has none: it is the
    experimenter's preview, not a submission, so showing a real code (and redirecting to
    Prolific with it) would only hand out a payable code."""
    if session.pilot:
        return None
    if session.phase == Phase.DONE:
        return config.completion_code
    if session.status == SessionStatus.ABANDONED:
        return getattr(config, END_CODES.get(session.end_reason or "", "no_place_code"))
    return None


def abandon(
    db: Session, session: StudySession, reason: str, end_reason: str = "experimenter"
) -> bool:
    """Give the slot back: the session's additions are discarded (kept as events).
    `end_reason` (a key of ENDED) picks what the participant is told and the code shown.
    The caller holds the session's lock (`lock`, `lock_id`); False if it had already ended."""
    if session.status != SessionStatus.ACTIVE:
        return False
    session.status = SessionStatus.ABANDONED
    session.end_reason = end_reason
    slot = db.get(Slot, session.slot_id)
    if (
        (not session.pilot or session.rehearsal)  # a preview holds no slot; a rehearsal does
        and slot is not None
        and slot.session_id == session.id
        and slot.status == SlotStatus.LEASED
    ):
        slot.status, slot.session_id, slot.leased_at = SlotStatus.OPEN, None, None
        slot.abandoned_count += 1
    library_store.settle(db, session, LibraryStatus.DISCARDED)
    for job in db.scalars(
        select(PlannerJob).where(
            PlannerJob.session_id == session.id, PlannerJob.status.in_(ACTIVE_JOB)
        )
    ):
        job.cancel_requested = True
    events.log(
        db,
        session.experiment_id,
        "session_abandoned",
        {"reason": reason, "end_reason": end_reason},
        session,
    )
    return True
