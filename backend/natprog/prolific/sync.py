"""Applying Prolific's submission statuses to the study, by poll or webhook, each change once.

A RETURNED, TIMED-OUT or REJECTED submission frees the participant's slot at once (their staged
library additions are discarded, through the study's own abandon path); then the places on
Prolific are set to what the chains can take. Completed sessions are approved when the
experiment says so (auto_approve), never an excluded one.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass, field

from sqlalchemy import select
from sqlalchemy.exc import IntegrityError
from sqlalchemy.orm import Session

from natprog.db.models import (
    Experiment,
    Participant,
    ProlificStudy,
    ProlificSubmission,
    StudySession,
    utcnow,
)
from natprog.prolific.client import ProlificClient, ProlificError
from natprog.prolific.places import target_places
from natprog.study import events, sessions
from natprog.study.config import ExperimentConfig
from natprog.study.errors import Conflict, NotFound
from natprog.study.states import SessionStatus

log = logging.getLogger("natprog.prolific")

FREES_SLOT = frozenset({"RETURNED", "TIMED-OUT", "REJECTED"})
# Polled until COMPLETED: a stopped study (AWAITING REVIEW) still has submissions to approve.
ACTIVE_STUDY = frozenset({"ACTIVE", "PAUSED", "PUBLISHING", "SCHEDULED", "AWAITING REVIEW"})


@dataclass(frozen=True)
class Applied:
    new: bool  # False: this status was already recorded (a duplicate)
    freed: int | None = None  # the session whose slot it freed


@dataclass
class SyncReport:
    changed: int = 0  # submissions whose status changed
    freed: list[int] = field(default_factory=list)  # sessions whose slot was freed
    approved: int = 0
    places: int | None = None


def study_of(db: Session, experiment_id: str) -> ProlificStudy:
    study = db.get(ProlificStudy, experiment_id)
    if study is None:
        raise NotFound(
            f"experiment {experiment_id!r} is not on Prolific: natprog prolific publish first"
        )
    return study


def _session_of(db: Session, experiment_id: str, submission_id: str) -> StudySession | None:
    return db.scalars(
        select(StudySession)
        .join(Participant, Participant.id == StudySession.participant_id)
        .where(
            Participant.experiment_id == experiment_id,
            Participant.prolific_session_id == submission_id,
        )
        .order_by(StudySession.id.desc())
    ).first()


def apply_status(
    db: Session, experiment_id: str, submission_id: str, pid: str, status: str, source: str
) -> Applied:
    """Record a submission's status; `new` is False if it was already known (a duplicated
    webhook, or a poll after the webhook). Commits. A webhook and a poll racing on one
    change: one applies it, the other finds it applied (the session's row lock, then the
    submission's primary key)."""
    found = _session_of(db, experiment_id, submission_id)
    session = None if found is None else sessions.lock_id(db, found.id)
    row = db.get(ProlificSubmission, submission_id, populate_existing=True)
    if row is not None and row.status == status:
        db.commit()
        return Applied(new=False)
    now = utcnow()
    previous = None if row is None else row.status
    if row is None:
        row = ProlificSubmission(
            id=submission_id,
            experiment_id=experiment_id,
            prolific_pid=pid,
            status=status,
            excluded=False,
            updated_at=now,
        )
        db.add(row)
    row.status, row.updated_at = status, now
    events.log(
        db,
        experiment_id,
        "prolific_submission",
        {"submission_id": submission_id, "status": status, "source": source, "was": previous},
        session,
    )
    try:
        db.flush()
    except IntegrityError:  # the other writer inserted it first: theirs is the change
        db.rollback()
        return Applied(new=False)
    freed = None
    if status in FREES_SLOT and session is not None and session.status == "active":
        freed = session.id
        sessions.abandon(db, session, f"{status} on Prolific", "prolific")  # commits
    db.commit()
    return Applied(new=True, freed=freed)


def _awaiting_approval(db: Session, experiment_id: str) -> list[ProlificSubmission]:
    return list(
        db.execute(
            select(ProlificSubmission)
            .join(Participant, Participant.prolific_session_id == ProlificSubmission.id)
            .join(StudySession, StudySession.participant_id == Participant.id)
            .where(
                ProlificSubmission.experiment_id == experiment_id,
                Participant.experiment_id == experiment_id,
                ProlificSubmission.status == "AWAITING REVIEW",
                ProlificSubmission.excluded.is_(False),
                ProlificSubmission.approved_at.is_(None),
                StudySession.status == SessionStatus.COMPLETED,
            )
        )
        .scalars()
        .unique()
        .all()
    )


def approve(db: Session, client: ProlificClient, experiment_id: str) -> int:
    """Approve on Prolific every completed, non-excluded session awaiting review. The list is
    read and committed before Prolific is asked (no lock is held while it answers)."""
    study_id = study_of(db, experiment_id).study_id
    ids = [r.id for r in _awaiting_approval(db, experiment_id)]
    db.commit()
    if not ids:
        return 0
    client.bulk_approve(study_id, ids)
    now = utcnow()
    rows = db.scalars(
        select(ProlificSubmission)
        .where(ProlificSubmission.id.in_(ids))
        .execution_options(populate_existing=True)
    ).all()
    for r in rows:
        r.approved_at, r.status = now, "APPROVED"
    events.log(db, experiment_id, "prolific_approved", {"submissions": ids})
    db.commit()
    return len(ids)


def exclude(db: Session, experiment_id: str, session_id: int, excluded: bool = True) -> None:
    """Keep a session from being approved (or allow it again)."""
    session = db.get(StudySession, session_id)
    if session is None or session.experiment_id != experiment_id:
        raise NotFound(f"no session {session_id} in experiment {experiment_id!r}")
    participant = db.get(Participant, session.participant_id)
    assert participant is not None
    row = db.get(ProlificSubmission, participant.prolific_session_id)
    if row is None:
        row = ProlificSubmission(
            id=participant.prolific_session_id,
            experiment_id=experiment_id,
            prolific_pid=participant.prolific_pid,
            status="UNKNOWN",
            excluded=excluded,
            updated_at=utcnow(),
        )
        db.add(row)
    if row.approved_at is not None and excluded:
        raise Conflict(f"session {session_id} was already approved on Prolific")
    row.excluded = excluded
    events.log(db, experiment_id, "prolific_excluded", {"excluded": excluded}, session)
    db.commit()


def _locked_study(db: Session, experiment_id: str) -> ProlificStudy:
    """The study's row as it is now, to write the answer Prolific just gave."""
    study = db.get(ProlificStudy, experiment_id, populate_existing=True)
    assert study is not None
    return study


def update_places(
    db: Session, client: ProlificClient, experiment_id: str, statuses: dict[str, str] | None = None
) -> int:
    """Set total_available_places so that Prolific never recruits into a full chain. The
    target is computed and committed before Prolific is asked; a change made meanwhile is
    caught by the next webhook or poll."""
    study = study_of(db, experiment_id)
    study_id, before, remote_status = study.study_id, study.places, study.status
    db.commit()
    if statuses is None:
        statuses = {s.id: s.status for s in client.submissions(study_id)}
    places = target_places(db, experiment_id, statuses)
    db.commit()
    if places == before or remote_status == "COMPLETED":
        return places
    try:
        client.set_places(study_id, places)
    except ProlificError as err:
        if err.status is None or err.status >= 500:
            raise
        # Refused (e.g. below the places taken): keep polling; say so in the events.
        log.warning("Prolific kept %d places instead of %d: %s", before, places, err)
        events.log(db, experiment_id, "prolific_places_refused", {"to": places, "why": err.message})
        db.commit()
        return before
    study = _locked_study(db, experiment_id)
    events.log(db, experiment_id, "prolific_places", {"from": study.places, "to": places})
    study.places = places
    db.commit()
    return places


# The experiment's status → what its Prolific study should do (from the statuses it can).
FOLLOW = {
    "paused": ("PAUSE", {"ACTIVE"}),
    "live": ("START", {"PAUSED"}),
    "finished": ("STOP", {"ACTIVE", "PAUSED"}),
}


def _set_study_status(db: Session, experiment_id: str, status: str) -> ProlificStudy:
    study = _locked_study(db, experiment_id)
    study.status = status
    return study


def follow_status(
    db: Session, client: ProlificClient, study: ProlificStudy, experiment_status: str
) -> None:
    """Pausing, resuming or finishing the experiment pauses, resumes or stops the study, so
    Prolific does not send people to an experiment that would turn them away. Called with
    no transaction open; the answer is stored in a short one."""
    action, when = FOLLOW.get(experiment_status, ("", set()))
    if study.status in when:
        status = client.transition_study(study.study_id, action).status
        study = _set_study_status(db, study.experiment_id, status)
        events.log(db, study.experiment_id, "prolific_study", {"action": action})
        db.commit()


def sync(db: Session, client: ProlificClient, experiment_id: str) -> SyncReport:
    """One full poll: statuses, freed slots, approvals (if auto), places. No transaction is
    open while Prolific answers (issue 8): each step reads and commits, asks Prolific, then
    applies the answer in a short write transaction of its own."""
    study = study_of(db, experiment_id)
    experiment = db.get(Experiment, experiment_id)
    assert experiment is not None
    study_id, experiment_status = study.study_id, experiment.status
    auto_approve = ExperimentConfig.model_validate(experiment.config).auto_approve
    db.commit()
    report = SyncReport()
    remote = client.get_study(study_id)
    study = _set_study_status(db, experiment_id, remote.status)
    db.commit()
    follow_status(db, client, study, experiment_status)
    subs = client.submissions(study_id)
    for s in subs:
        result = apply_status(db, experiment_id, s.id, s.participant_id, s.status, "poll")
        if result.new:
            report.changed += 1
            if result.freed is not None:
                report.freed.append(result.freed)
    if auto_approve:
        report.approved = approve(db, client, experiment_id)
    statuses = {s.id: s.status for s in subs}
    for r in db.scalars(
        select(ProlificSubmission).where(ProlificSubmission.experiment_id == experiment_id)
    ):
        statuses[r.id] = r.status  # approvals just made, webhooks newer than the list
    db.commit()
    report.places = update_places(db, client, experiment_id, statuses)
    study = _locked_study(db, experiment_id)
    study.synced_at = utcnow()
    db.commit()
    return report


def sync_all(db: Session, client: ProlificClient) -> dict[str, SyncReport]:
    """Poll every study that is running on Prolific (the background task's round)."""
    out: dict[str, SyncReport] = {}
    ids = db.scalars(
        select(ProlificStudy.experiment_id).where(ProlificStudy.status.in_(ACTIVE_STUDY))
    ).all()
    db.commit()  # the list is read; nothing is held while each study is polled
    for experiment_id in ids:
        try:
            out[experiment_id] = sync(db, client, experiment_id)
        except Exception:
            db.rollback()
            log.exception("Prolific sync of %s failed", experiment_id)
    return out
