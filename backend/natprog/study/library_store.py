"""A chain's library in the database, as the systems' own libraries.

The library a session sees is the chain's committed entries, oldest first, followed by the
session's own staged additions. The committed part cannot change while the session holds
the chain's only lease, so the position of an entry in that list — which DS programs use to
call each other — is the same when the session's additions are committed.
"""

from __future__ import annotations

from typing import Any

from sqlalchemy import or_, select, update
from sqlalchemy.orm import Session

from natprog.db.models import LibraryEntry, StudySession, utcnow
from natprog.study.states import Condition, LibraryStatus
from natprog.systems import DPLibrary, Library, library_from_json


def rows_for(db: Session, session: StudySession) -> list[LibraryEntry]:
    return list(
        db.scalars(
            select(LibraryEntry)
            .where(
                LibraryEntry.chain_id == session.chain_id,
                or_(
                    LibraryEntry.status == LibraryStatus.COMMITTED,
                    (LibraryEntry.status == LibraryStatus.STAGED)
                    & (LibraryEntry.session_id == session.id),
                ),
            )
            .order_by(LibraryEntry.status != LibraryStatus.COMMITTED, LibraryEntry.id)
        )
    )


def library_for(db: Session, session: StudySession) -> tuple[Library, list[LibraryEntry]]:
    rows = rows_for(db, session)
    key = "macros" if session.condition == Condition.DP else "entries"
    data = {"system": session.condition, key: [r.entry for r in rows]}
    return library_from_json(data, session.condition), rows


def entry_json(library: Library, index: int) -> dict[str, Any]:
    """The stored form of entry `index`: the library's JSON for it, without its position."""
    if isinstance(library, DPLibrary):
        m = library.entries[index]
        return {"name": m.name, "steps": list(m.steps), "meta": m.meta}
    data = library.entries[index].to_json(index)
    data.pop("id", None)
    return data


def stage(
    db: Session, session: StudySession, library: Library, indices: list[int]
) -> list[LibraryEntry]:
    now = utcnow()
    rows = [
        LibraryEntry(
            chain_id=session.chain_id,
            session_id=session.id,
            generation=session.generation,
            system=session.condition,
            status=LibraryStatus.STAGED,
            entry=entry_json(library, i),
            created_at=now,
        )
        for i in indices
    ]
    db.add_all(rows)
    return rows


def settle(db: Session, session: StudySession, status: str) -> None:
    """Commit (session completed) or discard (abandoned) the session's staged additions."""
    db.execute(
        update(LibraryEntry)
        .where(LibraryEntry.session_id == session.id, LibraryEntry.status == LibraryStatus.STAGED)
        .values(status=status)
    )


def withdraw(db: Session, session: StudySession) -> None:
    """Take a completed session's committed additions out of the chain's library."""
    db.execute(
        update(LibraryEntry)
        .where(
            LibraryEntry.session_id == session.id, LibraryEntry.status == LibraryStatus.COMMITTED
        )
        .values(status=LibraryStatus.DISCARDED)
    )
