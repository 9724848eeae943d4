"""The experimenter's repairs: failing a leased slot, reopening a completed one."""

from __future__ import annotations

from typing import Any

from sqlalchemy import select
from sqlalchemy.orm import Session

from natprog.db.models import Slot, StudySession
from natprog.study import events, library_store, sessions
from natprog.study.errors import Conflict, NotFound


def _slot(db: Session, slot_id: int) -> Slot:
    slot = db.get(Slot, slot_id)
    if slot is None:
        raise NotFound(f"no slot {slot_id}")
    return slot


def _view(slot: Slot) -> dict[str, Any]:
    return {
        "id": slot.id,
        "status": slot.status,
        "generation": slot.generation,
        "session_id": slot.session_id,
    }


def fail(db: Session, slot_id: int) -> dict[str, Any]:
    """End a lease now (a participant who will not come back): the slot opens again."""
    slot = _slot(db, slot_id)
    if slot.status != "leased" or slot.session_id is None:
        raise Conflict(f"slot {slot_id} is {slot.status}, only a leased slot can be failed")
    session = db.get(StudySession, slot.session_id)
    assert session is not None
    sessions.abandon(db, session, "failed by the experimenter")
    return _view(slot)


def reopen(db: Session, slot_id: int) -> dict[str, Any]:
    """Redo the last completed generation of a chain: its session's library additions are
    withdrawn (kept as events) and the slot opens again. Only the chain's latest completed
    generation can be reopened, and only while nothing after it is leased, so that no later
    session has built on what is withdrawn."""
    slot = _slot(db, slot_id)
    if slot.status != "completed":
        raise Conflict(f"slot {slot_id} is {slot.status}, only a completed slot can be reopened")
    later = db.scalars(
        select(Slot).where(
            Slot.chain_id == slot.chain_id, Slot.generation > slot.generation, Slot.status != "open"
        )
    ).first()
    if later is not None:
        raise Conflict(
            f"generation {later.generation} of this chain is {later.status}: reopen that first"
        )
    session = db.get(StudySession, slot.session_id) if slot.session_id else None
    if session is not None:
        library_store.withdraw(db, session)
        session.status = "abandoned"
        events.log(db, slot.experiment_id, "slot_reopened", {"slot_id": slot.id}, session)
    slot.status, slot.session_id, slot.completed_at, slot.leased_at = "open", None, None, None
    db.commit()
    return _view(slot)
