"""The experimenter API, behind the admin token: experiments from creation to export, with
their pilots, participant link and chain repairs."""

from __future__ import annotations

from typing import Literal

from fastapi import APIRouter, BackgroundTasks, Depends, Query, Request, Response
from sqlalchemy import select
from sqlalchemy.orm import Session

from natprog.api.deps import ServicesDep, require_admin
from natprog.api.responses.admin import (
    ConfigUpdated,
    EventView,
    Exclusion,
    ExperimentInfo,
    ExperimentView,
    Grid,
    Launched,
    ParticipantLink,
    PilotLink,
    RepairPlan,
    Results,
    SessionBrief,
    SessionEvents,
    SlotView,
)
from natprog.api.responses.common import ADMIN_AUTH, errors, file_response
from natprog.api.schemas import Body, LaunchBody, StatusBody
from natprog.db.models import Event, Experiment, Participant, ProlificSubmission, StudySession
from natprog.planning.proposers import cannot_run
from natprog.prolific.service import places_after_change
from natprog.states import Condition, ExperimentStatus
from natprog.study.config import ExperimentConfig
from natprog.study.errors import Conflict, NotFound
from natprog.study.experiments import lifecycle, pilot, slots
from natprog.study.prolific_formats import participant_url
from natprog.study.public_url import public_base

router = APIRouter(
    prefix="/api/admin",
    tags=["admin"],
    dependencies=[Depends(require_admin), *ADMIN_AUTH],
    responses=errors(429),  # wrong admin tokens are rate limited (natprog.api.ratelimit)
)


class PilotBody(Body):
    condition: Condition | None = None


def _base(services: ServicesDep, request: Request) -> str:
    """NATPROG_PUBLIC_URL, or else the address this server is served on: the links' base."""
    return public_base(services.settings, request)[0]


@router.post(
    "/experiments", status_code=201, response_model=ExperimentView, responses=errors(401, 422)
)
async def create_experiment(
    config: ExperimentConfig, services: ServicesDep, request: Request
) -> ExperimentView:
    made = await services.write(lambda db: lifecycle.summary(lifecycle.create(db, config)))
    return ExperimentView.of(made, _base(services, request))


@router.get("/experiments", response_model=list[ExperimentView], responses=errors(401, 422))
async def list_experiments(services: ServicesDep, request: Request) -> list[ExperimentView]:
    def work(db: Session) -> list[ExperimentInfo]:
        rows = db.scalars(select(Experiment).order_by(Experiment.created_at.desc())).all()
        return [lifecycle.summary(e) for e in rows]

    base = _base(services, request)
    return [ExperimentView.of(e, base) for e in await services.read(work)]


@router.get(
    "/experiments/{experiment_id}", response_model=ExperimentView, responses=errors(401, 404, 422)
)
async def get_experiment(
    experiment_id: str, services: ServicesDep, request: Request
) -> ExperimentView:
    found = await services.read(lambda db: lifecycle.summary(lifecycle.get(db, experiment_id)))
    return ExperimentView.of(found, _base(services, request))


@router.post(
    "/experiments/{experiment_id}/launch",
    response_model=Launched,
    responses=errors(401, 404, 409, 422),
)
async def launch(
    experiment_id: str, body: LaunchBody, services: ServicesDep, tasks: BackgroundTasks
) -> Launched:
    def work(db: Session) -> Launched:
        experiment = lifecycle.get(db, experiment_id)
        require_runnable(services, experiment)
        batches = lifecycle.launch(
            db, experiment, body.batches, body.conditions, live=body.live is not False
        )
        return Launched(batches=[b.index for b in batches], status=experiment.status)

    launched = await services.write(work)
    if services.settings.prolific_enabled:
        # New chains: Prolific offers their places at once (raising the places reopens an
        # AWAITING REVIEW or COMPLETED study); after the answer, with no transaction open.
        tasks.add_task(places_after_change, services.settings, services.sessions, experiment_id)
    return launched


@router.post(
    "/experiments/{experiment_id}/status",
    response_model=ExperimentInfo,
    responses=errors(401, 404, 409, 422),
)
async def set_status(experiment_id: str, body: StatusBody, services: ServicesDep) -> ExperimentInfo:
    def work(db: Session) -> ExperimentInfo:
        experiment = lifecycle.get(db, experiment_id)
        if body.status == ExperimentStatus.LIVE:
            require_runnable(services, experiment)
        return lifecycle.summary(lifecycle.set_status(db, experiment, body.status))

    return await services.write(work)


def require_runnable(services: ServicesDep, experiment: Experiment) -> None:
    """Refuse (409) to launch an experiment, or make it live, when this server cannot run
    its proposer: its participants' searches would silently run another (`cannot_run`)."""
    config = lifecycle.config_of(experiment)
    problem = cannot_run(
        config.proposer, embeddings=services.settings.embeddings, systems=config.conditions
    )
    if problem:
        raise Conflict(
            f"experiment {experiment.id} cannot run on this server: {problem}",
            "proposer_unavailable",
        )


@router.get(
    "/experiments/{experiment_id}/grid", response_model=Grid, responses=errors(401, 404, 422)
)
async def grid(experiment_id: str, services: ServicesDep) -> Grid:
    return await services.read(
        lambda db: lifecycle.status_grid(db, lifecycle.get(db, experiment_id))
    )


@router.get(
    "/experiments/{experiment_id}/results",
    response_model=Results,
    responses=errors(401, 404, 422),
)
async def get_results(
    experiment_id: str,
    services: ServicesDep,
    include_pilot: bool = Query(False, description="Count pilot (preview) sessions too."),
) -> Results:
    def work(db: Session) -> Results:
        # Imported here: the analysis stack (pandas, statsmodels, matplotlib) is ~170 MB that
        # the API process should only pay for when someone looks at results.
        from natprog.study.experiments.results import results

        lifecycle.get(db, experiment_id)
        return results(db, experiment_id, include_pilot)

    return await services.read(work)


@router.post("/slots/{slot_id}/fail", response_model=SlotView, responses=errors(401, 404, 409, 422))
async def fail_slot(slot_id: int, services: ServicesDep) -> SlotView:
    return SlotView.of(await services.write(lambda db: slots.fail(db, slot_id)))


@router.post(
    "/slots/{slot_id}/reopen", response_model=SlotView, responses=errors(401, 404, 409, 422)
)
async def reopen_slot(slot_id: int, services: ServicesDep) -> SlotView:
    return SlotView.of(await services.write(lambda db: slots.reopen(db, slot_id)))


@router.get(
    "/sessions/{session_id}/events",
    response_model=SessionEvents,
    responses=errors(401, 404, 422),
)
async def session_events(session_id: int, services: ServicesDep) -> SessionEvents:
    return await services.read(lambda db: _session_events(db, session_id))


def _exclusion(db: Session, session: StudySession) -> Exclusion | None:
    """The session's exclusion (natprog.prolific.review.exclude keeps it on the Prolific
    submission row), so that the console shows it, and whether it can still be undone."""
    participant = db.get(Participant, session.participant_id)
    if participant is None:
        return None
    row = db.get(ProlificSubmission, participant.prolific_session_id)
    if row is None or not row.excluded:
        return None
    # review.exclude stores one of the two; no action stored is a return, as it was asked.
    action: Literal["reject", "return"] = "reject" if row.exclusion_action == "reject" else "return"
    return Exclusion(action=action, sent=row.exclusion_done_at is not None)


def _session_events(db: Session, session_id: int) -> SessionEvents:
    session = db.get(StudySession, session_id)
    if session is None:
        raise NotFound(f"no session {session_id}")
    rows = db.scalars(select(Event).where(Event.session_id == session_id).order_by(Event.id)).all()
    # The session's and each event's views are their rows' columns of the same names, read
    # from the rows' attributes; the exclusion is the one field a session row does not hold.
    brief = SessionBrief.model_validate(session, from_attributes=True)
    brief.exclusion = _exclusion(db, session)
    return SessionEvents(
        session=brief, events=[EventView.model_validate(e, from_attributes=True) for e in rows]
    )


@router.get(
    "/experiments/{experiment_id}/export",
    response_class=Response,
    response_model=None,
    responses={
        **file_response("application/zip", "The export: CSVs, events.jsonl and a README."),
        **errors(401, 404, 422),
    },
)
async def export(
    experiment_id: str,
    services: ServicesDep,
    pseudonymise: bool = Query(False),
    include_pilot: bool = Query(False, description="Add pilot (preview) sessions."),
) -> Response:
    from natprog.study.export.archive import export_zip

    def work(db: Session) -> bytes:
        lifecycle.get(db, experiment_id)
        return export_zip(db, experiment_id, pseudonymise=pseudonymise, include_pilot=include_pilot)

    data = await services.read(work)
    suffix = "-pseudonymised" if pseudonymise else ""
    return Response(
        data,
        media_type="application/zip",
        headers={"Content-Disposition": f'attachment; filename="{experiment_id}{suffix}.zip"'},
    )


@router.get(
    "/experiments/{experiment_id}/bonus.csv",
    response_class=Response,
    response_model=None,
    responses={
        **file_response("text/csv", "Prolific's bulk bonus format: PID,amount."),
        **errors(401, 404, 422),
    },
)
async def bonus(
    experiment_id: str, services: ServicesDep, pseudonymise: bool = Query(False)
) -> Response:
    from natprog.study.export.archive import bonus_csv_for

    def work(db: Session) -> str:
        lifecycle.get(db, experiment_id)
        return bonus_csv_for(db, experiment_id, pseudonymise=pseudonymise)

    return Response(
        await services.read(work),
        media_type="text/csv",
        headers={"Content-Disposition": f'attachment; filename="{experiment_id}-bonus.csv"'},
    )


@router.post(
    "/experiments/{experiment_id}/pilot",
    status_code=201,
    response_model=PilotLink,
    responses=errors(401, 404, 409, 422),
)
async def start_pilot(
    experiment_id: str, body: PilotBody, services: ServicesDep, request: Request
) -> PilotLink:
    """A preview link that walks the whole participant flow without taking a slot."""
    base = _base(services, request)

    def work(db: Session) -> PilotLink:
        made = pilot.start(db, lifecycle.get(db, experiment_id), body.condition).session
        return PilotLink(
            session_id=made.id,
            token=made.token,
            url=f"{base}/study/{experiment_id}?pilot={made.token}",
            condition=made.condition,
            generation=made.generation,
            chain_id=made.chain_id,
        )

    return await services.write(work)


@router.put(
    "/experiments/{experiment_id}/config",
    response_model=ConfigUpdated,
    responses=errors(401, 404, 409, 422),
)
async def update_config(
    experiment_id: str, config: ExperimentConfig, services: ServicesDep
) -> ConfigUpdated:
    """Edit a draft's config (texts, questions, comprehension check, codes, deadlines)."""
    updated = await services.write(
        lambda db: lifecycle.summary(
            lifecycle.update_config(db, lifecycle.get(db, experiment_id), config)
        )
    )
    return ConfigUpdated.of(updated)


@router.get("/slots/{slot_id}/repair", response_model=RepairPlan, responses=errors(401, 404, 422))
async def repair_plan(slot_id: int, services: ServicesDep) -> RepairPlan:
    """What rejecting this slot's completed session would do (see POST …/reopen)."""
    return RepairPlan.of(await services.read(lambda db: slots.repair_plan(db, slot_id)))


@router.get(
    "/experiments/{experiment_id}/link",
    response_model=ParticipantLink,
    responses=errors(401, 404, 422),
)
async def link(experiment_id: str, services: ServicesDep, request: Request) -> ParticipantLink:
    await services.read(lambda db: lifecycle.get(db, experiment_id))
    base, source, warning = public_base(services.settings, request)
    return ParticipantLink(
        participant_url=participant_url(base, experiment_id),
        base_url=base,
        source=source,
        warning=warning,
    )
