"""Rehearsals: simulated participants filling a draft's chains through the real server.

A pilot (`study.pilot`) walks the flow without taking a slot, which is what a preview needs
and what a dress rehearsal cannot use: its chains must fill generation by generation and each
library must pass on. A rehearsal session is therefore a pilot (left out of exports, results
and bonuses unless include_pilot; never a Prolific call) that nevertheless leases its slot and
commits its library additions, as a participant's would. That changes the chains, so it is
allowed only while the experiment is a draft, the experiment cannot go live while any of it
remains, and `clean` removes it whole: its sessions, participants, events, jobs and library
entries, with every slot it held or completed open again.
"""

from __future__ import annotations

import secrets
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

from sqlalchemy import delete, func, select, update
from sqlalchemy.orm import Session

from natprog.db.models import (
    Chain,
    Event,
    Experiment,
    LibraryEntry,
    Participant,
    PlannerJob,
    Slot,
    StudySession,
)
from natprog.db.unit_of_work import lock
from natprog.states import ExperimentStatus, SessionStatus, SlotStatus
from natprog.study import events
from natprog.study.config import CONDITIONS
from natprog.study.errors import Conflict, Invalid, NotFound
from natprog.study.experiments.assignment import ExperimentLock, ProlificIds, open_session
from natprog.study.experiments.views import RehearsalCleaned
from natprog.study.sessions import access, ending

REHEARSAL_PREFIX = "REHEARSAL-"
WAIT_SECONDS = 1


@dataclass(frozen=True)
class Seat:
    """What a bot asking for a place gets: a session, or `wait` (every open chain's next
    generation is taken by another bot), or `done` (every chain asked for is complete)."""

    status: str  # session | wait | done
    session: StudySession | None = None


def _require_draft(experiment: Experiment, what: str) -> None:
    if experiment.status != ExperimentStatus.DRAFT:
        raise Conflict(
            f"the experiment is {experiment.status}: {what} only while it is a draft "
            "(before it has gone live)",
            "not_draft",
        )


def _lock(db: Session, experiment_id: str) -> Experiment:
    """The experiment under the lock every entry takes, so a bot and a participant or two
    bots never lease one slot."""
    experiment: Experiment = lock(db, ExperimentLock(experiment_id))
    return experiment


def _next_slot(db: Session, experiment: Experiment, conditions: Sequence[str]) -> Seat | Slot:
    """The lowest generation open among the chains of `conditions` (least advanced first)."""
    rows = db.execute(
        select(Slot.id, Slot.chain_id, Slot.generation, Slot.status)
        .join(Chain, Chain.id == Slot.chain_id)
        .where(
            Slot.experiment_id == experiment.id,
            Slot.status != SlotStatus.COMPLETED,
            Chain.condition.in_(list(conditions)),
        )
        .order_by(Slot.chain_id, Slot.generation)
    ).all()
    lowest: dict[int, Any] = {}
    for row in rows:
        lowest.setdefault(row.chain_id, row)
    open_ = [r for r in lowest.values() if r.status == SlotStatus.OPEN]
    if not open_:
        return Seat("wait" if lowest else "done")
    best = min(open_, key=lambda r: (r.generation, r.chain_id))
    slot = db.get(Slot, best.id)
    assert slot is not None
    return slot


def take_seat(db: Session, experiment_id: str, conditions: Sequence[str] | None) -> Seat:
    """A rehearsal session leasing the next slot of a draft, in one transaction under the
    experiment's lock (as `assignment.enter`)."""
    chosen = list(conditions or CONDITIONS)
    unknown = [c for c in chosen if c not in CONDITIONS]
    if unknown:
        raise Invalid(f"unknown condition {unknown[0]!r} (dp, ds or np)")
    experiment = _lock(db, experiment_id)
    _require_draft(experiment, "a rehearsal runs")
    found = _next_slot(db, experiment, chosen)
    if isinstance(found, Seat):
        return found
    slot = found
    tag = f"{REHEARSAL_PREFIX}{secrets.token_hex(6)}"
    session, chain = open_session(
        db, experiment.id, slot, ProlificIds(pid=tag, study="REHEARSAL", session=tag), pilot=True
    )
    session.rehearsal = True
    chain.rehearsal = True
    slot.status, slot.session_id, slot.leased_at = SlotStatus.LEASED, session.id, session.created_at
    events.log(
        db,
        experiment.id,
        "rehearsal_started",
        {"slot_id": slot.id, "chain_id": chain.id, "generation": slot.generation},
        session,
    )
    return Seat("session", session)


def _active_ids(db: Session, experiment_id: str) -> list[int]:
    return list(
        db.scalars(
            select(StudySession.id)
            .where(
                StudySession.experiment_id == experiment_id,
                StudySession.rehearsal.is_(True),
                StudySession.status == SessionStatus.ACTIVE,
            )
            .order_by(StudySession.id)  # several sessions are locked: always in one order
        )
    )


def stop(db: Session, experiment_id: str, only: int | None = None) -> int:
    """Abandon every active rehearsal session (a rehearsal interrupted), or the one `only`
    names (a bot that hit an error): each slot reopens, each session's staged entries are
    discarded and its searches cancelled, exactly as for a participant who leaves. Returns
    how many were stopped."""
    if db.get(Experiment, experiment_id) is None:
        raise NotFound(f"no experiment {experiment_id!r}")
    stopped = 0
    for session_id in _active_ids(db, experiment_id):
        if only is not None and session_id != only:
            continue
        session = access.lock_id(db, session_id)
        if session is not None and ending.abandon(db, session, "rehearsal stopped", "experimenter"):
            stopped += 1
    return stopped


def has_rehearsal(db: Session, experiment_id: str) -> bool:
    return bool(
        db.scalar(
            select(func.count(StudySession.id)).where(
                StudySession.experiment_id == experiment_id, StudySession.rehearsal.is_(True)
            )
        )
    )


def refuse_going_live(db: Session, experiment: Experiment) -> None:
    """A draft with a rehearsal in its chains cannot go live: participants would inherit
    the rehearsal's libraries and find its generations done."""
    if experiment.status == ExperimentStatus.DRAFT and has_rehearsal(db, experiment.id):
        raise Conflict(
            "a rehearsal filled this draft's chains: remove it first "
            f"(natprog rehearse {experiment.id} --clean)",
            "rehearsal_data",
        )


def clean(db: Session, experiment_id: str) -> RehearsalCleaned:
    """Remove a draft's rehearsal whole; the counts of what went. Refused once live.

    Events are otherwise never deleted; a rehearsal's are the exception because they record
    no one (simulated participants of a study that has not started), and the cleaning itself
    is logged."""
    experiment = _lock(db, experiment_id)
    _require_draft(experiment, "a rehearsal can be removed")
    stop(db, experiment_id)
    experiment = _lock(db, experiment_id)
    ids = select(StudySession.id).where(
        StudySession.experiment_id == experiment_id, StudySession.rehearsal.is_(True)
    )
    rows = db.execute(
        select(StudySession.id, StudySession.slot_id, StudySession.status).where(
            StudySession.id.in_(ids)
        )
    ).all()
    held = {r.id for r in rows}
    abandoned: dict[int, int] = {}
    for r in rows:
        if r.status == SessionStatus.ABANDONED:
            abandoned[r.slot_id] = abandoned.get(r.slot_id, 0) + 1
    for slot in db.scalars(select(Slot).where(Slot.experiment_id == experiment_id)):
        if slot.session_id in held:
            slot.status, slot.session_id = SlotStatus.OPEN, None
            slot.leased_at = slot.completed_at = None
        slot.abandoned_count = max(0, slot.abandoned_count - abandoned.get(slot.id, 0))
    entries = _delete(db, LibraryEntry, LibraryEntry.session_id.in_(ids))
    jobs = _delete(db, PlannerJob, PlannerJob.session_id.in_(ids))
    logged = _delete(db, Event, Event.session_id.in_(ids))
    participants = select(StudySession.participant_id).where(StudySession.id.in_(ids))
    people = list(db.scalars(participants))
    db.execute(delete(StudySession).where(StudySession.id.in_(held)))
    gone = RehearsalCleaned(
        sessions=len(held),
        participants=_delete(db, Participant, Participant.id.in_(people)),
        events=logged,
        library_entries=entries,
        planner_jobs=jobs,
    )
    db.execute(update(Chain).where(Chain.experiment_id == experiment_id).values(rehearsal=False))
    # The event's keys in the order it always had (exports show the payload as stored).
    order = ("sessions", "library_entries", "planner_jobs", "events", "participants")
    events.log(db, experiment_id, "rehearsal_cleaned", {k: getattr(gone, k) for k in order})
    return gone


def _delete(db: Session, model: type, where: Any) -> int:
    result = db.execute(delete(model).where(where))
    return int(getattr(result, "rowcount", 0) or 0)
