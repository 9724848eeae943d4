"""UI events in batches: the page sends what it logged every few seconds and when it is hidden,
in one request and one transaction, instead of one request per event (issue 20: heartbeats,
UI events and workspace saves were a third of all requests under load).

What is recorded is what `POST /api/session/events` records, event for event, in the order
sent: the same kinds, the same payloads, each `ui_<kind>` event of the export. Each event says
how long before the send it happened (`ms_ago`), so its server time is when it happened, not
when the batch left. The batch is committed before it is acknowledged, and a batch with one
bad event records none (the page drops it: a UI event is never worth bothering the
participant). A batch also keeps the session's lease, as a heartbeat does.

`POST /api/session/gone` is the page's last word as it unloads (a tab closed): the slot is
then held GONE_LEASE_SECONDS without a heartbeat, not until the task's end and the grace.
"""

from __future__ import annotations

import json
from datetime import timedelta
from typing import Any

from fastapi import APIRouter
from pydantic import Field

from natprog.api.deps import CallerDep
from natprog.api.responses.common import PARTICIPANT_AUTH, Ok, errors
from natprog.api.responses.participant import Heartbeat
from natprog.api.routes.participant import MAX_EVENT_BYTES, heartbeat_of
from natprog.api.schemas import Body
from natprog.study.errors import Invalid
from natprog.study.sessions import activity

router = APIRouter(tags=["participant"])
MAX_BATCH = 100
# An event older than this when its batch is sent is dated this long ago (the page flushes
# every few seconds; a batch held longer was held by a network outage).
MAX_AGE_MS = 600_000


class UiEventItem(Body):
    kind: str = Field(min_length=1, max_length=40)
    payload: dict[str, Any] = Field(default_factory=dict)
    ms_ago: int = Field(
        default=0, ge=0, description="How long before the batch was sent the event happened."
    )


class UiEventBatchBody(Body):
    events: list[UiEventItem] = Field(min_length=1, max_length=MAX_BATCH)


@router.post(
    "/api/session/events/batch",
    response_model=Heartbeat,
    responses=errors(401, 409, 422, 429),
    openapi_extra=PARTICIPANT_AUTH,
)
async def ui_event_batch(body: UiEventBatchBody, caller: CallerDep) -> Heartbeat:
    sizes = [len(json.dumps(item.payload)) for item in body.events]
    if max(sizes) > MAX_EVENT_BYTES:
        raise Invalid(f"event payload over {MAX_EVENT_BYTES} bytes")
    for size in sizes:
        caller.limits.take_event(caller.token or "", size)

    batch = [
        activity.UiEvent(
            item.kind, item.payload, timedelta(milliseconds=min(item.ms_ago, MAX_AGE_MS))
        )
        for item in body.events
    ]
    # What a heartbeat answers, so that the page need not send one besides.
    return await caller.keep(
        lambda db, token: heartbeat_of(activity.record_ui_events(db, token, batch))
    )


@router.post(
    "/api/session/gone",
    response_model=Ok,
    responses=errors(401, 409, 422),
    openapi_extra=PARTICIPANT_AUTH,
)
async def page_gone(caller: CallerDep) -> Ok:
    """The page is unloading: hold the slot only a short lease more (activity.page_gone)."""
    await caller.write(activity.page_gone)
    return Ok(ok=True)
