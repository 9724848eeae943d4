"""Prolific's webhook: `submission.status.change` events, signed, applied once each.

Prolific signs each request: X-Prolific-Request-Signature is base64(HMAC-SHA256(secret,
timestamp + body)) with X-Prolific-Request-Timestamp (docs.prolific.com, Webhooks →
Verifying). The secret is the workspace's, kept when publish subscribed.
"""

from __future__ import annotations

import base64
import hashlib
import hmac
import json
from typing import Any

from sqlalchemy import select
from sqlalchemy.orm import Session

from natprog.db.models import Participant, ProlificStudy, ProlificSubmission
from natprog.prolific import sync
from natprog.study.errors import Invalid, Unauthorized


def sign(secret: str, timestamp: str, body: bytes) -> str:
    digest = hmac.new(secret.encode(), timestamp.encode() + body, hashlib.sha256).digest()
    return base64.b64encode(digest).decode()


def verify(db: Session, signature: str | None, timestamp: str | None, body: bytes) -> None:
    if not signature or not timestamp:
        raise Unauthorized("missing X-Prolific-Request-Signature or X-Prolific-Request-Timestamp")
    secrets = {s for s in db.scalars(select(ProlificStudy.hook_secret)).all() if s}
    if not any(hmac.compare_digest(sign(s, timestamp, body), signature) for s in secrets):
        raise Unauthorized("the webhook signature does not match")


def _experiment_of(db: Session, submission_id: str) -> str | None:
    row = db.get(ProlificSubmission, submission_id)
    if row is not None:
        return row.experiment_id
    return db.scalars(
        select(Participant.experiment_id).where(Participant.prolific_session_id == submission_id)
    ).first()


def receive(
    db: Session, signature: str | None, timestamp: str | None, body: bytes
) -> tuple[dict[str, Any], str | None]:
    """Apply one delivery; returns the answer for Prolific and the experiment it touched."""
    verify(db, signature, timestamp, body)
    try:
        event = json.loads(body)
    except ValueError:
        raise Invalid("the webhook body is not JSON") from None
    if not isinstance(event, dict):
        raise Invalid("the webhook body is not a JSON object")
    if event.get("event_type") != "submission.status.change":
        return {"applied": False, "reason": f"event {event.get('event_type')!r} is not used"}, None
    submission_id, status = event.get("resource_id"), event.get("status")
    pid = event.get("participant_id") or ""
    if not isinstance(submission_id, str) or not isinstance(status, str):
        raise Invalid("resource_id and status must be strings")
    experiment_id = _experiment_of(db, submission_id)
    if experiment_id is None:
        # Not a participant of ours yet (still on the way): the next poll records it.
        return {"applied": False, "reason": "unknown submission"}, None
    result = sync.apply_status(db, experiment_id, submission_id, str(pid), status, "webhook")
    if not result.new:
        return {"applied": False, "reason": "already applied"}, experiment_id
    return {"applied": True, "freed_session": result.freed}, experiment_id
