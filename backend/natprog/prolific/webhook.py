"""Prolific's webhook: `submission.status.change` events, signed, fresh, applied once each.

What Prolific's webhook guide says, and what is done with it (docs.prolific.com,
api-reference/webhooks):
- Verifying: X-Prolific-Request-Signature is base64(HMAC-SHA256(secret, timestamp + body))
  with X-Prolific-Request-Timestamp, a UNIX time of when the request was sent. A signature
  that does not match, or a timestamp that is not a number or is further than
  NATPROG_PROLIFIC_WEBHOOK_WINDOW_SECONDS (5 minutes) from our clock, is refused with 401: a
  recorded delivery replayed later cannot free a live participant's slot.
- Idempotency and the X-Event-ID header: events are delivered at least once, the same id on
  every retry. Each id handled is stored (prolific_webhook_events), in the transaction that
  applies it, so a redelivery is acknowledged and not applied again, even after a restart.
- Handling event order: the order is not guaranteed. A status that does not move the
  submission forward is not applied (natprog.prolific.sync.order); one that contradicts what
  is stored makes the server ask Prolific for the submission and apply its answer.
"""

from __future__ import annotations

import base64
import hashlib
import hmac
import json
import math
import time
from dataclasses import dataclass

from sqlalchemy import select
from sqlalchemy.exc import IntegrityError
from sqlalchemy.orm import Session

from natprog.db.models import (
    Participant,
    ProlificStudy,
    ProlificSubmission,
    ProlificWebhookEvent,
    utcnow,
)
from natprog.db.unit_of_work import savepoint
from natprog.prolific import sync
from natprog.study.errors import Invalid, Unauthorized
from natprog.study.view_model import ResponseModel


def sign(secret: str, timestamp: str, body: bytes) -> str:
    digest = hmac.new(secret.encode(), timestamp.encode() + body, hashlib.sha256).digest()
    return base64.b64encode(digest).decode()


def fresh(timestamp: str, window: float, now: float | None = None) -> None:
    """Refuse a timestamp that is not a UNIX time, or is outside the window around now."""
    try:
        sent = float(timestamp)
    except ValueError:
        raise Unauthorized(
            f"X-Prolific-Request-Timestamp {timestamp[:40]!r} is not a UNIX time"
        ) from None
    if not math.isfinite(sent):
        raise Unauthorized("X-Prolific-Request-Timestamp is not a UNIX time")
    skew = (time.time() if now is None else now) - sent
    if abs(skew) > window:
        raise Unauthorized(
            f"the webhook was sent {abs(skew):.0f} s {'ago' if skew > 0 else 'in the future'}: "
            f"deliveries older or newer than {window:.0f} s are refused (a replay)"
        )


def verify(
    db: Session, signature: str | None, timestamp: str | None, body: bytes, window: float
) -> None:
    if not signature or not timestamp:
        raise Unauthorized("missing X-Prolific-Request-Signature or X-Prolific-Request-Timestamp")
    secrets = {s for s in db.scalars(select(ProlificStudy.hook_secret)).all() if s}
    if not any(hmac.compare_digest(sign(s, timestamp, body), signature) for s in secrets):
        raise Unauthorized("the webhook signature does not match")
    fresh(timestamp, window)


def _experiment_of(db: Session, submission_id: str) -> str | None:
    row = db.get(ProlificSubmission, submission_id)
    if row is not None:
        return row.experiment_id
    return db.scalars(
        select(Participant.experiment_id).where(Participant.prolific_session_id == submission_id)
    ).first()


# What Prolific is answered: the API's response model (api/responses/prolific.py re-exports
# it). No docstring: it would become the schema's description.
class HookResult(ResponseModel):
    applied: bool
    reason: str | None = None
    freed_session: int | None = None


@dataclass(frozen=True)
class Received:
    """The answer for Prolific; the experiment the delivery touched; and, when it
    contradicted what is stored, the submission to ask Prolific about (after the answer, with
    no transaction open)."""

    answer: HookResult
    experiment_id: str | None = None
    check: str | None = None


REASONS = {
    "same": "already applied",
    "stale": "out of order: the stored status is final",
    "check": "contradicts the stored status: Prolific is asked for the submission",
}


def _seen(db: Session, event_id: str) -> bool:
    return db.get(ProlificWebhookEvent, event_id) is not None


def receive(
    db: Session,
    signature: str | None,
    timestamp: str | None,
    body: bytes,
    event_id: str | None = None,
    window: float = 300.0,
) -> Received:
    """Apply one delivery, in the caller's transaction (`Services.write`)."""
    verify(db, signature, timestamp, body, window)
    try:
        event = json.loads(body)
    except ValueError:
        raise Invalid("the webhook body is not JSON") from None
    if not isinstance(event, dict):
        raise Invalid("the webhook body is not a JSON object")
    if event.get("event_type") != "submission.status.change":
        return Received(
            HookResult(applied=False, reason=f"event {event.get('event_type')!r} is not used")
        )
    submission_id, status = event.get("resource_id"), event.get("status")
    pid = event.get("participant_id") or ""
    if not isinstance(submission_id, str) or not isinstance(status, str):
        raise Invalid("resource_id and status must be strings")
    if event_id is not None and len(event_id) > 128:
        raise Invalid("X-Event-ID is longer than 128 characters")
    if event_id and _seen(db, event_id):
        return Received(HookResult(applied=False, reason=f"event {event_id} was already handled"))
    experiment_id = _experiment_of(db, submission_id)
    if experiment_id is None:
        # Not a participant of ours yet (still on the way): the next poll records it. The
        # event id is not kept, so a redelivery after the participant arrives is applied.
        return Received(HookResult(applied=False, reason="unknown submission"))
    try:
        with savepoint(db):  # undone alone if the same event id is being applied
            if event_id:
                db.add(
                    ProlificWebhookEvent(
                        id=event_id,
                        submission_id=submission_id,
                        status=status[:24],
                        outcome="applied",
                        received_at=utcnow(),
                    )
                )
            result = sync.apply_status(
                db, experiment_id, submission_id, str(pid), status, "webhook", ordered=True
            )
    except IntegrityError:  # the same event id, delivered twice at once: the other applies it
        return Received(HookResult(applied=False, reason=f"event {event_id} was already handled"))
    if event_id and result.outcome != "applied":
        _record_outcome(db, event_id, result.outcome)
    if not result.new:
        check = submission_id if result.outcome == "check" else None
        answer = HookResult(applied=False, reason=REASONS[result.outcome])
        return Received(answer, experiment_id, check)
    return Received(HookResult(applied=True, freed_session=result.freed), experiment_id)


def _record_outcome(db: Session, event_id: str, outcome: str) -> None:
    row = db.get(ProlificWebhookEvent, event_id)
    if row is not None:
        row.outcome = outcome
