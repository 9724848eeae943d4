"""A search job's state pushed to the page as server-sent events, the moment this process
knows it changed (`api/job_events.py`), instead of the page polling for it.

The page polled a job every 250 ms while it ran and every 0.5–2 s while it waited in the
queue, so a search that took 50 ms showed its result ~0.75 s after Run and a cancel 0.3–0.5 s
after the click (issue 20). Polling stays the page's fallback: where a stream cannot be
opened (a proxy that buffers, an old browser) the page polls as before.

Each event is the job's view (the JobView of `GET /api/session/jobs/{id}`) as `data`, with
`event: job`; the stream ends after the final one, or after STREAM_SECONDS (the page opens
another). Changes made in this process wake the stream at once: a cancel, the runner's start
and outcome with the local pool. What another process does (an RQ worker's outcome) is seen
at the stream's next look, on the schedule a poll would have kept (`poll_after_ms`).
"""

from __future__ import annotations

import time
from collections.abc import AsyncIterator, Awaitable

from fastapi import APIRouter
from fastapi.responses import StreamingResponse

from natprog.api.deps import CallerDep
from natprog.api.responses.common import PARTICIPANT_AUTH, errors
from natprog.api.responses.participant import JobView
from natprog.states import FINAL_JOB, JobStatus
from natprog.study.searches import search_jobs

router = APIRouter(tags=["participant"])
# A stream ends after this long (the page then opens another): no connection lives for ever,
# and a server that is stopping is never held up by more than this.
STREAM_SECONDS = 60.0
# With the local pool every change but the queue's order wakes a stream, so a running job's
# stream looks for itself only this often (its elapsed time ticks in the page meanwhile).
LOCAL_LOOK_SECONDS = 2.0
# Past this between events a proxy may drop an idle connection: a comment keeps it alive.
KEEPALIVE = b": keep-alive\n\n"


def sse(view: JobView) -> bytes:
    """One server-sent event carrying a job's view, serialised as the poll's answer is."""
    return b"event: job\ndata: " + view.model_dump_json().encode() + b"\n\n"


@router.get(
    "/api/session/jobs/{job_id}/events",
    response_class=StreamingResponse,
    responses={
        200: {
            "description": "Server-sent events: each `job` event's data is the job's JobView; "
            "the stream ends after the final state.",
            "content": {"text/event-stream": {"schema": {"type": "string"}}},
        },
        **errors(401, 404, 422),
    },
    openapi_extra=PARTICIPANT_AUTH,
)
async def job_events(job_id: str, caller: CallerDep) -> StreamingResponse:
    def read() -> Awaitable[JobView]:
        return caller.read_light(lambda db, session: search_jobs.get(db, session, job_id))

    watch = caller.services.job_events.watch(job_id)
    watch.__enter__()  # before the first read: a change committed after it wakes the stream
    try:
        first = await read()  # a 401 or 404 is an ordinary error answer, before any event
    except BaseException:
        watch.__exit__()
        raise
    local = not caller.services.settings.queue_url

    async def stream() -> AsyncIterator[bytes]:
        view = first
        ends = time.monotonic() + STREAM_SECONDS
        try:
            while True:
                yield sse(view)
                if view.status in FINAL_JOB or time.monotonic() >= ends:
                    return
                advice = (view.poll_after_ms or 250) / 1000
                look = LOCAL_LOOK_SECONDS if local and view.status != JobStatus.QUEUED else advice
                if not await watch.changed(min(look, max(0.0, ends - time.monotonic()))):
                    yield KEEPALIVE  # also finds a page that has gone (the write fails)
                view = await read()
        finally:
            watch.__exit__()

    return StreamingResponse(
        stream(),
        media_type="text/event-stream",
        # No cache, and no buffering by a proxy (nginx's header; Caddy: flush_interval -1).
        headers={"Cache-Control": "no-cache", "X-Accel-Buffering": "no"},
    )
