"""The participant API: entry from a Prolific link, then everything a session does.

Every route that changes something returns only after its change and its event are
committed (see `natprog.study.sessions`). Writes go through `caller.write` (api/deps.py): the
session re-read under its row lock, the whole transaction in one thread-pool call; or, for the
page's most frequent writes, `caller.keep`: the lock taken by the statement that keeps the
lease. A write route that answers with the view builds it from the session it locked, in the
same unit of work (`caller.write_then_view`).
"""

from __future__ import annotations

import json

from fastapi import APIRouter, Request, status
from sqlalchemy.orm import Session
from starlette.concurrency import run_in_threadpool

from natprog.api.deps import CallerDep, ReaderDep, ServicesDep
from natprog.api.ratelimit import client_address
from natprog.api.responses.common import PARTICIPANT_AUTH, Ok, errors
from natprog.api.responses.participant import (
    DPRunResponse,
    DPTeachResponse,
    EnteredSession,
    EnterResponse,
    Heartbeat,
    JobView,
    NotEntered,
    PublicInfo,
    SessionView,
    SuggestedGoal,
    WorkspaceSaved,
)
from natprog.api.schemas import (
    EnterBody,
    FinishBody,
    HintBody,
    JobBody,
    PhaseBody,
    ProgramBody,
    TeachBody,
    UiEventBody,
    WorkspaceBody,
)
from natprog.db.models import StudySession
from natprog.jobs import JobOutcome
from natprog.prolific import entry as prolific_entry
from natprog.states import EntryKind, JobStatus
from natprog.study import events
from natprog.study.errors import Invalid
from natprog.study.experiments import assignment, lifecycle
from natprog.study.experiments.assignment import PROLIFIC_ID
from natprog.study.prolific_formats import completion_url
from natprog.study.searches import outcomes, search_jobs
from natprog.study.sessions import access, activity, dp, ending, phases

router = APIRouter(tags=["participant"])
MAX_EVENT_BYTES = 10_000
MAX_WORKSPACE_BYTES = 200_000


@router.get(
    "/api/experiments/{experiment_id}/public", response_model=PublicInfo, responses=errors(404, 422)
)
async def public_info(experiment_id: str, services: ServicesDep) -> PublicInfo:
    """What the entry page may show before a participant has a session."""
    # Read through `services.read` (one call that opens, uses and closes the session), not a
    # yield dependency: FastAPI closes those in another thread-pool call, so under a burst
    # (200 entries at once) every connection was held by a request waiting for a thread to
    # close it while every thread waited for a connection: 503s after the pool's 30 s timeout.
    # `quick`: one indexed read, on SQLite on the event loop, not queued for a pool thread
    # behind the entries of an arrival wave (p95 382 ms at 50 arrivals, RESULTS §20b).
    # (A comment, not the docstring: the docstring is the OpenAPI description.)
    experiment, config = await services.read(
        lambda db: lifecycle.get_with_config(db, experiment_id), quick=True
    )
    return PublicInfo(
        id=experiment.id,
        status=experiment.status,
        session_minutes=config.session_minutes,
        bonus_per_goal=config.bonus_per_goal,
        currency=services.settings.prolific_currency,
        goals_per_generation=config.goals_per_generation,
    )


@router.post(
    "/api/experiments/{experiment_id}/enter",
    response_model=EnterResponse,
    responses=errors(403, 404, 409, 422, 429, 503),
)
async def enter(
    experiment_id: str, body: EnterBody, services: ServicesDep, request: Request
) -> EnteredSession | NotEntered:
    # A newcomer to a study published on Prolific takes a slot only once Prolific vouches for
    # its SESSION_ID (asked here, before the write and outside the experiment's lock; 403 if
    # Prolific does not, 503 + Retry-After while it cannot say); a newcomer to any other
    # experiment counts against its address's limit (natprog.prolific.entry).
    await admit(experiment_id, body, services, request)
    entry = await services.write(
        lambda db: assignment.enter(
            db, experiment_id, body.prolific_pid, body.study_id, body.session_id
        ),
        locks=[assignment.ExperimentLock(experiment_id)],  # entries queue for it in the loop
    )
    if entry.kind == EntryKind.SESSION:
        token, session_id = entry.token, entry.session_id
        assert token is not None and session_id is not None  # what a session entry carries
        return EnteredSession(
            status=EntryKind.SESSION,
            message=entry.message,
            token=token,
            session_id=session_id,
            resumed=entry.resumed,
        )
    return NotEntered(
        status=entry.kind,
        message=entry.message,
        retry_after=entry.retry_after,
        completion_code=entry.completion_code,
        redirect_url=completion_url(entry.completion_code) if entry.completion_code else None,
    )


async def admit(
    experiment_id: str, body: EnterBody, services: ServicesDep, request: Request
) -> None:
    """Raise unless this entry may go on to assignment (see `enter`)."""
    if not (
        PROLIFIC_ID.match(body.prolific_pid or "") and PROLIFIC_ID.match(body.session_id or "")
    ):
        return  # assignment refuses it with the reason (422)
    gate = await services.read(
        lambda db: prolific_entry.gate(db, experiment_id, body.prolific_pid, body.session_id)
    )
    if gate.limited:
        limit = getattr(request.app.state, "entry_limit", None)
        if limit is None:  # one per app: its buckets are the app's
            settings = services.settings
            limit = prolific_entry.AddressLimit(settings.entry_burst, settings.entry_per_minute)
            request.app.state.entry_limit = limit
        limit.take(client_address(request))
        return
    verifier = prolific_entry.verifier_for(services.settings)
    if gate.check is None or verifier is None:
        return
    await run_in_threadpool(verifier.verify, gate.check, body.study_id)


# The most frequent requests first (the view, UI events, saves, heartbeats): the router tries
# the routes in order, a few µs each (docs/decisions.md D13).
@router.get(
    "/api/session",
    response_model=SessionView,
    responses=errors(401, 409, 422),
    openapi_extra=PARTICIPANT_AUTH,
)
async def get_session(caller: ReaderDep) -> SessionView:
    return await caller.view()


@router.post(
    "/api/session/events",
    response_model=Ok,
    responses=errors(401, 422, 429),
    openapi_extra=PARTICIPANT_AUTH,
)
async def ui_event(body: UiEventBody, caller: CallerDep) -> Ok:
    size = len(json.dumps(body.payload))
    if size > MAX_EVENT_BYTES:
        raise Invalid(f"event payload over {MAX_EVENT_BYTES} bytes")
    caller.limits.take_event(caller.token or "", size)
    event = activity.UiEvent(body.kind, body.payload)
    await caller.keep(lambda db, token: activity.record_ui_events(db, token, [event]))
    return Ok(ok=True)


@router.put(
    "/api/session/workspace",
    response_model=WorkspaceSaved,
    responses=errors(401, 409, 422),
    openapi_extra=PARTICIPANT_AUTH,
)
async def save_workspace(body: WorkspaceBody, caller: CallerDep) -> WorkspaceSaved:
    if len(json.dumps(body.workspace)) > MAX_WORKSPACE_BYTES:
        raise Invalid(f"the workspace is over {MAX_WORKSPACE_BYTES // 1000} kB")

    def work(db: Session, token: str | None) -> WorkspaceSaved:
        lease = activity.save_workspace(db, token, body.workspace, body.base_rev)
        # What a heartbeat answers too: the save kept the lease, so the page skips one.
        return WorkspaceSaved(
            workspace_rev=lease.workspace_rev,
            seconds_left=access.seconds_left(lease),
            phase=lease.phase,
        )

    return await caller.keep(work)


@router.post(
    "/api/session/heartbeat",
    response_model=Heartbeat,
    responses=errors(401, 409, 422),
    openapi_extra=PARTICIPANT_AUTH,
)
async def heartbeat(caller: CallerDep) -> Heartbeat:
    return await caller.keep(lambda db, token: heartbeat_of(activity.heartbeat(db, token)))


def heartbeat_of(lease: access.Lease) -> Heartbeat:
    """What a heartbeat answers (and an event batch, which keeps the lease as one does)."""
    return Heartbeat(
        ok=True,
        seconds_left=access.seconds_left(lease),
        phase=lease.phase,
        workspace_rev=lease.workspace_rev,
    )


@router.post(
    "/api/session/phase",
    response_model=SessionView,
    responses=errors(401, 409, 422),
    openapi_extra=PARTICIPANT_AUTH,
)
async def set_phase(body: PhaseBody, caller: CallerDep) -> SessionView:
    _, view = await caller.write_then_view(
        lambda db, session: phases.advance(db, session, body.phase, body.agree)
    )
    return view


@router.post(
    "/api/session/finish",
    response_model=SessionView,
    responses=errors(401, 409, 422),
    openapi_extra=PARTICIPANT_AUTH,
)
async def finish(body: FinishBody, caller: CallerDep) -> SessionView:
    return await caller.write(lambda db, session: phases.finish(db, session, body.answers))


@router.post(
    "/api/session/dp/run",
    response_model=DPRunResponse,
    responses=errors(401, 409, 422),
    openapi_extra=PARTICIPANT_AUTH,
)
async def dp_run(body: ProgramBody, caller: CallerDep) -> DPRunResponse:
    result, view = await caller.write_then_view(
        lambda db, session: dp.dp_run(db, session, body.program)
    )
    return DPRunResponse(
        ok=result.ok,
        actions=result.actions,
        failure=result.failure,
        built=result.built,
        session=view,
    )


@router.post(
    "/api/session/dp/teach",
    response_model=DPTeachResponse,
    responses=errors(401, 409, 422),
    openapi_extra=PARTICIPANT_AUTH,
)
async def dp_teach(body: TeachBody, caller: CallerDep) -> DPTeachResponse:
    macro, view = await caller.write_then_view(
        lambda db, session: dp.dp_teach(db, session, body.name, body.program)
    )
    return DPTeachResponse(macro=macro, session=view)


@router.post(
    "/api/session/jobs",
    status_code=status.HTTP_202_ACCEPTED,
    response_model=JobView,
    responses=errors(401, 409, 422),
    openapi_extra=PARTICIPANT_AUTH,
)
async def submit_job(body: JobBody, caller: CallerDep) -> JobView:
    # The library's hints are scored by the model before the write, in a thread of their own:
    # inside it the model (seconds for a large library the first time) held the session's
    # lock, and on SQLite the write gate every participant's writes queue on. The write only
    # reads the scores; if the library grew in between, the new hints are scored outside
    # again and the write retried (a comment: the docstring is the OpenAPI description).
    scores: search_jobs.Scores | None = None
    texts: list[str] = []
    if caller.services.settings.embeddings:
        hint, texts = await caller.read(
            lambda db, session: search_jobs.to_score(db, session, body.goal, body.hint)
        )
        scores = search_jobs.Scores(hint, {})
    similarity = scores
    while True:
        if scores is not None and texts:
            scores.scores.update(
                await run_in_threadpool(caller.services.similarity, scores.hint, texts)
            )

        def work(db: Session, session: StudySession) -> JobView:
            job = search_jobs.submit(
                db,
                caller.services.runner,
                session,
                body.goal,
                body.hint,
                similarity,
                body.budget_expansions,
            )
            return search_jobs.view(job)

        try:
            return await caller.write(work)
        except search_jobs.StaleScores as stale:
            texts = stale.missing


@router.get(
    "/api/session/jobs/{job_id}",
    response_model=JobView,
    responses=errors(401, 404, 422),
    openapi_extra=PARTICIPANT_AUTH,
)
async def get_job(job_id: str, caller: CallerDep) -> JobView:
    # The most frequent request under load: the session is read without its JSON state and
    # workspace (a comment: the docstring is the OpenAPI description).
    return await caller.read_light(lambda db, session: search_jobs.get(db, session, job_id))


@router.post(
    "/api/session/jobs/{job_id}/cancel",
    response_model=JobView,
    responses=errors(401, 404, 422),
    openapi_extra=PARTICIPANT_AUTH,
)
async def cancel_job(job_id: str, caller: CallerDep) -> JobView:
    # A running search's cancel is recorded as the job's outcome at once, unless the runner's
    # workers record it themselves (RQ's do, the moment it reaches them): with the local pool
    # it was final only when the search process, niced and on busy cores, had seen its flag
    # and answered, 0.3-0.5 s on a loaded machine. The search still stops by its flag (or is
    # killed); its own outcome, arriving later, finds the job final (`apply_outcome` notes a
    # hard stop). Only a search this process's runner runs (a worker elsewhere may have claimed
    # it). A comment, not the docstring: the docstring is the OpenAPI description.
    record = not getattr(caller.services.runner, "records_cancels", False)

    def work(db: Session, session: StudySession) -> search_jobs.Cancelled:
        # Before the cancel, which may end it at once; asked only when it matters (RQ's queue
        # is a Redis round trip inside this transaction).
        ours = record and job_id in caller.services.runner.active()
        answer = search_jobs.cancel(db, caller.services.runner, session, job_id)
        view = answer.view
        if ours and view.status == JobStatus.RUNNING and view.cancel_requested:
            seconds = round(view.elapsed, 3)
            cancelled = JobOutcome(job_id, JobStatus.CANCELLED, None, None, None, seconds)
            outcomes.apply_outcome(db, cancelled)
            # The outcome recorded here is the answer (the runner's, after the commit, is not).
            return search_jobs.Cancelled(search_jobs.get(db, session, job_id))
        return answer

    answer = await caller.write(work)
    caller.services.job_events.notify(job_id)  # committed: the job's streams show it now
    return answer.view


@router.post(
    "/api/session/suggest-goal",
    response_model=SuggestedGoal,
    responses=errors(401, 409, 422),
    openapi_extra=PARTICIPANT_AUTH,
)
async def suggest_goal(body: HintBody, caller: CallerDep) -> SuggestedGoal:
    """The item whose name is most like the hint, for a search problem given without a goal.
    The model runs before the session is locked: no write waits for it."""
    await caller.read(lambda _db, session: ending.require_active(session))
    goal = await run_in_threadpool(_suggest, body.hint, caller.services.settings.embeddings)

    def work(db: Session, session: StudySession) -> SuggestedGoal:
        ending.require_active(session)
        access.touch(session)
        events.log(
            db, session.experiment_id, "goal_suggested", {"hint": body.hint, "goal": goal}, session
        )
        return SuggestedGoal(goal=goal, hint=body.hint)

    return await caller.write(work)


def _suggest(hint: str, embeddings: bool) -> str:
    if embeddings:
        from natprog.embeddings import suggest_goal as by_embedding

        return by_embedding(hint)
    return _by_words(hint)


def _by_words(hint: str) -> str:
    """Without the model: the craftable item named in the hint, longest name first."""
    from natprog.craftlite import CRAFTABLE

    text = hint.lower().replace(" ", "_")
    for item in sorted(CRAFTABLE, key=len, reverse=True):
        if item in text:
            return item
    raise Invalid("no item name found in the hint: choose the goal yourself")
