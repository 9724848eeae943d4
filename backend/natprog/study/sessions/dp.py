"""Direct programming (the DP condition): running a program on the session's state, and
teaching a macro to the chain's library."""

from __future__ import annotations

from sqlalchemy.orm import Session

from natprog.craftlite import State
from natprog.db.models import StudySession
from natprog.db.unit_of_work import keep
from natprog.study import events, library_store
from natprog.study.errors import Conflict, Invalid
from natprog.study.sessions import limits
from natprog.study.sessions.access import config_for, context_for, record_built, touch
from natprog.study.sessions.ending import require_task
from natprog.study.sessions.view_models import DPFailure, DPRunResult, TaughtMacro
from natprog.systems import DPError, DPLibrary

MAX_PROGRAM_STEPS = 200


def check_program(program: list[str]) -> list[str]:
    if not program:
        raise Invalid("the program is empty")
    if len(program) > MAX_PROGRAM_STEPS:
        raise Invalid(f"the program has {len(program)} steps, at most {MAX_PROGRAM_STEPS} allowed")
    steps = [s.strip() for s in program]
    if any(not s or len(s) > 100 for s in steps):
        raise Invalid("each step is an action or a macro name of 1–100 characters")
    return steps


def _dp_library(db: Session, session: StudySession, *, shared: bool = False) -> DPLibrary:
    """The session's DP library: a new object (a teach adds to it), or with `shared` the one
    this process keeps for these rows (a run only reads it)."""
    if session.condition != "dp":
        raise Conflict(f"this session uses {session.condition.upper()}, not direct programming")
    library = (
        library_store.shared(db, session)[0].library
        if shared
        else library_store.library_for(db, session)[0]
    )
    assert isinstance(library, DPLibrary)
    return library


def dp_run(db: Session, session: StudySession, program: list[str]) -> DPRunResult:
    """Run a DP program atomically on the session's state; a failure changes nothing."""
    require_task(session)
    steps = check_program(program)
    library = _dp_library(db, session, shared=True)
    ctx = context_for(session, config_for(db, session))
    before = State.from_json(session.state)
    touch(session)
    session.submissions += 1
    try:
        result = library.run(ctx.book, before, steps)
    except DPError as err:
        events.log(
            db,
            session.experiment_id,
            "dp_run",
            {"program": steps, "ok": False, "error": str(err)},
            session,
        )
        keep(db, "a failed run is counted and logged")
        raise Invalid(str(err)) from None
    built: list[str] = []
    failure: DPFailure | None = None
    if result.ok:
        session.state = result.state.to_json()
        built = record_built(session, ctx, before, result.state)
    else:
        f = result.failure
        assert f is not None
        failure = DPFailure(
            step=f.step,
            step_text=f.step_text,
            message=f.message(),
            action=f.action,
            action_text=f.action_text,
            reason=f.reason,
        )
    events.log(
        db,
        session.experiment_id,
        "dp_run",
        {
            "program": steps,
            "ok": result.ok,
            "actions": len(result.actions),
            "failure": None if failure is None else failure.model_dump(),
            "built": built,
        },
        session,
    )
    return DPRunResult(ok=result.ok, actions=result.actions, failure=failure, built=built)


def dp_teach(db: Session, session: StudySession, name: str, program: list[str]) -> TaughtMacro:
    require_task(session)
    steps = check_program(program)
    library = _dp_library(db, session)
    touch(session)
    try:
        limits.check_teach(config_for(db, session), library, session.id, steps)
        macro = library.define(
            name, steps, {"generation": session.generation, "session": session.id}
        )
    except DPError as err:
        events.log(
            db,
            session.experiment_id,
            "dp_teach",
            {"name": name, "program": steps, "ok": False, "error": str(err)},
            session,
        )
        keep(db, "a refused macro is logged")
        raise Invalid(str(err)) from None
    [row] = library_store.stage(db, session, library, [len(library) - 1])
    db.flush()  # the entry's id, for the event
    # A successful Teach is an event of its own (as a refused one is), not only library_add.
    events.log(
        db,
        session.experiment_id,
        "dp_teach",
        {"name": macro.name, "program": steps, "ok": True, "entry_id": row.id},
        session,
    )
    events.log(db, session.experiment_id, "library_add", {"entries": [row.entry]}, session)
    return TaughtMacro(name=macro.name, steps=list(macro.steps), id=row.id)
