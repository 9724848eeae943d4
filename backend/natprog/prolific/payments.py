"""Paying bonuses through Prolific's bulk bonus API: each session's bonus moves at most once.

Prolific's pay call is not idempotent: every request for the same bulk pays its participants
again (docs.prolific.com/api-reference/bonuses/pay-bonus-payments). So a payment goes
through these states, each committed before the next request to Prolific:

- ``intended``: the session's bonus is recorded (one row per session, a unique key);
- ``created``: Prolific set up a bulk for it (pays nothing; its fees and VAT are known);
- ``paying``: one run claimed the bulk to pay it (a conditional UPDATE: of two runs at once,
  exactly one moves the rows, so only one sends the pay request);
- ``paid``: Prolific accepted the pay request;
- ``uncertain``: the pay request was sent and no answer came back (timeout, dropped
  connection, 5xx). Prolific may have paid. Nothing touches the experiment's payments until
  the experimenter checks on Prolific and reconciles the bulk (``reconcile``).

A refusal (4xx) means nothing was paid, and the bulk goes back to ``created``. A ``paying``
bulk found by a later run is treated as uncertain: its run was killed while Prolific was
answering, or is still running. Excluded sessions are never bonused.

One file over 400 lines: every function moves payments between the states above or reads
them, and a bonus is paid once only because of the order of the steps around each call to
Prolific (`_run`, `_set_up`, `_pay_bulk`); split, a reader checking that order would follow
one flow across files.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from decimal import ROUND_HALF_UP, Decimal
from typing import Any, cast

from sqlalchemy import Update, delete, select, update
from sqlalchemy.engine import CursorResult
from sqlalchemy.exc import IntegrityError
from sqlalchemy.orm import Session

from natprog.db.models import (
    BonusPayment,
    Participant,
    ProlificSubmission,
    StudySession,
    utcnow,
)
from natprog.db.unit_of_work import step
from natprog.prolific.client import (
    BONUS_BATCH,
    BulkBonus,
    ProlificClient,
    ProlificError,
    ProlificUncertain,
)
from natprog.prolific.sync import study_of
from natprog.states import SessionStatus
from natprog.study import events
from natprog.study.errors import Conflict, NotFound
from natprog.study.experiments import lifecycle
from natprog.study.prolific_formats import bonus_csv

UNSETTLED = ("paying", "uncertain")
CENT = Decimal(1)


class PaymentUncertain(Conflict):
    """A bulk may or may not have been paid: the experimenter must check and reconcile."""


@dataclass
class Line:
    session_id: int
    prolific_pid: str
    amount_cents: int
    status: str  # due | intended | created | paying | uncertain | paid
    bulk_id: str | None = None


@dataclass
class PayReport:
    currency: str
    lines: list[Line] = field(default_factory=list)
    amount_cents: Decimal = Decimal(0)  # what this run pays (bonuses)
    fees_cents: Decimal | None = None  # Prolific's fees and VAT on it, known once set up
    total_cents: Decimal | None = None
    paid_before_cents: Decimal = Decimal(0)
    bulk_ids: list[str] = field(default_factory=list)
    paid: bool = False
    unsettled: list[str] = field(default_factory=list)  # what to check before paying again


def bonus_cents(bonus_per_goal: float, goals: int) -> int:
    """bonus_per_goal × goals in whole cents, computed in decimal (0.1 × 3 is 30, not 30.0…4)."""
    value = Decimal(str(bonus_per_goal)) * 100 * goals
    return int(value.quantize(CENT, rounding=ROUND_HALF_UP))


def _excluded_sessions(db: Session, experiment_id: str) -> set[int]:
    return set(
        db.scalars(
            select(StudySession.id)
            .join(Participant, Participant.id == StudySession.participant_id)
            .join(ProlificSubmission, ProlificSubmission.id == Participant.prolific_session_id)
            .where(
                StudySession.experiment_id == experiment_id,
                ProlificSubmission.excluded.is_(True),
            )
        )
    )


def due(db: Session, experiment_id: str) -> list[Line]:
    """The bonus each completed, non-pilot, non-excluded session has earned: bonus_per_goal ×
    goals built. An excluded session is rejected or asked to return, never bonused."""
    config = lifecycle.config_of(lifecycle.get(db, experiment_id))
    excluded = _excluded_sessions(db, experiment_id)
    rows = db.execute(
        select(StudySession, Participant.prolific_pid)
        .join(Participant, Participant.id == StudySession.participant_id)
        .where(
            StudySession.experiment_id == experiment_id,
            StudySession.status == SessionStatus.COMPLETED,
        )
        .order_by(StudySession.id)
    ).all()
    out = []
    for session, pid in rows:
        if getattr(session, "pilot", False) or session.id in excluded:
            continue
        cents = bonus_cents(config.bonus_per_goal, len(session.built or []))
        if cents > 0:
            out.append(Line(session.id, pid, cents, "due"))
    return out


def _csv(lines: list[Line]) -> str:
    return bonus_csv((line.prolific_pid, Decimal(line.amount_cents) / 100) for line in lines)


def _rows(db: Session, experiment_id: str) -> list[BonusPayment]:
    return list(
        db.scalars(
            select(BonusPayment)
            .where(BonusPayment.experiment_id == experiment_id)
            .order_by(BonusPayment.id)
            .execution_options(populate_existing=True)
        )
    )


def _line(p: BonusPayment) -> Line:
    return Line(p.session_id, p.prolific_pid, p.amount_cents, p.status, p.bulk_id)


def what_to_check(
    experiment_id: str, study_id: str, bulk_id: str, rows: list[BonusPayment], currency: str
) -> str:
    """The exact words an experimenter needs to settle a bulk whose payment is unknown."""
    amount = Decimal(sum(p.amount_cents for p in rows)) / 100
    who = ", ".join(f"{p.prolific_pid} ({Decimal(p.amount_cents) / 100:.2f})" for p in rows)
    return (
        f"bulk bonus {bulk_id} ({len(rows)} participants, {amount:.2f} {currency} in bonuses) "
        f"may or may not have been paid: the pay request was sent and Prolific's answer was "
        f"lost. Prolific pays bonuses asynchronously, so wait 10 minutes, then open study "
        f"{study_id} on app.prolific.com, Submissions, and look at the bonus column of: {who} "
        f"(or your workspace's balance history, for a bonus payment of that total). If they "
        f"show the bonus, run: natprog prolific pay {experiment_id} --reconcile {bulk_id} "
        f"--paid; if they do not: natprog prolific pay {experiment_id} --reconcile {bulk_id} "
        f"--not-paid. Paying again before this would pay them twice."
    )


def _unsettled_words(
    db: Session, experiment_id: str, study_id: str, rows: list[BonusPayment], currency: str
) -> list[str]:
    bulks: dict[str, list[BonusPayment]] = {}
    for p in rows:
        if p.status in UNSETTLED and p.bulk_id is not None:
            bulks.setdefault(p.bulk_id, []).append(p)
    return [what_to_check(experiment_id, study_id, b, r, currency) for b, r in bulks.items()]


def preview(
    db: Session,
    client: ProlificClient | None,
    experiment_id: str,
    currency: str,
    actor: str = "console",
) -> PayReport:
    """What `pay` would pay now. With a client, Prolific is asked to set up the bulk (which
    pays nothing) so the fees are exact; the bulk is kept and reused by `pay`."""
    return _run(db, client, experiment_id, currency, pay=False, actor=actor)


def pay(
    db: Session, client: ProlificClient, experiment_id: str, currency: str, actor: str = "console"
) -> PayReport:
    """Pay every bonus due, each bulk's pay request sent once. Refuses (PaymentUncertain)
    while any bulk of the experiment is uncertain, with the words of what to check."""
    return _run(db, client, experiment_id, currency, pay=True, actor=actor)


def _record_intents(db: Session, experiment_id: str, currency: str, lines: list[Line]) -> None:
    """Commit an 'intended' row per session newly due, each in a step of its own. A run racing
    this one may insert the same session first: the unique key refuses ours and theirs is
    kept."""
    now = utcnow()
    for line in lines:
        try:
            with step(db, "record the bonus due"):
                db.add(
                    BonusPayment(
                        experiment_id=experiment_id,
                        session_id=line.session_id,
                        prolific_pid=line.prolific_pid,
                        amount_cents=line.amount_cents,
                        currency=currency,
                        status="intended",
                        created_at=now,
                    )
                )
        except IntegrityError:
            pass


def _drop_excluded(db: Session, experiment_id: str, rows: list[BonusPayment]) -> None:
    """A session excluded after its bonus was recorded loses it; a bulk set up with it in is
    given up (an unpaid bulk costs nothing) and its other sessions are set up again. Both
    are conditional statements, so a bulk another run has claimed meanwhile is left alone.
    Runs in the caller's transaction."""
    excluded = _excluded_sessions(db, experiment_id)
    doomed = {p.bulk_id for p in rows if p.session_id in excluded and p.status == "created"}
    for bulk_id in doomed:
        _changed(
            db,
            update(BonusPayment)
            .where(BonusPayment.bulk_id == bulk_id, BonusPayment.status == "created")
            .values(status="intended", bulk_id=None, fees_cents=None),
        )
    if excluded:
        db.execute(
            delete(BonusPayment)
            .where(
                BonusPayment.experiment_id == experiment_id,
                BonusPayment.session_id.in_(excluded),
                BonusPayment.status == "intended",
            )
            .execution_options(synchronize_session=False)
        )


def _set_up(
    db: Session, client: ProlificClient, experiment_id: str, study_id: str, actor: str
) -> None:
    """One bulk per BONUS_BATCH intended payments. A bulk is taken only if every row it was
    set up for is still 'intended' in one conditional UPDATE; otherwise (another run took
    some) the step is rolled back and the bulk is left unpaid (it costs nothing)."""
    with step(db, "read the bonuses due"):
        fresh = [p for p in _rows(db, experiment_id) if p.status == "intended"]
    for start in range(0, len(fresh), BONUS_BATCH):
        chunk = fresh[start : start + BONUS_BATCH]
        bulk = client.create_bonuses(study_id, _csv([_line(p) for p in chunk]))
        try:
            with step(db, "take the bulk"):
                _take_bulk(db, experiment_id, chunk, bulk, actor)
        except _Taken:
            continue


class _Taken(Exception):
    """Another run took some of a bulk's rows first: this run's step is rolled back."""


def _take_bulk(
    db: Session, experiment_id: str, chunk: list[BonusPayment], bulk: BulkBonus, actor: str
) -> None:
    ids = [p.id for p in chunk]
    taken = _changed(
        db,
        update(BonusPayment)
        .where(BonusPayment.id.in_(ids), BonusPayment.status == "intended")
        .values(status="created", bulk_id=bulk.id, fees_cents=bulk.fees + bulk.vat),
    )
    if taken != len(ids):
        raise _Taken(bulk.id)
    events.log(
        db,
        experiment_id,
        "bonus_bulk_created",
        {
            "by": actor,
            "bulk_id": bulk.id,
            "sessions": [p.session_id for p in chunk],
            "answer": {
                "amount": str(bulk.amount),
                "fees": str(bulk.fees),
                "vat": str(bulk.vat),
                "total_amount": str(bulk.total_amount),
            },
        },
    )


def _changed(db: Session, statement: Update) -> int:
    """Run a conditional UPDATE and say how many rows it changed: the database decides, so
    of two runs racing for the same rows exactly one changes them."""
    result = db.execute(statement.execution_options(synchronize_session=False))
    return int(cast(CursorResult[Any], result).rowcount)


def _settle(
    db: Session, experiment_id: str, bulk_id: str, to: dict[str, Any], frm: str = "paying"
) -> int:
    return _changed(
        db,
        update(BonusPayment)
        .where(BonusPayment.bulk_id == bulk_id, BonusPayment.status == frm)
        .values(**to),
    )


def _pay_bulk(
    db: Session,
    client: ProlificClient,
    experiment_id: str,
    study_id: str,
    bulk_id: str,
    currency: str,
    actor: str,
) -> bool:
    """Claim the bulk, send its pay request once, record the answer. False: another run
    claimed it first (it pays, this one does not)."""
    # The claim is durable before the request leaves, and no transaction (on SQLite: the
    # write lock) is held while Prolific answers.
    with step(db, "claim the bulk"):
        claimed = _settle(db, experiment_id, bulk_id, {"status": "paying"}, frm="created")
        sessions = [p.session_id for p in _rows(db, experiment_id) if p.bulk_id == bulk_id]
    if claimed == 0:
        return False
    try:
        answer = client.pay_bonuses(bulk_id)
    except ProlificUncertain as err:
        with step(db, "record the payment uncertain"):
            _settle(db, experiment_id, bulk_id, {"status": "uncertain"})
            said = {"by": actor, "bulk_id": bulk_id, "sessions": sessions, "answer": err.message}
            events.log(db, experiment_id, "bonus_pay_uncertain", said)
            rows = [p for p in _rows(db, experiment_id) if p.bulk_id == bulk_id]
        words = what_to_check(experiment_id, study_id, bulk_id, rows, currency)
        raise PaymentUncertain(f"{err.message}. {words}", "payment_uncertain") from None
    except ProlificError as err:
        with step(db, "record the refusal"):
            _settle(db, experiment_id, bulk_id, {"status": "created"})  # refused: nothing paid
            said = {"by": actor, "bulk_id": bulk_id, "sessions": sessions, "answer": err.message}
            events.log(db, experiment_id, "bonus_pay_refused", said)
        raise
    with step(db, "record the payment"):
        _settle(db, experiment_id, bulk_id, {"status": "paid", "paid_at": utcnow()})
        said = {"by": actor, "bulk_id": bulk_id, "sessions": sessions, "answer": answer}
        events.log(db, experiment_id, "bonus_paid", said)
    return True


def _run(
    db: Session,
    client: ProlificClient | None,
    experiment_id: str,
    currency: str,
    pay: bool,
    actor: str,
) -> PayReport:
    """No transaction is open while Prolific answers (issue 8): each step commits what it
    intends, asks Prolific, then records the answer in a short transaction of its own."""
    report = PayReport(currency=currency)
    with step(db, "read the payments"):
        study_id = study_of(db, experiment_id).study_id
        rows = _rows(db, experiment_id)
        report.unsettled = _unsettled_words(db, experiment_id, study_id, rows, currency)
        recorded = {p.session_id for p in rows}
        fresh = [line for line in due(db, experiment_id) if line.session_id not in recorded]
    if pay and report.unsettled:
        raise PaymentUncertain(
            "nothing was paid: " + " ".join(report.unsettled), "payment_uncertain"
        )
    if client is None:  # a dry run without Prolific records nothing
        report.lines = [_line(p) for p in rows if p.status != "paid"] + fresh
    else:
        _record_intents(db, experiment_id, currency, fresh)
        with step(db, "drop the excluded"):
            _drop_excluded(db, experiment_id, _rows(db, experiment_id))
            to_set_up = any(p.status == "intended" for p in _rows(db, experiment_id))
        if to_set_up:
            _set_up(db, client, experiment_id, study_id, actor)
    with step(db, "read the bulks"):
        rows = _rows(db, experiment_id)
    if client is not None:
        report.lines = [_line(p) for p in rows if p.status != "paid"]
    report.paid_before_cents = Decimal(sum(p.amount_cents for p in rows if p.status == "paid"))
    report.lines.sort(key=lambda line: line.session_id)
    report.amount_cents = Decimal(sum(line.amount_cents for line in report.lines))
    fees: dict[str, Decimal] = {}
    for p in rows:
        if p.status != "paid" and p.bulk_id is not None:
            fees[p.bulk_id] = Decimal(p.fees_cents or 0)
    report.bulk_ids = sorted(fees)
    if client is None or not report.lines:
        return report
    report.fees_cents = sum(fees.values(), Decimal(0))
    report.total_cents = report.amount_cents + report.fees_cents
    if not pay:
        return report
    for bulk_id in report.bulk_ids:
        _pay_bulk(db, client, experiment_id, study_id, bulk_id, currency, actor)
    report.paid = True
    return report


def reconcile(
    db: Session, experiment_id: str, bulk_id: str, paid: bool, actor: str = "console"
) -> int:
    """Settle an uncertain (or stuck 'paying') bulk after checking on Prolific: paid, or
    back to 'created' so the next `pay` sends its pay request (it was never paid). Runs in
    the caller's transaction."""
    study_of(db, experiment_id)
    rows = [p for p in _rows(db, experiment_id) if p.bulk_id == bulk_id]
    if not rows:
        raise NotFound(f"no bulk bonus {bulk_id!r} in experiment {experiment_id!r}")
    if not any(p.status in UNSETTLED for p in rows):
        states = ", ".join(sorted({p.status for p in rows}))
        raise Conflict(f"bulk bonus {bulk_id} is {states}, not uncertain: nothing to reconcile")
    to: dict[str, Any] = {"status": "paid", "paid_at": utcnow()} if paid else {"status": "created"}
    moved = sum(_settle(db, experiment_id, bulk_id, to, frm=s) for s in UNSETTLED)
    events.log(
        db,
        experiment_id,
        "bonus_reconciled",
        {"by": actor, "bulk_id": bulk_id, "paid": paid, "sessions": [p.session_id for p in rows]},
    )
    return moved
