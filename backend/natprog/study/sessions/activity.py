"""What the participant's page reports while it is open: UI events, workspace saves,
heartbeats (the lease), and that it is going away."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from datetime import timedelta
from typing import Any

from sqlalchemy.orm import Session

from natprog.db.models import StudySession, utcnow
from natprog.study import events
from natprog.study.errors import Conflict, Invalid
from natprog.study.sessions.access import Lease, config_for, keep_lease, lease_of, store_workspace
from natprog.study.sessions.ending import require_active

UI_EVENTS = frozenset(
    {
        "open_recipe_book",
        "close_recipe_book",
        "open_library",
        "close_library",
        "filter_library",
        "add_from_library",
        "open_tutorial",
        "tutorial_step",
        "tutorial_done",
        "workspace_change",
        "goal_suggestion_accepted",
        "goal_suggestion_rejected",
        "page_visible",
        "page_hidden",
        "window_resize",
        "practice_run",
        # Run or Teach pressed but refused in the browser before any request (no program,
        # an incomplete one): payload `mode`, `reasons` (and `name` for Teach).
        "run_refused",
        "teach_refused",
    }
)


@dataclass(frozen=True)
class UiEvent:
    """One UI event the page logged, `ago` before the request that carries it."""

    kind: str
    payload: dict[str, Any]
    ago: timedelta | None = None


def record_ui_events(db: Session, token: str | None, items: Sequence[UiEvent]) -> Lease:
    """Record the page's UI events, in order, and keep the lease (as any write does); the
    session's scalars. One event or a batch: all are recorded together, none if any kind is
    unknown. Events are recorded whatever phase the session is in, even once it has ended
    (the page's last `page_hidden`)."""
    for item in items:
        if item.kind not in UI_EVENTS:
            raise Invalid(f"unknown UI event {item.kind!r}")
    lease = keep_lease(db, token)
    events.log_rows(
        db,
        (
            events.row(lease.experiment_id, f"ui_{item.kind}", item.payload, lease, ago=item.ago)
            for item in items
        ),
    )
    return lease


def save_workspace(
    db: Session, token: str | None, workspace: dict[str, Any], base_rev: int
) -> Lease:
    """Store the Blockly workspace; a save based on an older revision (another tab) is
    refused. The session's scalars, with the new revision."""
    lease = store_workspace(db, token, workspace, base_rev)
    if lease is None:  # an unknown token, an ended session or another tab's save: which
        lease = lease_of(db, token)
        require_active(lease, db)
        raise Conflict(
            "the workspace was changed in another tab or window: reload to continue",
            "workspace_conflict",
        )
    require_active(lease, db)  # a refusal rolls the save back
    events.log(db, lease.experiment_id, "workspace_saved", {"rev": lease.workspace_rev}, lease)
    return lease


def heartbeat(db: Session, token: str | None) -> Lease:
    """Keep the lease; the route also tells the tab the workspace revision, so a tab learns
    another saved before its own save is refused."""
    lease = keep_lease(db, token)
    require_active(lease, db)  # a refusal rolls the lease back
    return lease


# A page that said it was going away (its tab closed: `page_gone`) holds its slot this long
# without a heartbeat, not the whole lease: 4.5 heartbeats of a visible page, and more than a
# hidden tab's throttled timers (once a minute) leave between two.
GONE_LEASE_SECONDS = 90.0


def page_gone(db: Session, session: StudySession) -> None:
    """The participant's page is going away (closed, or navigated elsewhere): the lease is
    cut to GONE_LEASE_SECONDS from now, by dating the last contact back. Any request that
    keeps the lease afterwards (a heartbeat: the page was still there, or came back) restores
    the whole lease; none frees the slot at the next sweep after it."""
    require_active(session)
    config = config_for(db, session)
    session.last_seen_at = utcnow() - timedelta(
        seconds=max(0.0, config.lease_seconds - GONE_LEASE_SECONDS)
    )
    events.log(db, session.experiment_id, "page_gone", {}, session)
