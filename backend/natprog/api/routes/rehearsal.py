"""Rehearsal endpoints (issue 23): the admin side of `natprog rehearse`.

A rehearsal's simulated participants take their places here (with the admin token, never
through Prolific), then walk the participant API with their session tokens as a browser does.
"""

from __future__ import annotations

from fastapi import APIRouter, Depends, Query
from pydantic import Field
from sqlalchemy.orm import Session

from natprog.api.deps import ServicesDep, require_admin
from natprog.api.responses.common import ADMIN_AUTH, errors
from natprog.api.responses.rehearsal import RehearsalCleaned, RehearsalSeat, RehearsalStopped
from natprog.api.schemas import Body
from natprog.states import Condition
from natprog.study.experiments import rehearsal
from natprog.study.experiments.assignment import ExperimentLock

admin = APIRouter(
    prefix="/api/admin",
    tags=["admin"],
    dependencies=[Depends(require_admin), *ADMIN_AUTH],
    responses=errors(429),
)


class SeatBody(Body):
    conditions: list[Condition] | None = Field(
        default=None, max_length=3, description="Only chains of these conditions (default all)."
    )


@admin.post(
    "/experiments/{experiment_id}/rehearsal/seats",
    response_model=RehearsalSeat,
    responses=errors(401, 404, 409, 422),
)
async def take_seat(experiment_id: str, body: SeatBody, services: ServicesDep) -> RehearsalSeat:
    """A rehearsal session leasing the next open slot of a draft (a pilot that takes it)."""

    def work(db: Session) -> RehearsalSeat:
        seat = rehearsal.take_seat(db, experiment_id, body.conditions)
        if seat.session is None:
            wait = rehearsal.WAIT_SECONDS if seat.status == "wait" else None
            return RehearsalSeat(status=seat.status, retry_after=wait)
        s = seat.session
        return RehearsalSeat(
            status=seat.status,
            session_id=s.id,
            token=s.token,
            condition=s.condition,
            generation=s.generation,
            chain_id=s.chain_id,
            seed=s.seed,
        )

    return await services.write(work, locks=[ExperimentLock(experiment_id)])


@admin.post(
    "/experiments/{experiment_id}/rehearsal/stop",
    response_model=RehearsalStopped,
    responses=errors(401, 404, 422),
)
async def stop(
    experiment_id: str,
    services: ServicesDep,
    session_id: int | None = Query(None, description="Only this session (default: all)."),
) -> RehearsalStopped:
    """Abandon the rehearsal's active sessions: an interrupted rehearsal leaves no slot
    taken and no staged entry behind."""
    return await services.write(
        lambda db: RehearsalStopped(stopped=rehearsal.stop(db, experiment_id, session_id))
    )


@admin.delete(
    "/experiments/{experiment_id}/rehearsal",
    response_model=RehearsalCleaned,
    responses=errors(401, 404, 409, 422),
)
async def clean(experiment_id: str, services: ServicesDep) -> RehearsalCleaned:
    """Remove a draft's rehearsal whole (sessions, events, jobs, library entries); refused
    once the experiment has gone live."""
    return await services.write(
        lambda db: rehearsal.clean(db, experiment_id), locks=[ExperimentLock(experiment_id)]
    )
