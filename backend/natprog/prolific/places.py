"""How many places Prolific should offer: never more than the chains can take right now."""

from __future__ import annotations

from sqlalchemy import select
from sqlalchemy.orm import Session

from natprog.db.models import Participant, Slot, StudySession
from natprog.study.states import SlotStatus

# Submissions that hold a place on Prolific (RETURNED, TIMED-OUT and REJECTED give it back).
HOLDING = frozenset(
    {"RESERVED", "ACTIVE", "AWAITING REVIEW", "APPROVED", "SCREENED OUT", "PARTIALLY APPROVED"}
)
ON_THE_WAY = frozenset({"RESERVED", "ACTIVE"})


def open_slots(db: Session, experiment_id: str) -> int:
    """Chains whose next generation can be leased now: only a chain's lowest uncompleted
    generation is leasable, so a chain counts at most once (its later generations wait)."""
    rows = db.execute(
        select(Slot.chain_id, Slot.status)
        .where(Slot.experiment_id == experiment_id, Slot.status != SlotStatus.COMPLETED)
        .order_by(Slot.chain_id, Slot.generation)
    ).all()
    lowest: dict[int, str] = {}
    for chain_id, status in rows:
        lowest.setdefault(chain_id, status)
    return sum(1 for status in lowest.values() if status == SlotStatus.OPEN)


def target_places(db: Session, experiment_id: str, statuses: dict[str, str]) -> int:
    """total_available_places such that the places left on Prolific equal the open slots.

    `statuses` maps each submission id to its Prolific status. Places left = total − holding
    submissions; a participant Prolific has let in who has not reached us yet (RESERVED or
    ACTIVE with no session here) will take one of the open slots, so it is subtracted."""
    holding = [sid for sid, status in statuses.items() if status in HOLDING]
    arrived = set(
        db.scalars(
            select(Participant.prolific_session_id)
            .join(StudySession, StudySession.participant_id == Participant.id)
            .where(Participant.experiment_id == experiment_id)
        ).all()
    )
    on_the_way = sum(1 for sid in holding if statuses[sid] in ON_THE_WAY and sid not in arrived)
    return len(holding) + max(0, open_slots(db, experiment_id) - on_the_way)
