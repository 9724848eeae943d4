"""The unit of work: commit when the work returns, roll back when it raises, after-commit hooks
only after a commit, locks in one fixed order, savepoints, the SQLite gate and the per-name
queues; and that nothing else in natprog commits."""

from __future__ import annotations

import ast
import asyncio
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any, ClassVar

import pytest
from sqlalchemy import text
from sqlalchemy.orm import Session, sessionmaker

from natprog.db import make_engine, session_factory
from natprog.db.unit_of_work import (
    LockKey,
    UnitOfWork,
    WriteQueue,
    after_commit,
    checkpoint,
    holds,
    keep,
    lock,
    locked,
    memo,
    run,
    savepoint,
    step,
)
from tests.dbs import backends, fresh_database

NATPROG = Path(__file__).resolve().parents[2] / "natprog"


@pytest.fixture(params=backends())
def factory(request: pytest.FixtureRequest, tmp_path: Path) -> Iterator[sessionmaker[Session]]:
    for url in fresh_database(request.param, tmp_path):
        engine = make_engine(url)
        with engine.begin() as conn:
            conn.execute(text("CREATE TABLE uow_probe (id INTEGER PRIMARY KEY, v TEXT)"))
        yield session_factory(engine)
        engine.dispose()


def _values(factory: sessionmaker[Session]) -> list[str]:
    with factory() as db:
        return list(db.scalars(text("SELECT v FROM uow_probe ORDER BY id")))


def _insert(db: Session, i: int, v: str) -> None:
    db.execute(text("INSERT INTO uow_probe (id, v) VALUES (:i, :v)"), {"i": i, "v": v})


def test_commits_then_runs_hooks_in_order(factory: sessionmaker[Session]) -> None:
    seen: list[Any] = []

    def work(db: Session) -> str:
        _insert(db, 1, "a")
        after_commit(db, lambda: seen.append(("first", _values(factory))))
        after_commit(db, lambda: seen.append("second"))
        assert seen == []  # nothing runs before the commit
        return "done"

    assert run(factory, work) == "done"
    assert seen == [("first", ["a"]), "second"]  # the first hook already saw the row committed


def test_an_error_rolls_back_and_drops_the_hooks(factory: sessionmaker[Session]) -> None:
    seen: list[str] = []

    def work(db: Session) -> None:
        _insert(db, 1, "a")
        after_commit(db, lambda: seen.append("hook"))
        raise ValueError("refused")

    with pytest.raises(ValueError, match="refused"):
        run(factory, work)
    assert _values(factory) == []
    assert seen == []


def test_a_failed_commit_runs_no_hook(factory: sessionmaker[Session]) -> None:
    run(factory, lambda db: _insert(db, 1, "a"))
    seen: list[str] = []

    def work(db: Session) -> None:
        after_commit(db, lambda: seen.append("hook"))
        db.execute(text("INSERT INTO uow_probe (id, v) VALUES (1, 'b')"))  # duplicate key

    with pytest.raises(Exception, match=r"(?i)unique|duplicate"):
        run(factory, work)
    assert seen == []
    assert _values(factory) == ["a"]


def test_a_hook_error_reaches_the_caller_and_the_commit_stands(
    factory: sessionmaker[Session],
) -> None:
    def boom() -> None:
        raise RuntimeError("the queue is down")

    def work(db: Session) -> None:
        _insert(db, 1, "a")
        after_commit(db, boom)

    with pytest.raises(RuntimeError, match="queue is down"):
        run(factory, work)
    assert _values(factory) == ["a"]


def test_after_commit_outside_a_unit_of_work_is_refused(factory: sessionmaker[Session]) -> None:
    with factory() as db, pytest.raises(RuntimeError, match="unit of work"):
        after_commit(db, lambda: None)


@dataclass(frozen=True)
class _Probe(LockKey):
    """A lock that records when it is taken; `rank` as its domain would set it."""

    rank: ClassVar[int] = 20
    taken: ClassVar[list[str]] = []

    def take(self, db: Session) -> Any:
        _Probe.taken.append(self.name())
        return f"row {self.id}"


@dataclass(frozen=True)
class _Outer(_Probe):
    rank: ClassVar[int] = 10


def test_locks_are_taken_once_each_in_rank_then_name_order(
    factory: sessionmaker[Session],
) -> None:
    _Probe.taken.clear()
    uow = UnitOfWork(factory, [_Probe("b"), _Outer("z"), _Probe("a"), _Probe("b")])
    with uow as db:
        assert _Probe.taken == ["_Outer:z", "_Probe:a", "_Probe:b"]
        assert holds(db, _Probe("a")) and not holds(db, _Probe("c"))
        assert uow.rows[_Probe("a")] == "row a"
    assert not holds(db, _Probe("a"))  # the unit is over


def test_steps_commit_each_and_cannot_nest(factory: sessionmaker[Session]) -> None:
    with factory() as db:
        with step(db, "first"):
            _insert(db, 1, "a")
        assert _values(factory) == ["a"]  # durable before anything between the steps
        with pytest.raises(KeyError), step(db, "second"):
            _insert(db, 2, "b")
            raise KeyError("x")
        assert _values(factory) == ["a"]
        with step(db, "outer"), pytest.raises(RuntimeError, match="inside"), step(db, "inner"):
            pass
    with (
        UnitOfWork(factory) as db,
        pytest.raises(RuntimeError, match="inside"),
        step(db, "a flow inside a request's transaction"),
    ):
        pass


def test_checkpoint_commits_and_runs_the_hooks_so_far(factory: sessionmaker[Session]) -> None:
    seen: list[list[str]] = []
    with UnitOfWork(factory) as db:
        _insert(db, 1, "a")
        after_commit(db, lambda: seen.append(_values(factory)))
        checkpoint(db, "the write is durable before the view is read")
        assert seen == [["a"]]
        _insert(db, 2, "b")
    assert _values(factory) == ["a", "b"]


def test_a_memo_lasts_as_long_as_its_unit_of_work(factory: sessionmaker[Session]) -> None:
    """What a unit's work reads once and again later (a DP run's library, then its view's)
    is kept across a checkpoint and dropped with the unit; outside a unit nothing is kept."""
    with UnitOfWork(factory) as db:
        memo(db, "reads")["library"] = 1
        checkpoint(db, "the write is durable before the view is read")
        assert memo(db, "reads") == {"library": 1}
        assert memo(db, "other") == {}
    with UnitOfWork(factory) as db:
        assert memo(db, "reads") == {}
    with factory() as db:
        memo(db, "reads")["library"] = 1
        assert memo(db, "reads") == {}


def test_the_sqlite_gate_admits_one_write_at_a_time() -> None:
    async def main() -> list[str]:
        queue = WriteQueue(sqlite=True)
        order: list[str] = []

        async def write(tag: str, key: LockKey) -> None:
            async with queue.hold([key]):
                order.append(f"{tag} in")
                await asyncio.sleep(0.01)
                order.append(f"{tag} out")

        await asyncio.gather(write("a", _Probe(1)), write("b", _Probe(2)))
        return order

    assert asyncio.run(main()) == ["a in", "a out", "b in", "b out"]  # different rows, too


def test_postgres_writes_queue_per_lock_name_and_leave_nothing_behind() -> None:
    async def main() -> tuple[list[str], int]:
        queue = WriteQueue(sqlite=False)
        order: list[str] = []
        b_in = asyncio.Event()

        async def write(tag: str, keys: list[LockKey], until: asyncio.Event | None) -> None:
            async with queue.hold(keys):
                order.append(f"{tag} in")
                if tag == "b":
                    b_in.set()
                if until is not None:
                    await until.wait()
                order.append(f"{tag} out")

        release = asyncio.Event()
        a = asyncio.create_task(write("a", [_Probe(1)], release))
        await asyncio.sleep(0)
        same = asyncio.create_task(write("same", [_Outer(9), _Probe(1)], None))
        other = asyncio.create_task(write("b", [_Probe(2)], None))
        await asyncio.wait_for(b_in.wait(), 10)  # another row's write does not wait for a
        release.set()
        await asyncio.gather(a, same, other)
        return order, len(queue.keyed)

    order, left = asyncio.run(main())
    assert order.index("b in") < order.index("a out") < order.index("same in")
    assert left == 0


def test_a_lock_taken_up_front_is_the_one_the_work_finds(factory: sessionmaker[Session]) -> None:
    """A write that declared its lock (to queue for it in the event loop) and the domain code
    that locks the same row take it once; code run without a unit of work still locks."""
    _Probe.taken.clear()

    def work(db: Session) -> Any:
        return lock(db, _Probe("x")), lock(db, _Outer("y"))

    assert run(factory, locked(work, [_Probe("x")])) == ("row x", "row y")
    assert _Probe.taken == ["_Probe:x", "_Outer:y"]
    with factory() as db:
        assert lock(db, _Probe("z")) == "row z"
    assert _Probe.taken[-1] == "_Probe:z"
    with factory() as db, pytest.raises(RuntimeError, match="unit of work"):
        locked(work, [_Probe("x")])(db)


def test_a_kept_refusal_commits_what_was_written_and_still_raises(
    factory: sessionmaker[Session],
) -> None:
    seen: list[str] = []

    def work(db: Session) -> None:
        _insert(db, 1, "the failed run, counted")
        after_commit(db, lambda: seen.append("hook"))
        keep(db, "the refusal is part of the record")
        raise ValueError("refused")

    with pytest.raises(ValueError, match="refused"):
        run(factory, work)
    assert _values(factory) == ["the failed run, counted"]
    assert seen == ["hook"]


def test_a_savepoint_undone_takes_back_its_writes_hooks_and_locks(
    factory: sessionmaker[Session],
) -> None:
    """The outcome of a job another writer ended first: the part is undone, the rest of the
    unit commits, and neither the part's hook nor its lock outlives it."""
    seen: list[str] = []
    with UnitOfWork(factory) as db:
        _insert(db, 1, "before")
        after_commit(db, lambda: seen.append("before"))
        with savepoint(db) as part:
            _insert(db, 2, "the lost part")
            after_commit(db, lambda: seen.append("the lost part"))
            lock(db, _Probe("in the part"))
            part.undo()
        assert not holds(db, _Probe("in the part"))
        with savepoint(db):  # kept: released into the unit, committed with it
            _insert(db, 3, "kept")
            after_commit(db, lambda: seen.append("kept"))
    assert _values(factory) == ["before", "kept"]
    assert seen == ["before", "kept"]


def test_a_savepoint_that_raises_is_undone_alone(factory: sessionmaker[Session]) -> None:
    """A racing insert of the same row: the part's duplicate key undoes only the part."""
    run(factory, lambda db: _insert(db, 1, "theirs"))
    seen: list[str] = []

    def work(db: Session) -> str:
        _insert(db, 2, "mine")
        try:
            with savepoint(db):
                after_commit(db, lambda: seen.append("the duplicate's"))
                _insert(db, 1, "a duplicate")
        except Exception as err:
            return type(err).__name__
        return "no error"

    assert run(factory, work) == "IntegrityError"
    assert _values(factory) == ["theirs", "mine"]
    assert seen == []


def test_a_savepoint_outside_a_unit_of_work_is_refused(factory: sessionmaker[Session]) -> None:
    with factory() as db, pytest.raises(RuntimeError, match="unit of work"), savepoint(db):
        pass


# The module that owns transactions; every other module's work runs inside its units.
OWNER = NATPROG / "db" / "unit_of_work.py"
# Calls that end or open a transaction (`begin` and `begin_nested` commit on leaving their
# block): only OWNER makes them.
TRANSACTION_CALLS = ("commit", "begin", "begin_nested")
# Known calls elsewhere, (path under natprog, call) → how many; the test fails when one is
# gone (then delete it here) as when a new one appears, so the list only shrinks. Empty since
# 55cc7c0 removed the last one (the event-batch route's).
STILL_COMMITTING: dict[tuple[str, str], int] = {}


def _transaction_calls(path: Path) -> list[str]:
    tree = ast.parse(path.read_text(), filename=str(path))
    return [
        node.func.attr
        for node in ast.walk(tree)
        if isinstance(node, ast.Call)
        and isinstance(node.func, ast.Attribute)
        and node.func.attr in TRANSACTION_CALLS
    ]


def test_only_the_unit_of_work_commits() -> None:
    """Domain functions take a session and never commit (docs/architecture.md, concurrency
    rules): read from the source with `ast`, so a commit in a docstring does not count and
    nothing is imported. db/leader.py needs no exception: its advisory lock lives on an
    AUTOCOMMIT connection, with no commit of its own."""
    found: dict[tuple[str, str], int] = {}
    for path in sorted(NATPROG.rglob("*.py")):
        if path == OWNER:
            continue
        for call in _transaction_calls(path):
            key = (path.relative_to(NATPROG).as_posix(), call)
            found[key] = found.get(key, 0) + 1
    assert found == STILL_COMMITTING, (
        "a transaction is committed, or a savepoint opened, outside db/unit_of_work.py: run "
        "the work through `run`, `UnitOfWork` or `step`, or use `savepoint` (or, if one in "
        "STILL_COMMITTING is gone, delete it there)"
    )


def test_the_scan_sees_a_commit() -> None:
    """The check above finds what it looks for: a commit, a `with db.begin()`, a savepoint."""
    assert _transaction_calls(OWNER).count("commit") >= 3
    assert _transaction_calls(OWNER).count("begin_nested") == 1
