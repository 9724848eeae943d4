"""What the console and the CLI show of an experiment on Prolific, as the response models the
API answers with (built here, so that mypy checks each field where the value is made;
`natprog.api.responses.prolific` re-exports them)."""

from __future__ import annotations

from collections import Counter
from decimal import ROUND_HALF_UP, Decimal
from typing import overload

from pydantic import Field
from sqlalchemy import select
from sqlalchemy.orm import Session

from natprog.db.models import ProlificStudy, ProlificSubmission
from natprog.prolific import payments, pricing
from natprog.prolific.places import open_slots
from natprog.prolific.sync import SyncReport
from natprog.settings import Settings
from natprog.study.experiments import lifecycle
from natprog.study.view_model import ResponseModel


class ProlificStatus(ResponseModel):
    enabled: bool = Field(description="Whether NATPROG_PROLIFIC_TOKEN is set.")
    currency: str = Field(description="GBP or USD: what rewards and bonuses are paid in.")
    study_id: str | None = Field(description="The Prolific study, once published (or drafted).")
    status: str | None = Field(description="Prolific's study status: UNPUBLISHED, ACTIVE, …")
    places: int | None = Field(description="total_available_places as last set on Prolific.")
    open_slots: int = Field(description="Chains whose next generation can be taken now.")
    webhook: bool = Field(description="Whether Prolific reports submissions by webhook.")
    synced_at: str | None = Field(description="The last poll (ISO 8601).")
    submissions: dict[str, int] = Field(description="Submissions seen, by Prolific status.")
    excluded: int = Field(description="Sessions held back from approval.")
    reward: Decimal = Field(description="The study's reward, in the currency.")
    estimated_minutes: int = Field(description="The estimated completion time.")
    hourly: Decimal = Field(description="The reward per hour on the estimated time.")
    minimum_hourly: Decimal = Field(description="Prolific's minimum reward per hour.")
    median_minutes: Decimal | None = Field(
        description="The median real duration of completed sessions (none before one)."
    )
    real_hourly: Decimal | None = Field(
        description="The reward per hour on the median real duration, as Prolific judges it."
    )
    under_minimum: bool = Field(
        description="The real hourly rate is under Prolific's minimum: Prolific will ask for "
        "adjustment payments."
    )


class SyncResult(ResponseModel):
    changed: int = Field(description="Submissions whose status changed.")
    freed_sessions: list[int] = Field(description="Sessions whose slot was freed.")
    approved: int = Field(
        description="Approvals asked of Prolific now (it approves asynchronously: a later "
        "sync confirms them)."
    )
    places: int | None = Field(description="total_available_places now.")


class PayLine(ResponseModel):
    session_id: int
    prolific_pid: str
    amount: Decimal = Field(description='In the currency, a decimal string ("0.40").')
    status: str = Field(description="due, intended, created, paying, uncertain or paid.")
    bulk_id: str | None = Field(description="Prolific's bulk bonus it is in, once set up.")


class PayReport(ResponseModel):
    currency: str
    lines: list[PayLine]
    amount: Decimal = Field(description="Bonuses this run pays (a decimal string).")
    fees: Decimal | None = Field(description="Prolific's fees and VAT on them, once set up.")
    total: Decimal | None = Field(description="amount + fees.")
    paid_before: Decimal = Field(description="Bonuses paid by earlier runs.")
    bulk_ids: list[str]
    paid: bool
    unsettled: list[str] = Field(
        description="Bulks whose payment is unknown, each with what to check on Prolific and "
        "how to reconcile it; nothing is paid while there is one."
    )


def status(db: Session, settings: Settings, experiment_id: str) -> ProlificStatus:
    """The study on Prolific, and the hourly rate it pays on its estimate and, once sessions
    finished, on their median real duration, against Prolific's minimum for the currency."""
    config = lifecycle.config_of(lifecycle.get(db, experiment_id))
    study = db.get(ProlificStudy, experiment_id)
    subs = db.scalars(
        select(ProlificSubmission).where(ProlificSubmission.experiment_id == experiment_id)
    ).all()
    each = pricing.reward(config)
    median = pricing.median_minutes(db, experiment_id)
    real = None if not median else pricing.hourly(each, median)
    least = pricing.MIN_HOURLY[settings.prolific_currency]
    return ProlificStatus(
        enabled=settings.prolific_enabled,
        currency=settings.prolific_currency,
        study_id=None if study is None else study.study_id,
        status=None if study is None else study.status,
        places=None if study is None else study.places,
        open_slots=open_slots(db, experiment_id),
        webhook=study is not None and study.subscription_id is not None,
        synced_at=None if study is None or study.synced_at is None else study.synced_at.isoformat(),
        submissions=dict(Counter(s.status for s in subs if s.status != "UNKNOWN")),
        excluded=sum(1 for s in subs if s.excluded),
        reward=each,
        estimated_minutes=config.prolific_estimated_minutes,
        hourly=pricing.hourly(each, config.prolific_estimated_minutes),
        minimum_hourly=least,
        median_minutes=median,
        real_hourly=real,
        under_minimum=real is not None and real < least,
    )


def sync_result(report: SyncReport) -> SyncResult:
    return SyncResult(
        changed=report.changed,
        freed_sessions=report.freed,
        approved=report.approved,
        places=report.places,
    )


PENNY = Decimal("0.01")


@overload
def money(cents: Decimal | int) -> Decimal: ...
@overload
def money(cents: None) -> None: ...
def money(cents: Decimal | int | None) -> Decimal | None:
    """Cents (maybe fractional: Prolific's fees are a third of the amount) as an amount in the
    currency, to the penny; Decimal throughout, never a float."""
    if cents is None:
        return None
    return (Decimal(cents) / 100).quantize(PENNY, rounding=ROUND_HALF_UP)


def pay_report(report: payments.PayReport) -> PayReport:
    return PayReport(
        currency=report.currency,
        lines=[
            PayLine(
                session_id=line.session_id,
                prolific_pid=line.prolific_pid,
                amount=money(line.amount_cents),
                status=line.status,
                bulk_id=line.bulk_id,
            )
            for line in report.lines
        ],
        amount=money(report.amount_cents),
        fees=money(report.fees_cents),
        total=money(report.total_cents),
        paid_before=money(report.paid_before_cents),
        bulk_ids=report.bulk_ids,
        paid=report.paid,
        unsettled=report.unsettled,
    )
