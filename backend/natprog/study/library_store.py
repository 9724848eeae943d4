"""A chain's library in the database, as the systems' own libraries.

The library a session sees is the chain's committed entries, oldest first, followed by the
session's own staged additions. The committed part cannot change while the session holds
the chain's only lease, so the position of an entry in that list — which DS programs use to
call each other — is the same when the session's additions are committed.

An entry's JSON never changes once written (only its status does), so the library a list of
row ids makes up is always the same: `shared` keeps the parsed library of each list of ids
this process has seen, and a request reads only the ids (and what the browser shows of each
row) to find it. A new entry, a session's additions committed or discarded, an entry
withdrawn: each changes the list, so the next request parses the new library.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, NamedTuple

from sqlalchemy import ColumnElement, bindparam, or_, select, update
from sqlalchemy.orm import Session

from natprog.db.base import columns
from natprog.db.models import LibraryEntry, StudySession, utcnow
from natprog.db.unit_of_work import memo
from natprog.states import Condition, LibraryStatus
from natprog.study.lru import Lru
from natprog.systems import DPLibrary, Library, library_from_json, unique_size


def _of_session(session: StudySession) -> ColumnElement[bool]:
    """The rows of the library `session` sees: its chain's committed ones and its own staged."""
    return (LibraryEntry.chain_id == session.chain_id) & or_(
        LibraryEntry.status == LibraryStatus.COMMITTED,
        (LibraryEntry.status == LibraryStatus.STAGED) & (LibraryEntry.session_id == session.id),
    )


ORDER = (LibraryEntry.status != LibraryStatus.COMMITTED, LibraryEntry.id)


def rows_for(db: Session, session: StudySession) -> list[LibraryEntry]:
    return list(db.scalars(select(LibraryEntry).where(_of_session(session)).order_by(*ORDER)))


def _parse(session: StudySession, entries: list[dict[str, Any]]) -> Library:
    key = "macros" if session.condition == Condition.DP else "entries"
    return library_from_json({"system": session.condition, key: entries}, session.condition)


def library_for(db: Session, session: StudySession) -> tuple[Library, list[LibraryEntry]]:
    """The session's library as a new object of its own, for a caller that may add to it."""
    rows = rows_for(db, session)
    return _parse(session, [r.entry for r in rows]), rows


@dataclass(frozen=True)
class Shared:
    """A parsed library shared by every request that sees the same rows: never change it.
    `entries` is each entry as the library browser shows it (`entry_json` without meta)."""

    library: Library
    entries: tuple[dict[str, Any], ...]
    unique_size: int


CACHE_SIZE = 128
_shared: Lru[tuple[Any, ...], Shared] = Lru(CACHE_SIZE)


def _key(session: StudySession, ids: list[int]) -> tuple[Any, ...]:
    # The experiment id (random) as well as the ids: a SQLite database emptied and filled
    # again (as tests do) numbers its rows from 1 again.
    return (session.experiment_id, session.chain_id, session.condition, tuple(ids))


# Built once: each view binds its chain and session (building the select cost ~0.1 ms).
_PLACED = (
    select(LibraryEntry.id, LibraryEntry.generation, LibraryEntry.session_id)
    .where(
        LibraryEntry.chain_id == bindparam("chain"),
        or_(
            LibraryEntry.status == LibraryStatus.COMMITTED,
            (LibraryEntry.status == LibraryStatus.STAGED)
            & (LibraryEntry.session_id == bindparam("session")),
        ),
    )
    .order_by(*ORDER)
)


class Placed(NamedTuple):
    """What the library browser shows of a row besides its entry."""

    id: int
    generation: int
    session_id: int


# What `shared` read, kept for the rest of its unit of work (`unit_of_work.memo`): a DP run and
# the view it answers with read the same library, one query apart. A write to the library
# in the unit (`stage`, `settle`, `withdraw`, an entry added to the session) forgets it.
_READ = "library_store.shared"


def shared(db: Session, session: StudySession) -> tuple[Shared, list[Placed]]:
    """The session's library for reading (a view, a DP run), and the rows it is made of as
    (id, generation, session_id): one query of three columns unless this process has not
    seen this list of rows yet, none if this unit of work has read them already."""
    read: dict[tuple[int, int], tuple[Shared, list[Placed]]] = memo(db, _READ)
    if any(isinstance(new, LibraryEntry) for new in db.new):
        read.clear()
    known = read.get((session.chain_id, session.id))
    if known is not None:
        return known[0], list(known[1])
    value, rows = _shared_rows(db, session)
    read[(session.chain_id, session.id)] = (value, list(rows))
    return value, rows


def _forget(db: Session) -> None:
    memo(db, _READ).clear()


def _shared_rows(db: Session, session: StudySession) -> tuple[Shared, list[Placed]]:
    params = {"chain": session.chain_id, "session": session.id}
    rows = [Placed(r.id, r.generation, r.session_id) for r in columns(db, _PLACED, params)]
    key = _key(session, [r.id for r in rows])
    hit = _shared.get(key)
    if hit is not None:
        return hit, rows
    full = rows_for(db, session)  # the rows may have changed since: key what was parsed
    library = _parse(session, [r.entry for r in full])
    entries = []
    for i in range(len(full)):
        item = entry_json(library, i)
        item.pop("meta", None)
        entries.append(item)
    value = Shared(library, tuple(entries), unique_size(library))
    _shared.put(_key(session, [r.id for r in full]), value)
    return value, [Placed(r.id, r.generation, r.session_id) for r in full]


def forget_shared() -> None:
    """Drop every parsed library (tests)."""
    _shared.clear()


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
    _forget(db)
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
            rehearsal=session.rehearsal,
        )
        for i in indices
    ]
    db.add_all(rows)
    return rows


def settle(db: Session, session: StudySession, status: str) -> None:
    """Commit (session completed) or discard (abandoned) the session's staged additions."""
    _forget(db)
    db.execute(
        update(LibraryEntry)
        .where(LibraryEntry.session_id == session.id, LibraryEntry.status == LibraryStatus.STAGED)
        .values(status=status)
    )


def withdraw(db: Session, session: StudySession) -> None:
    """Take a completed session's committed additions out of the chain's library."""
    _forget(db)
    db.execute(
        update(LibraryEntry)
        .where(
            LibraryEntry.session_id == session.id, LibraryEntry.status == LibraryStatus.COMMITTED
        )
        .values(status=LibraryStatus.DISCARDED)
    )
