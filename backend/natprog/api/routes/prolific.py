"""Prolific in the console (publish, sync, approve, pay) and Prolific's webhook."""

from __future__ import annotations

from typing import Annotated, Literal

from fastapi import APIRouter, BackgroundTasks, Depends, Header, Request
from pydantic import BaseModel, ConfigDict, Field

from natprog.api.deps import DbDep, ServicesDep, require_admin
from natprog.api.responses.common import ADMIN_AUTH, errors
from natprog.api.responses.prolific import (
    Approved,
    Excluded,
    HookResult,
    PayReport,
    ProlificPricing,
    ProlificStatus,
    SyncResult,
)
from natprog.db.models import ProlificStudy
from natprog.db.unit_of_work import step
from natprog.prolific import payments, pricing, publish, review, sync, views, webhook
from natprog.prolific.service import check_submission, client_for, places_after_change

admin = APIRouter(
    prefix="/api/admin",
    tags=["prolific"],
    dependencies=[Depends(require_admin), *ADMIN_AUTH],
    # 429: wrong admin tokens are rate limited (natprog.api.ratelimit).
    responses=errors(401, 404, 409, 422, 429, 502),
)
hooks = APIRouter(tags=["prolific"])


class _Body(BaseModel):
    model_config = ConfigDict(extra="forbid")


class PublishBody(_Body):
    draft: bool = False


class PayBody(_Body):
    dry_run: bool = True


class ReconcileBody(_Body):
    bulk_id: str = Field(min_length=1, max_length=64)
    paid: bool = Field(description="What Prolific shows: the bulk's bonuses were paid, or not.")


class ExcludeBody(_Body):
    excluded: bool = True
    action: Literal["reject", "return"] = Field(
        default="return",
        description="What Prolific is asked to do: reject (with `reason`, at least 100 "
        "characters, and `category`) or ask the participant to return the study.",
    )
    reason: str = Field(default="", max_length=2000)
    category: str = Field(default="OTHER", max_length=32)


CONSOLE = "console (admin token)"


@admin.get("/prolific/pricing", response_model=ProlificPricing)
def prolific_pricing(services: ServicesDep) -> ProlificPricing:
    """Prolific's minimums in the server's currency: the New experiment form shows the hourly
    rate against them as the experimenter types, before there is an experiment to ask about."""
    currency = services.settings.prolific_currency
    return ProlificPricing(
        currency=currency,
        minimum_hourly=pricing.MIN_HOURLY[currency],
        minimum_screen_out=pricing.MIN_SCREEN_OUT[currency],
    )


@admin.get("/experiments/{experiment_id}/prolific", response_model=ProlificStatus)
async def prolific_status(experiment_id: str, services: ServicesDep) -> ProlificStatus:
    return await services.read(lambda db: views.status(db, services.settings, experiment_id))


@admin.post("/experiments/{experiment_id}/prolific/publish", response_model=ProlificStatus)
def prolific_publish(
    experiment_id: str, body: PublishBody, db: DbDep, services: ServicesDep
) -> ProlificStatus:
    with client_for(services.settings) as client:
        publish.publish(db, client, services.settings, experiment_id, body.draft, CONSOLE)
    return views.status(db, services.settings, experiment_id)


@admin.post("/experiments/{experiment_id}/prolific/sync", response_model=SyncResult)
def prolific_sync(experiment_id: str, db: DbDep, services: ServicesDep) -> SyncResult:
    with client_for(services.settings) as client:
        return views.sync_result(sync.sync(db, client, experiment_id))


@admin.post("/experiments/{experiment_id}/prolific/approve", response_model=Approved)
def prolific_approve(experiment_id: str, db: DbDep, services: ServicesDep) -> Approved:
    with client_for(services.settings) as client:
        return Approved(approved=sync.approve(db, client, experiment_id, CONSOLE))


@admin.post("/experiments/{experiment_id}/prolific/pay", response_model=PayReport)
def prolific_pay(experiment_id: str, body: PayBody, db: DbDep, services: ServicesDep) -> PayReport:
    currency = services.settings.prolific_currency
    with client_for(services.settings) as client:
        run = payments.preview if body.dry_run else payments.pay
        return views.pay_report(run(db, client, experiment_id, currency, CONSOLE))


@admin.post("/experiments/{experiment_id}/prolific/pay/reconcile", response_model=PayReport)
def prolific_reconcile(
    experiment_id: str, body: ReconcileBody, db: DbDep, services: ServicesDep
) -> PayReport:
    """Settle a bulk whose payment is uncertain, after checking on Prolific; answers with
    what a dry run of `pay` shows now (no Prolific request is made)."""
    with step(db, "settle the bulk"):
        payments.reconcile(db, experiment_id, body.bulk_id, body.paid, CONSOLE)
    currency = services.settings.prolific_currency
    return views.pay_report(payments.preview(db, None, experiment_id, currency, CONSOLE))


@admin.post("/experiments/{experiment_id}/sessions/{session_id}/exclude", response_model=Excluded)
def exclude_session(
    experiment_id: str, session_id: int, body: ExcludeBody, db: DbDep, services: ServicesDep
) -> Excluded:
    """Exclude a session: never approved nor bonused, and rejected with the reason or asked
    to return, on Prolific, as soon as Prolific shows it awaiting review (now, if it does)."""
    with step(db, "exclude the session"):
        review.exclude(
            db,
            experiment_id,
            session_id,
            body.excluded,
            body.action,
            body.reason,
            body.category,
            CONSOLE,
        )
        on_prolific = db.get(ProlificStudy, experiment_id) is not None
    if body.excluded and services.settings.prolific_enabled and on_prolific:
        with client_for(services.settings) as client:
            review.approve(db, client, experiment_id, CONSOLE, ask=False)
    return Excluded(session_id=session_id, excluded=body.excluded)


@hooks.post(publish.HOOK_PATH, response_model=HookResult, responses=errors(401, 422))
async def prolific_hook(
    request: Request,
    services: ServicesDep,
    tasks: BackgroundTasks,
    signature: Annotated[str | None, Header(alias="X-Prolific-Request-Signature")] = None,
    timestamp: Annotated[str | None, Header(alias="X-Prolific-Request-Timestamp")] = None,
    event_id: Annotated[str | None, Header(alias="X-Event-ID")] = None,
) -> HookResult:
    """Prolific's `submission.status.change` events: signature and timestamp checked (401
    outside NATPROG_PROLIFIC_WEBHOOK_WINDOW_SECONDS), each X-Event-ID applied once, only
    statuses that move a submission forward; a contradiction is checked with Prolific."""
    body = await request.body()
    window = services.settings.prolific_webhook_window_seconds
    got = await services.write(
        lambda db: webhook.receive(db, signature, timestamp, body, event_id, window)
    )
    if got.experiment_id and services.settings.prolific_enabled:
        # After the answer, with no transaction open (Prolific may be slow to answer).
        if got.check:
            tasks.add_task(
                check_submission,
                services.settings,
                services.sessions,
                got.experiment_id,
                got.check,
            )
        elif got.answer.applied:
            tasks.add_task(
                places_after_change, services.settings, services.sessions, got.experiment_id
            )
    return got.answer
