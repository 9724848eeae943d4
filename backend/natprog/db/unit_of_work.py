"""The one place transactions begin and end: commits, row locks, the SQLite gate and the
per-name queues of writes, and what must happen only once a change is durable.

Domain functions take a `Session` and never commit. Whoever runs them opens a unit of work
(`UnitOfWork`, `run`), which takes the row locks it is given in one fixed order, commits when
the work returns, rolls back when it raises, and then runs the work's `after_commit` hooks (a
job handed to the runner, a Prolific call): never before the change is durable, never for a
change that was rolled back. A flow that must call a remote service between transactions
(pay Prolific only after the claim is committed) is a sequence of named `step`s.
"""

from __future__ import annotations

import asyncio
import logging
from collections.abc import AsyncIterator, Callable, Iterator, Sequence
from contextlib import asynccontextmanager, contextmanager
from dataclasses import dataclass
from typing import Any, ClassVar, TypeVar

from sqlalchemy.orm import Session, SessionTransaction, sessionmaker

T = TypeVar("T")
log = logging.getLogger(__name__)
_KEY = "unit_of_work"


@dataclass(frozen=True)
class LockKey:
    """A row lock, named by type and id. Subclasses live next to the rows they protect and
    say how the lock is taken (`take`) and where it comes in the lock order (`rank`: lower
    first), so two writers that need the same rows always take them in the same order."""

    rank: ClassVar[int] = 0
    id: str | int

    def name(self) -> str:
        """The name writes wanting this lock queue under in the event loop (`WriteQueue`)."""
        return f"{type(self).__name__}:{self.id}"

    def take(self, db: Session) -> Any:
        """Lock the row in `db`'s transaction and return it (or raise the domain's NotFound)."""
        raise NotImplementedError


def ordered(locks: Sequence[LockKey]) -> list[LockKey]:
    """The locks in the order they are taken: by rank, then name; each once."""
    return sorted(set(locks), key=lambda k: (k.rank, k.name()))


class _Unit:
    """What a session's open unit of work holds: its hooks and the rows its locks returned."""

    def __init__(self, name: str) -> None:
        self.name = name
        self.hooks: list[Callable[[], None]] = []
        self.rows: dict[LockKey, Any] = {}
        self.keep: str | None = None  # why an error after `keep` still commits
        self.memo: dict[str, Any] = {}  # what the unit's work read once for its rest (`memo`)


def _current(db: Session) -> _Unit | None:
    unit = db.info.get(_KEY)
    return unit if isinstance(unit, _Unit) else None


@contextmanager
def _unit(db: Session, name: str, locks: Sequence[LockKey]) -> Iterator[_Unit]:
    outer = _current(db)
    if outer is not None:
        raise RuntimeError(f"{name!r} cannot start inside the unit of work {outer.name!r}")
    unit = _Unit(name)
    db.info[_KEY] = unit
    try:
        for key in ordered(locks):
            unit.rows[key] = key.take(db)
        yield unit
        db.commit()
    except BaseException:
        if unit.keep is None:
            db.rollback()
            raise
        db.commit()  # the refusal is part of the record: what was written stands
        db.info.pop(_KEY, None)
        _run_hooks(unit)
        raise
    finally:
        db.info.pop(_KEY, None)
    _run_hooks(unit)


def _run_hooks(unit: _Unit) -> None:
    hooks, unit.hooks = unit.hooks, []
    for hook in hooks:  # a hook that raises stops the rest: its error is the caller's answer
        hook()


class UnitOfWork:
    """One transaction on a session of its own: `with UnitOfWork(factory, [ExperimentLock(e)])
    as db: ...`. The locks are taken on entry; `rows[key]` is what each one returned."""

    def __init__(
        self, factory: sessionmaker[Session], locks: Sequence[LockKey] = (), name: str = "write"
    ) -> None:
        self.factory = factory
        self.locks = locks
        self.name = name
        self.rows: dict[LockKey, Any] = {}
        self._stack: list[Any] = []

    def __enter__(self) -> Session:
        db = self.factory()
        try:
            unit_cm = _unit(db, self.name, self.locks)
            unit = unit_cm.__enter__()
        except BaseException:
            db.close()
            raise
        self.rows = unit.rows
        self._stack = [db, unit_cm]
        return db

    def __exit__(self, kind: Any, err: Any, tb: Any) -> None:
        db, unit_cm = self._stack
        try:
            unit_cm.__exit__(kind, err, tb)  # never swallows: an error goes on to the caller
        finally:
            db.close()


def run(
    factory: sessionmaker[Session], work: Callable[[Session], T], locks: Sequence[LockKey] = ()
) -> T:
    """`work(db)` as one unit of work: committed when it returns, then its hooks run."""
    with UnitOfWork(factory, locks) as db:
        return work(db)


def locked(work: Callable[[Session], T], locks: Sequence[LockKey]) -> Callable[[Session], T]:
    """`work` with `locks` taken first (in lock order) in the unit of work it runs in."""

    def with_locks(db: Session) -> T:
        unit = _current(db)
        if unit is None:
            raise RuntimeError("locks are taken in a unit of work (UnitOfWork, run or step)")
        for key in ordered(locks):
            if key not in unit.rows:
                unit.rows[key] = key.take(db)
        return work(db)

    return with_locks


@contextmanager
def step(db: Session, name: str, locks: Sequence[LockKey] = ()) -> Iterator[Session]:
    """One named transaction of a flow that holds `db` across several (a call to Prolific
    between two of them): committed at the end, rolled back on error, then its hooks. A step
    cannot run inside another unit of work: the flow's commits would end the caller's."""
    if db.in_transaction() and _current(db) is None:
        db.commit()  # what the caller read before the flow's first step: nothing to keep open
    with _unit(db, name, locks):
        yield db


def after_commit(db: Session, hook: Callable[[], None]) -> None:
    """Run `hook` once `db`'s unit of work has committed (not at all if it rolls back)."""
    unit = _current(db)
    if unit is None:
        raise RuntimeError("after_commit needs a unit of work (UnitOfWork, run or step)")
    unit.hooks.append(hook)


# Set in `db.info` by a unit of work that wrote: only a commit that wrote proves the database
# takes writes again (api/db_health.py). The ORM's flushes set it by themselves (an event);
# Core statements run on the connection say so with `wrote`.
WROTE = "wrote"


def wrote(db: Session) -> None:
    """Note that `db`'s transaction wrote (a Core statement the ORM did not see)."""
    db.info[WROTE] = True


def memo(db: Session, name: str) -> dict[Any, Any]:
    """A dict that lives as long as `db`'s unit of work, for what its work reads once and
    reads again later in the same unit (`name` says whose); outside a unit of work, a new
    empty dict each time (nothing is kept)."""
    unit = _current(db)
    if unit is None:
        return {}
    return unit.memo.setdefault(name, {})


def keep(db: Session, why: str) -> None:
    """Commit what `db`'s unit of work wrote even if the work now raises: for a refusal that
    is itself part of the record (a failed DP run counted and logged, a session found past
    its deadline ended before the 409). `why` names the reason."""
    unit = _current(db)
    if unit is None:
        raise RuntimeError(f"keep ({why}) needs a unit of work")
    unit.keep = why


def checkpoint(db: Session, why: str) -> None:
    """Commit `db`'s unit of work now and run the hooks registered so far; the unit goes on in
    a new transaction. For a caller that must make a write durable before it reads on (`why`
    names the reason); row locks end here, as at any commit."""
    unit = _current(db)
    if unit is None:
        raise RuntimeError(f"checkpoint ({why}) needs a unit of work")
    db.commit()
    _run_hooks(unit)


class Savepoint:
    """A part of a unit of work that `savepoint` opened: `undo()`, as the part's last act,
    takes back what the part wrote while the rest of the unit goes on."""

    def __init__(self, nested: SessionTransaction) -> None:
        self._nested = nested
        self.undone = False

    def undo(self) -> None:
        self._nested.rollback()
        self.undone = True


@contextmanager
def savepoint(db: Session) -> Iterator[Savepoint]:
    """A part of `db`'s unit of work that can be undone alone (a racing insert, a job another
    writer ended first): rolled back when it raises or calls `undo()`, else kept. Not a
    commit: its release makes nothing durable (the unit's commit does). Undone, it also takes
    back what the unit recorded during it: the hooks it registered (a hook runs only for a
    change that stands) and the row locks it took (Postgres releases them). The unit of
    work's business rather than `db.begin_nested()` in the domain for those two reasons."""
    unit = _current(db)
    if unit is None:
        raise RuntimeError("a savepoint is part of a unit of work (UnitOfWork, run or step)")
    hooks, rows = len(unit.hooks), set(unit.rows)

    def forget() -> None:
        del unit.hooks[hooks:]
        for key in set(unit.rows) - rows:
            del unit.rows[key]

    try:
        with db.begin_nested() as nested:  # released on exit; rolled back on an error
            part = Savepoint(nested)
            yield part
    except BaseException:
        forget()
        raise
    if part.undone:
        forget()


def lock(db: Session, key: LockKey) -> Any:
    """The row `key` locks, locked in `db`'s transaction: taken now, or the row its unit of
    work took on entry (a write that declared the lock up front queued for it in the event
    loop, `WriteQueue`). The lock lasts until the transaction ends."""
    unit = _current(db)
    if unit is not None and key in unit.rows:
        return unit.rows[key]
    row = key.take(db)
    if unit is not None:
        unit.rows[key] = row
    return row


def holds(db: Session, key: LockKey) -> bool:
    """Whether `db`'s unit of work took `key` (so a write may rely on the row being locked)."""
    unit = _current(db)
    return unit is not None and key in unit.rows


class KeyedLocks:
    """One asyncio lock per name, kept only while someone holds it or waits for it: the
    names come from URLs (an experiment id), so a lock exists only while requests use it."""

    def __init__(self) -> None:
        self._locks: dict[str, tuple[asyncio.Lock, int]] = {}  # name → lock, holders+waiters

    @asynccontextmanager
    async def hold(self, name: str) -> AsyncIterator[None]:
        lock, users = self._locks.get(name) or (asyncio.Lock(), 0)
        self._locks[name] = (lock, users + 1)
        try:
            async with lock:
                yield
        finally:
            _, users = self._locks[name]
            if users == 1:
                del self._locks[name]
            else:
                self._locks[name] = (lock, users - 1)

    def __len__(self) -> int:
        return len(self._locks)


class WriteQueue:
    """Where a request's write waits in the event loop before it takes a pool thread, so that
    no thread (and connection) is held while waiting for a lock. On SQLite, which has one
    writer, every write waits for the one `gate`; on Postgres, writes that take the same row
    lock (every entry takes its experiment's) wait for one another under its name."""

    def __init__(self, sqlite: bool) -> None:
        self.gate: asyncio.Lock | None = asyncio.Lock() if sqlite else None
        self.keyed = KeyedLocks()

    @asynccontextmanager
    async def hold(self, locks: Sequence[LockKey] = ()) -> AsyncIterator[None]:
        if self.gate is not None:
            async with self.gate:
                yield
            return
        async with _hold_all(self.keyed, [k.name() for k in ordered(locks)]):
            yield


@asynccontextmanager
async def _hold_all(keyed: KeyedLocks, names: list[str]) -> AsyncIterator[None]:
    if not names:
        yield
        return
    async with keyed.hold(names[0]), _hold_all(keyed, names[1:]):
        yield
