"""A session's phases, consent to questionnaire: moving on, declining consent, the
comprehension check, the tutorial's saved progress, and finishing with the questionnaire.

Each change logs its event in its caller's unit of work, which commits it before the API
acknowledges it.
"""

from __future__ import annotations

from datetime import timedelta
from typing import Any

from sqlalchemy.orm import Session

from natprog.db.models import Slot, StudySession, utcnow
from natprog.states import LibraryStatus, Phase, SessionStatus, SlotStatus
from natprog.study import events, library_store
from natprog.study.errors import Conflict, Invalid
from natprog.study.sessions.access import active_job, config_for, touch
from natprog.study.sessions.ending import abandon, require_active
from natprog.study.sessions.view_models import ComprehensionResult, SessionView, TutorialProgress
from natprog.study.sessions.views import PROGRESS_EVENT, view

PHASES = tuple(Phase)


def save_progress(
    db: Session, session: StudySession, step: int, checking: bool
) -> TutorialProgress:
    """Record where the participant is in the instructions (an event: the latest one is the
    progress), so that a refresh resumes there instead of at step 1."""
    require_active(session)
    if session.phase != Phase.INSTRUCTIONS:
        raise Conflict(f"progress is saved during the instructions (phase: {session.phase})")
    events.log(
        db, session.experiment_id, PROGRESS_EVENT, {"step": step, "checking": checking}, session
    )
    return TutorialProgress(step=step, checking=checking)


NEXT = {
    Phase.CONSENT: Phase.INSTRUCTIONS,
    Phase.INSTRUCTIONS: Phase.TASK,
    Phase.TASK: Phase.QUESTIONNAIRE,
}


def advance(db: Session, session: StudySession, to: str, agree: bool | None = None) -> StudySession:
    """Move to the next phase; going to the phase one is in already is a no-op (refresh)."""
    require_active(session)
    if to not in PHASES:
        raise Invalid(f"unknown phase {to!r} (phases: {', '.join(PHASES)})")
    touch(session)
    if to == session.phase:
        return session
    if to == Phase.DONE:
        raise Conflict("answer the questionnaire to finish")
    if NEXT.get(session.phase) != to:
        raise Conflict(f"cannot go from {session.phase} to {to}")
    if session.phase == Phase.CONSENT and agree is not True:
        raise Invalid("consent must be given (agree: true) to take part")
    now = utcnow()
    if to == Phase.TASK:
        config = config_for(db, session)
        if config.comprehension and not session.comprehension_passed:
            raise Conflict("answer the comprehension questions first", "comprehension")
        session.task_started_at = now
        session.task_ends_at = now + timedelta(seconds=config.session_seconds)
    if to == Phase.QUESTIONNAIRE:
        job = active_job(db, session)
        if job is not None:
            job.cancel_requested = True
    previous, session.phase, session.phase_started_at = session.phase, Phase(to), now
    events.log(db, session.experiment_id, "phase", {"from": previous, "to": to}, session)
    return session


def decline(db: Session, session: StudySession) -> StudySession:
    """The participant does not consent: the session ends at once and the slot is free for
    the next person; they are shown the decline code. Only before the task starts."""
    require_active(session)
    if session.phase not in (Phase.CONSENT, Phase.INSTRUCTIONS):
        raise Conflict(f"consent can be declined only before the task (phase: {session.phase})")
    abandon(db, session, "declined consent", "declined")
    return session


def check_comprehension(
    db: Session, session: StudySession, answers: dict[str, int]
) -> ComprehensionResult:
    """Score one attempt at the comprehension check. Passing opens the task; failing the last
    allowed attempt screens the participant out (own code) and frees the slot."""
    require_active(session)
    if session.phase != Phase.INSTRUCTIONS:
        raise Conflict(
            f"the comprehension check comes after the tutorial (phase: {session.phase})",
            "wrong_phase",
        )
    config = config_for(db, session)
    if not config.comprehension:
        raise Conflict("this experiment has no comprehension check")
    if session.comprehension_passed:
        return ComprehensionResult(passed=True, wrong=[], attempts_left=0, screened_out=False)
    known = {q.id: q for q in config.comprehension}
    unknown = sorted(set(answers) - set(known))
    if unknown:
        raise Invalid(f"unknown comprehension question {unknown[0]!r}")
    missing = [q for q in known if q not in answers]
    if missing:
        raise Invalid(f"answer every question: {missing[0]!r} has no answer")
    for key, value in answers.items():
        if not 0 <= value < len(known[key].options):
            last = len(known[key].options) - 1
            raise Invalid(f"answer to {key!r} must be an option from 0 to {last}")
    wrong = [q.id for q in config.comprehension if answers[q.id] != q.answer]
    touch(session)
    session.comprehension_attempts += 1
    passed = not wrong
    session.comprehension_passed = passed
    left = max(0, config.comprehension_attempts - session.comprehension_attempts)
    events.log(
        db,
        session.experiment_id,
        "comprehension",
        {
            "attempt": session.comprehension_attempts,
            "answers": answers,
            "wrong": wrong,
            "passed": passed,
        },
        session,
    )
    screened = not passed and left == 0
    if screened:  # in the same transaction as the attempt
        abandon(db, session, "failed the comprehension check", "screened_out")
    return ComprehensionResult(
        passed=passed, wrong=wrong, attempts_left=left, screened_out=screened
    )


def finish(db: Session, session: StudySession, answers: dict[str, Any]) -> SessionView:
    """Answer the questionnaire: the session completes, its library additions are committed,
    and the participant gets the completion code and Prolific's redirect URL."""
    if session.phase == Phase.DONE:
        return view(db, session)  # a second submit (double click, refresh) changes nothing
    require_active(session)
    if session.phase != Phase.QUESTIONNAIRE:
        raise Conflict(f"the questionnaire comes after the task (phase: {session.phase})")
    config = config_for(db, session)
    known = {q.id: q for q in config.questions}
    clean: dict[str, Any] = {}
    for key, value in answers.items():
        question = known.get(key)
        if question is None:
            raise Invalid(f"unknown question {key!r}")
        if question.kind == "likert":
            if not isinstance(value, int) or not 1 <= value <= 7:
                raise Invalid(f"answer to {key!r} must be a whole number from 1 to 7")
        elif not isinstance(value, str) or len(value) > 5000:
            raise Invalid(f"answer to {key!r} must be text of at most 5000 characters")
        clean[key] = value
    now = utcnow()
    session.questionnaire = clean
    session.phase, session.status, session.finished_at = Phase.DONE, SessionStatus.COMPLETED, now
    session.phase_started_at = now
    touch(session)
    if session.pilot and not session.rehearsal:  # a preview: no slot of its own, no library
        library_store.settle(db, session, LibraryStatus.DISCARDED)
    else:
        slot = db.get(Slot, session.slot_id)
        assert slot is not None
        slot.status, slot.completed_at = SlotStatus.COMPLETED, now
        library_store.settle(db, session, LibraryStatus.COMMITTED)
    events.log(db, session.experiment_id, "questionnaire", {"answers": clean}, session)
    events.log(
        db, session.experiment_id, "session_completed", {"score": len(session.built)}, session
    )
    return view(db, session)
