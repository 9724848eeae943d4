"""What the participant app shows of a session: its view, the library as listed, the
study's texts with their placeholders filled, and where the session stands."""

from __future__ import annotations

from collections.abc import Callable
from datetime import datetime, timedelta
from typing import Any, TypedDict

from sqlalchemy import and_, bindparam, select
from sqlalchemy.orm import Session

from natprog.craftlite import State
from natprog.db.base import columns
from natprog.db.models import Event, PlannerJob, StudySession, utcnow
from natprog.states import ACTIVE_JOB, Phase, SessionStatus
from natprog.study import library_store
from natprog.study.config import ExperimentConfig
from natprog.study.errors import Unauthorized
from natprog.study.lru import Lru
from natprog.study.money import current_currency, money
from natprog.study.prolific_formats import completion_url
from natprog.study.sessions import deadlines
from natprog.study.sessions.access import (
    ACTIVE_JOB_OF_SESSION,
    config_for,
    context_for,
    note_rev,
    seconds_left,
    with_rev,
)
from natprog.study.sessions.ending import ENDED, end_code
from natprog.study.sessions.view_models import (
    ActiveJobRef,
    CallStep,
    ComprehensionItem,
    DPMacroView,
    DSProgramView,
    GoalView,
    LibraryItem,
    NPDecompositionView,
    SessionView,
    SubProblemStep,
    TutorialProgress,
)
from natprog.systems import DPLibrary, DSLibrary, Library, entry_key

# What the view shows of the session's active job, when it is not read with the session.
_ACTIVE_JOB_REF = select(PlannerJob.id, PlannerJob.status, PlannerJob.goal).where(
    ACTIVE_JOB_OF_SESSION
)

_VIEW_BY_TOKEN = (
    with_rev(PlannerJob.id, PlannerJob.status, PlannerJob.goal)
    .outerjoin(
        PlannerJob,
        and_(PlannerJob.session_id == StudySession.id, PlannerJob.status.in_(ACTIVE_JOB)),
    )
    .where(StudySession.token == bindparam("token"))
    .limit(1)
)


# Listings already built, by the parsed library (its identity: the entry holds it, so the id is
# not reused while the entry lives) and the session it was listed for: a listing depends on
# nothing else, and the view is built on every participant request that answers with it, so
# building each row's model again (~5 µs a row) is done once per library and session.
_LISTINGS: Lru[tuple[int, int], tuple[library_store.Shared, tuple[LibraryItem, ...]]] = Lru(
    library_store.CACHE_SIZE * 2
)


def library_view(
    library: library_store.Shared, rows: list[library_store.Placed], session: StudySession
) -> list[LibraryItem]:
    """`listing` of the session's library, kept while its parsed library is: the rows'
    models are never changed once built, so every view of the same rows shares them."""
    key = (id(library), session.id)
    hit = _LISTINGS.get(key)
    if hit is not None and hit[0] is library:
        return list(hit[1])
    listed = listing(library, rows, session)
    _LISTINGS.put(key, (library, tuple(listed)))
    return listed


def listing(
    library: library_store.Shared, rows: list[library_store.Placed], session: StudySession
) -> list[LibraryItem]:
    """The library as the participant's library browser lists it, oldest first, each
    interaction once. The library itself is a multiset (NP scores a decomposition by how often
    it was learnt), but a browser listing the same entry four times, and a count that
    disagrees with the badge, only confuse: entries that show the same (by `entry_key`, a DS
    call to a repeat read as a call to its first copy) are one row, the oldest, "yours" if the
    participant taught any copy. `position` stays the entry's place in the library, which
    DS calls name; the listing's length is the session view's `library_size`."""
    listed: list[LibraryItem] = []
    by_key: dict[str, LibraryItem] = {}
    first_of: dict[int, int] = {}  # library position -> position of the row that lists it
    make = _item_of(library.library)
    for i, (row, entry) in enumerate(zip(rows, library.entries, strict=True)):
        shown = _calls_to_first_copies(entry, first_of)
        key = entry_key(shown)
        kept = by_key.get(key)
        mine = row.session_id == session.id
        if kept is not None:
            first_of[i] = kept.position
            kept.mine = kept.mine or mine
            continue
        first_of[i] = i
        item = make(Listed(id=row.id, position=i, generation=row.generation, mine=mine), shown)
        by_key[key] = item
        listed.append(item)
    return listed


class Listed(TypedDict):
    """What the listing adds to an entry: its row, its place, whose it is."""

    id: int
    position: int
    generation: int
    mine: bool


def _dp_item(at: Listed, entry: dict[str, Any]) -> LibraryItem:
    return DPMacroView(**at, name=entry["name"], steps=entry["steps"])


def _ds_item(at: Listed, entry: dict[str, Any]) -> LibraryItem:
    steps = [CallStep(call=s["call"]) if isinstance(s, dict) else s for s in entry["steps"]]
    return DSProgramView(**at, goal=entry["goal"], hint=entry["hint"], steps=steps)


def _np_item(at: Listed, entry: dict[str, Any]) -> LibraryItem:
    steps = [
        SubProblemStep(goal=s["goal"], hint=s["hint"]) if isinstance(s, dict) else s
        for s in entry["steps"]
    ]
    return NPDecompositionView(**at, goal=entry["goal"], hint=entry["hint"], steps=steps)


def _item_of(library: Library) -> Callable[[Listed, dict[str, Any]], LibraryItem]:
    """How an entry (`Shared.entries`' JSON) of this kind of library is listed."""
    if isinstance(library, DPLibrary):
        return _dp_item
    return _ds_item if isinstance(library, DSLibrary) else _np_item


def _calls_to_first_copies(entry: dict[str, Any], first_of: dict[int, int]) -> dict[str, Any]:
    """`entry` with each DS call (`{"call": position}`) pointing at the first copy of its
    callee, so that programs differing only in which copy they call list once."""
    steps = entry.get("steps")
    if not isinstance(steps, list) or not any(isinstance(s, dict) and "call" in s for s in steps):
        return entry
    return {
        **entry,
        "steps": [
            {**s, "call": first_of.get(s["call"], s["call"])}
            if isinstance(s, dict) and isinstance(s.get("call"), int)
            else s
            for s in steps
        ],
    }


def view_by_token(db: Session, token: str | None) -> SessionView:
    """`view` of the caller's session (`by_token`'s 401s), its active job read in the
    statement that reads the session and its config revision: two statements in all (that
    one and the library's row ids) when this process has the config and library parsed."""
    if not token:
        raise Unauthorized("missing participant token")
    row = db.execute(_VIEW_BY_TOKEN, {"token": token}).first()
    if row is None:
        raise Unauthorized("unknown participant token")
    session = note_rev(db, row[0], row[1])
    job = None if row[2] is None else ActiveJobRef(id=row[2], status=row[3], goal=row[4])
    return view(db, session, job)


_UNREAD: Any = object()


def view(db: Session, session: StudySession, job: ActiveJobRef | None = _UNREAD) -> SessionView:
    """Everything the participant app shows, from the server's point of view; `job`, the
    active job's id, status and goal (or None), when the caller has read it already."""
    config = config_for(db, session)
    ctx = context_for(session, config)
    state = State.from_json(session.state)
    library, rows = library_store.shared(db, session)
    listed = library_view(library, rows, session)
    if job is _UNREAD:
        row = columns(db, _ACTIVE_JOB_REF, {"session_id": session.id}).first()
        job = None if row is None else ActiveJobRef(id=row.id, status=row.status, goal=row.goal)
    code = end_code(session, config)
    return SessionView(
        **study_text(config),
        **phase_view(session, config),
        session_id=session.id,
        status=session.status,
        phase=session.phase,
        goals=[GoalView(item=g, built=g in session.built) for g in ctx.goals],
        score=len(session.built),
        mode=session.condition,
        generation=session.generation,
        inventory=state.inventory(),
        slots=state.slot_names(),
        seconds_left=seconds_left(session),
        session_seconds=config.session_seconds,
        task_ends_at=session.task_ends_at,
        recipe_book=ctx.book.recipe_table,  # validated into the model's own copy
        library=listed,
        library_size=len(listed),  # the badge counts what the browser lists
        job=job,
        submissions=session.submissions,
        questions=config.questions,
        bonus_per_goal=config.bonus_per_goal,
        currency=current_currency(),
        solver_timeout=config.solver_timeout,
        workspace=session.workspace,
        workspace_rev=session.workspace_rev,
        completion_code=code,
        redirect_url=None if code is None else completion_url(code),
        tutorial_progress=tutorial_progress(db, session),
    )


def fill(text: str, config: ExperimentConfig, currency: str | None = None) -> str:
    """The placeholders a study text may use, filled in from the config; amounts in the
    currency Prolific pays in (NATPROG_PROLIFIC_CURRENCY unless `currency` is given)."""
    currency = currency or current_currency()
    minutes = config.session_minutes
    values = {
        "minutes": f"{minutes:g} minute" + ("" if minutes == 1 else "s"),
        "goals": str(config.goals_per_generation),
        "bonus": money(config.bonus_per_goal, currency),
        "max_bonus": money(config.bonus_per_goal * config.goals_per_generation, currency),
        "currency": currency,
    }
    for key, value in values.items():
        text = text.replace("{" + key + "}", value)
    return text


class StudyText(TypedDict):
    """The experimenter's texts as the session view shows them (`study_text`)."""

    consent_text: str
    ethics_reference: str
    contact: str
    data_retention: str
    instructions_text: str
    comprehension: list[ComprehensionItem]
    comprehension_attempts: int


# The texts as built for a config object (kept while it lives: `config.parsed` keeps one per
# experiment and revision) and currency: filling the placeholders of the two texts was a tenth
# of a session view's build, on every request that answers with one.
_TEXTS: Lru[tuple[int, str], tuple[ExperimentConfig, StudyText]] = Lru(64)


def study_text(config: ExperimentConfig) -> StudyText:
    """The experimenter's consent and instructions (Markdown) and the comprehension check,
    without its answers. Shared by every view of the config: never change it."""
    key = (id(config), current_currency())
    hit = _TEXTS.get(key)
    if hit is not None and hit[0] is config:
        return hit[1]
    text = _study_text(config)
    _TEXTS.put(key, (config, text))
    return text


def _study_text(config: ExperimentConfig) -> StudyText:
    return StudyText(
        consent_text=fill(config.consent_text, config),
        ethics_reference=config.ethics_reference,
        contact=config.contact,
        data_retention=config.data_retention,
        instructions_text=fill(config.instructions_text, config),
        comprehension=[
            ComprehensionItem(id=q.id, text=q.text, options=q.options) for q in config.comprehension
        ],
        comprehension_attempts=config.comprehension_attempts,
    )


class Standing(TypedDict):
    """Where a session stands, as the session view shows it (`phase_view`)."""

    end_reason: str | None
    ended_message: str | None
    deadline_at: datetime | None
    deadline_phase: str | None
    deadline_seconds: float | None
    comprehension_passed: bool
    comprehension_attempts_left: int
    pilot: bool
    time_up: bool


def phase_view(session: StudySession, config: ExperimentConfig) -> Standing:
    """Where the session stands: its deadline, why it ended, the comprehension check."""
    deadline = (
        deadlines.current(session, config) if session.status == SessionStatus.ACTIVE else None
    )
    return Standing(
        end_reason=session.end_reason,
        ended_message=None
        if session.status != SessionStatus.ABANDONED
        else ENDED.get(session.end_reason or "lease", ENDED["lease"]),
        deadline_at=None if deadline is None else deadline.at,
        deadline_phase=None if deadline is None else deadline.phase,
        deadline_seconds=None
        if deadline is None
        else max(0.0, (deadline.at - utcnow()).total_seconds()),
        comprehension_passed=session.comprehension_passed or not config.comprehension,
        comprehension_attempts_left=max(
            0, config.comprehension_attempts - session.comprehension_attempts
        ),
        pilot=session.pilot,
        time_up=time_ran_out(session),
    )


PROGRESS_EVENT = "tutorial_progress"


def tutorial_progress(db: Session, session: StudySession) -> TutorialProgress | None:
    """The latest saved progress through the instructions, while the session is in them."""
    if session.phase != Phase.INSTRUCTIONS or session.status != SessionStatus.ACTIVE:
        return None
    payload = db.scalar(
        select(Event.payload)
        .where(Event.session_id == session.id, Event.kind == PROGRESS_EVENT)
        .order_by(Event.id.desc())
        .limit(1)
    )
    if not isinstance(payload, dict) or not isinstance(payload.get("step"), int):
        return None
    return TutorialProgress(step=payload["step"], checking=bool(payload.get("checking")))


def time_ran_out(session: StudySession) -> bool:
    """The task ended because its time ran out (not by "I'm done"): the app says so before
    the questionnaire."""
    if session.phase != "questionnaire" or session.task_ends_at is None:
        return False
    # 2 s of slack: the app's own clock may end the task a moment before the server's.
    ended = session.phase_started_at
    return ended is not None and ended >= session.task_ends_at - timedelta(seconds=2)
