"""Applying Prolific's submission statuses to the study, by poll or webhook, each change once.

A RETURNED, TIMED-OUT or REJECTED submission frees the participant's slot at once (their staged
library additions are discarded, through the study's own abandon path); then the places on
Prolific are raised, when needed, to what the chains can take (never lowered: see
natprog.prolific.places). Completed sessions are approved when the experiment says so
(auto_approve), never an excluded one.

Webhooks arrive at least once and in no guaranteed order (docs.prolific.com, Webhooks →
Handling event order): a webhook's status is applied only when it moves the submission
forward (RESERVED → ACTIVE → AWAITING REVIEW → a final status). A webhook that would move
it back, or from one final status to another, contradicts what is stored: Prolific is then
asked for the submission and its answer applied. A poll's statuses are Prolific's own
answer and are applied as they are.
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
from natprog.db.unit_of_work import savepoint, step
from natprog.prolific import places
from natprog.prolific.client import ProlificClient, ProlificError, Study
from natprog.study import events
from natprog.study.config import ExperimentConfig
from natprog.study.errors import NotFound
from natprog.study.sessions import access, ending

log = logging.getLogger("natprog.prolific")

FREES_SLOT = frozenset({"RETURNED", "TIMED-OUT", "REJECTED"})
# A submission in one of these never changes again by itself (APPROVED and REJECTED are the
# researcher's decisions, RETURNED and TIMED-OUT the participant's or Prolific's).
TERMINAL = frozenset({"RETURNED", "TIMED-OUT", "REJECTED", "APPROVED"})
# Settled: nothing more to approve, pay or free (SCREENED OUT and PARTIALLY APPROVED too).
FINAL = TERMINAL | {"SCREENED OUT", "PARTIALLY APPROVED"}
# How far along a submission is; a webhook may only move it forward.
RANK = {"UNKNOWN": -1, "RESERVED": 0, "ACTIVE": 1, "AWAITING REVIEW": 2, "SCREENED OUT": 2}
# Studies polled whatever their submissions; the others (AWAITING REVIEW, COMPLETED) until
# every submission is final: after STOP, late completers still arrive (issue 18).
ACTIVE_STUDY = frozenset({"ACTIVE", "PAUSED", "PUBLISHING", "SCHEDULED"})


def _rank(status: str) -> int:
    return RANK.get(status, 3)  # every other status is a final one


def order(stored: str | None, status: str) -> str:
    """What a webhook's `status` is, given the `stored` one: "same", "forward" (apply it),
    "stale" (a final status is never replaced by an earlier one: ignore it) or "check" (it
    contradicts what is stored: ask Prolific)."""
    if stored is None or stored == "UNKNOWN":
        return "forward"
    if stored == status:
        return "same"
    if stored in TERMINAL:
        return "check" if status in FINAL else "stale"
    return "forward" if _rank(status) > _rank(stored) else "check"


@dataclass(frozen=True)
class Applied:
    new: bool  # False: not applied (already recorded, or out of order: see `outcome`)
    freed: int | None = None  # the session whose slot it freed
    outcome: str = "applied"  # applied|same|stale|check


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
    db: Session,
    experiment_id: str,
    submission_id: str,
    pid: str,
    status: str,
    source: str,
    ordered: bool = False,
) -> Applied:
    """Record a submission's status; `new` is False if it was already known (a duplicated
    webhook, or a poll after the webhook) or, when `ordered` (a webhook), if it does not
    move the submission forward (`outcome` says why: see `order`). A webhook and a poll
    racing on one change: one applies it, the other finds it applied (the session's row
    lock, then the submission's primary key)."""
    found = _session_of(db, experiment_id, submission_id)
    session = None if found is None else access.lock_id(db, found.id)
    row = db.get(ProlificSubmission, submission_id, populate_existing=True)
    if row is not None and row.status == status:
        return Applied(new=False, outcome="same")
    if ordered:
        verdict = order(None if row is None else row.status, status)
        if verdict != "forward":
            return Applied(new=False, outcome=verdict)
    now, previous = utcnow(), None if row is None else row.status
    try:
        # A savepoint: a racing insert of the same submission undoes only this record.
        with savepoint(db):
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
            said = {"submission_id": submission_id, "status": status, "source": source}
            events.log(db, experiment_id, "prolific_submission", {**said, "was": previous}, session)
    except IntegrityError:  # the other writer inserted it first: theirs is the change
        return Applied(new=False, outcome="same")
    freed = None
    if status in FREES_SLOT and session is not None and session.status == "active":
        freed = session.id
        ending.abandon(db, session, f"{status} on Prolific", "prolific")
    return Applied(new=True, freed=freed)


def approve(
    db: Session,
    client: ProlificClient,
    experiment_id: str,
    actor: str = "poller",
    statuses: dict[str, str] | None = None,
    ask: bool = True,
) -> int:
    """Confirm approvals, act on exclusions and ask for new approvals
    (natprog.prolific.review.approve)."""
    from natprog.prolific import review

    return review.approve(db, client, experiment_id, actor, statuses, ask)


def exclude(db: Session, experiment_id: str, session_id: int, excluded: bool = True) -> None:
    """Exclude a session, asking for a return (natprog.prolific.review.exclude)."""
    from natprog.prolific import review

    review.exclude(db, experiment_id, session_id, excluded)


def _locked_study(db: Session, experiment_id: str) -> ProlificStudy:
    """The study's row as it is now, to write the answer Prolific just gave."""
    study = db.get(ProlificStudy, experiment_id, populate_existing=True)
    assert study is not None
    return study


def update_places(
    db: Session,
    client: ProlificClient,
    experiment_id: str,
    statuses: dict[str, str] | None = None,
    remote: Study | None = None,
) -> int:
    """Raise total_available_places when the chains can take more people than Prolific
    offers; never lower it (Prolific refuses, and the place bookkeeping never needs it: see
    natprog.prolific.places). Raising reopens an AWAITING REVIEW or COMPLETED study, which is
    what a new batch wants. The target is computed and committed before Prolific is asked; a
    change made meanwhile is caught by the next webhook or poll. Returns the places set."""
    with step(db, "read the study"):
        study = study_of(db, experiment_id)
        experiment = db.get(Experiment, experiment_id)
        assert experiment is not None
        study_id, before, recruiting = study.study_id, study.places, experiment.status == "live"
    if remote is None:
        remote = client.get_study(study_id)
    if statuses is None:
        statuses = {s.id: s.status for s in client.submissions(study_id)}
    total = max(before, remote.total_available_places)
    with step(db, "count the places"):
        counted = places.count(db, experiment_id, statuses)
        wanted = counted.target(total) if recruiting else total
        if not counted.holds(wanted) and recruiting:
            # Cannot be mended from here (places only go up): said in the events, and the
            # entry gate still gives the extra participants a place-less answer, never a slot.
            log.warning("Prolific offers more places than %s has open: %s", experiment_id, counted)
            over = {"total": wanted, **counted.__dict__}
            events.log(db, experiment_id, "prolific_places_over", over)
    if wanted == remote.total_available_places:
        if before != wanted:
            with step(db, "store the places Prolific has"):
                _locked_study(db, experiment_id).places = wanted
        return wanted
    try:
        client.set_places(study_id, wanted)
    except ProlificError as err:
        if err.status is None or err.status >= 500:
            raise
        # Refused (e.g. the account's balance): keep polling; say so in the events.
        log.warning("Prolific kept %d places instead of %d: %s", total, wanted, err)
        with step(db, "record the refusal"):
            refused = {"to": wanted, "why": err.message}
            events.log(db, experiment_id, "prolific_places_refused", refused)
        return total
    with step(db, "record the places set"):
        study = _locked_study(db, experiment_id)
        events.log(db, experiment_id, "prolific_places", {"from": total, "to": wanted})
        study.places = wanted
    return wanted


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
        with step(db, "record the study's status"):
            study = _set_study_status(db, study.experiment_id, status)
            events.log(db, study.experiment_id, "prolific_study", {"action": action})


def sync(db: Session, client: ProlificClient, experiment_id: str) -> SyncReport:
    """One full poll: statuses, freed slots, approvals (if auto), places. No transaction is
    open while Prolific answers (issue 8): each step reads and commits, asks Prolific, then
    applies the answer in a short write transaction of its own."""
    with step(db, "read the experiment"):
        study = study_of(db, experiment_id)
        experiment = db.get(Experiment, experiment_id)
        assert experiment is not None
        study_id, experiment_status = study.study_id, experiment.status
        auto_approve = ExperimentConfig.model_validate(experiment.config).auto_approve
    report = SyncReport()
    remote = client.get_study(study_id)
    with step(db, "store the study's status"):
        study = _set_study_status(db, experiment_id, remote.status)
    follow_status(db, client, study, experiment_status)
    subs = client.submissions(study_id)
    for s in subs:
        with step(db, "apply a polled status"):
            result = apply_status(db, experiment_id, s.id, s.participant_id, s.status, "poll")
        if result.new:
            report.changed += 1
            if result.freed is not None:
                report.freed.append(result.freed)
    # Approvals are confirmed and exclusions acted on at every sync; asked for if auto.
    polled = {s.id: s.status for s in subs}
    report.approved = approve(db, client, experiment_id, "poller", polled, ask=auto_approve)
    statuses = {s.id: s.status for s in subs}
    with step(db, "read the stored statuses"):
        for r in db.scalars(
            select(ProlificSubmission).where(ProlificSubmission.experiment_id == experiment_id)
        ):
            statuses[r.id] = r.status  # approvals just made, webhooks newer than the list
    report.places = update_places(db, client, experiment_id, statuses, remote)
    with step(db, "note the sync"):
        _locked_study(db, experiment_id).synced_at = utcnow()
    return report


def settled(db: Session, experiment_id: str) -> bool:
    """Every participant's submission is final here: nothing can change on Prolific any more
    without the researcher (who then syncs by hand, or adds a batch)."""
    rows = dict(
        db.execute(
            select(ProlificSubmission.id, ProlificSubmission.status).where(
                ProlificSubmission.experiment_id == experiment_id
            )
        ).all()
    )
    arrived = db.scalars(
        select(Participant.prolific_session_id).where(Participant.experiment_id == experiment_id)
    ).all()
    return all(rows.get(sid) in FINAL for sid in arrived) and all(
        status in FINAL for status in rows.values()
    )


def to_poll(db: Session) -> list[str]:
    """The experiments whose study the background poll follows: every published one that is
    recruiting, and the others (AWAITING REVIEW, COMPLETED) until every submission is final."""
    rows = db.execute(
        select(ProlificStudy.experiment_id, ProlificStudy.status).where(
            ProlificStudy.status != "UNPUBLISHED"
        )
    ).all()
    return [eid for eid, status in rows if status in ACTIVE_STUDY or not settled(db, eid)]


def sync_all(db: Session, client: ProlificClient) -> dict[str, SyncReport]:
    """Poll every study `to_poll` names (the background task's round)."""
    out: dict[str, SyncReport] = {}
    with step(db, "list the studies"):  # nothing is held while each study is polled
        ids = to_poll(db)
    for experiment_id in ids:
        try:
            out[experiment_id] = sync(db, client, experiment_id)
        except Exception:  # the failed step was rolled back; the others stand
            log.exception("Prolific sync of %s failed", experiment_id)
    return out
