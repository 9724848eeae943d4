"""What the participant endpoints ask of the database per request (SQLite and Postgres).

Why: under issue 11's load (200 participants on 2 cores) every statement, thread-pool hop
and round trip of a request waits for a core. These tests pin the savings down, each
failing on the code before it:
- a heartbeat, a UI event and a workspace save lock the session with the one statement that
  keeps its lease (an UPDATE … RETURNING: no SELECT of the session first, no ORM flush
  after), without reading its JSON columns (state, goals built, workspace, answers), and
  the workspace saved is still the one the next view shows;
- on Postgres a DP run and a phase refresh answer with the view from the write's own
  thread-pool call, not from a second one (on SQLite the view stays outside the write
  queue: a second call).
"""

from __future__ import annotations

import re
from collections.abc import Iterator
from contextlib import contextmanager
from typing import Any

import anyio.to_thread
from sqlalchemy import event

from natprog.api.services import Services

JSON_COLUMNS = ("state", "built", "workspace", "questionnaire")


@contextmanager
def statements(services: Services) -> Iterator[list[str]]:
    """The SQL the write engine runs meanwhile."""
    seen: list[str] = []

    def note(_conn: Any, _cursor: Any, statement: str, *_: Any) -> None:
        seen.append(statement)

    event.listen(services.engine, "before_cursor_execute", note)
    try:
        yield seen
    finally:
        event.remove(services.engine, "before_cursor_execute", note)


def _on_sessions(seen: list[str]) -> list[str]:
    """The statements that read or write the sessions table."""
    return [s for s in seen if re.search(r"\b(FROM|UPDATE) sessions\b", s)]


def _reads_json(statement: str) -> list[str]:
    """The JSON columns a statement reads: a SELECT's columns, an UPDATE's RETURNING."""
    head = statement.split(" RETURNING ", 1)[1] if " RETURNING " in statement else statement
    head = head.split("FROM", 1)[0]
    return [c for c in JSON_COLUMNS if re.search(rf"\b(sessions\.)?{c}\b", head)]


def test_light_writes_do_not_read_the_sessions_json(client, experiment, participant) -> None:
    p = participant(experiment(conditions=["dp"]), "light")
    p.start_task()
    rev = p.state()["workspace_rev"]
    services: Services = client.app.state.services
    requests = {
        "heartbeat": lambda: p.post("/api/session/heartbeat"),
        "event": lambda: p.post(
            "/api/session/events", {"kind": "open_recipe_book", "payload": {"x": 1}}
        ),
        "workspace": lambda: client.put(
            "/api/session/workspace",
            json={"workspace": {"blocks": {"n": 7}}, "base_rev": rev},
            headers=p.headers,
        ),
    }
    for name, send in requests.items():
        with statements(services) as seen:
            answer = send()
        assert answer.status_code == 200, (name, answer.text)
        on_sessions = _on_sessions(seen)
        assert len(on_sessions) == 1, (name, seen)  # the lock and the lease in one
        assert on_sessions[0].lstrip().startswith("UPDATE sessions SET"), (name, on_sessions)
        assert " RETURNING " in on_sessions[0], (name, on_sessions)
        assert _reads_json(on_sessions[0]) == [], (name, on_sessions)
    view = p.state()
    assert view["workspace"] == {"blocks": {"n": 7}}
    assert view["workspace_rev"] == rev + 1


def test_a_write_that_answers_with_the_view_makes_one_pool_call_on_postgres(
    client, experiment, participant, monkeypatch
) -> None:
    p = participant(experiment(conditions=["dp"]), "one-call")
    p.start_task()
    services: Services = client.app.state.services
    calls: list[str] = []
    real = Services._in_thread

    async def counted(self: Services, factory: Any, work: Any) -> Any:
        calls.append("call")
        return await real(self, factory, work)

    monkeypatch.setattr(Services, "_in_thread", counted)
    # SQLite: the write and the view after it both run on the event loop (Services.inline).
    expected = 0 if services.engine.dialect.name == "sqlite" else 1
    for path, body in (
        ("/api/session/dp/run", {"program": ["input wood"]}),
        ("/api/session/phase", {"phase": "task"}),
    ):
        calls.clear()
        answer = p.post(path, body)
        assert answer.status_code == 200, answer.text
        view = answer.json().get("session", answer.json())
        assert view["phase"] == "task"
        assert len(calls) == expected, (path, calls)
    run = p.post("/api/session/dp/run", {"program": ["input wood"]}).json()
    clocks = ("seconds_left", "deadline_seconds")  # counting down between the two answers
    after = p.state()
    assert {k: v for k, v in run["session"].items() if k not in clocks} == {
        k: v for k, v in after.items() if k not in clocks
    }


def test_a_dp_run_reads_its_librarys_rows_once_and_a_teach_twice(
    client, experiment, participant
) -> None:
    """A DP run and the view it answers with read the same library in one unit of work: its
    rows are read once (`library_store.shared`'s memo). A teach adds to the library between
    the two reads, so its view reads the rows again and lists the new macro."""
    p = participant(experiment(conditions=["dp"]), "library-once")
    p.start_task()
    services: Services = client.app.state.services

    def library_reads(seen: list[str]) -> int:
        return sum(1 for s in seen if re.search(r"\bFROM library_entries\b", s))

    with statements(services) as seen:
        run = p.post("/api/session/dp/run", {"program": ["input wood"]})
    assert run.status_code == 200, run.text
    assert library_reads(seen) == 1, seen
    with statements(services) as seen:
        taught = p.post("/api/session/dp/teach", {"name": "wood2", "program": ["input wood"] * 2})
    assert taught.status_code == 200, taught.text
    assert library_reads(seen) >= 2, seen
    assert [m["name"] for m in taught.json()["session"]["library"]] == ["wood2"]


def test_a_participant_route_solves_one_dependency() -> None:
    """A participant's routes take the caller as their one dependency (`deps.get_caller` or
    `get_reader`, which read the services, the limits and the token from the request):
    sub-dependencies for each, and a Security one for the scheme, were a quarter of a
    heartbeat's framework time. The scheme is declared in the schema instead (test_contract
    checks it is)."""
    from fastapi.routing import APIRoute

    from natprog.api.deps import get_caller, get_reader
    from natprog.api.routes import event_batch, job_stream, onboarding
    from natprog.api.routes import participant as participant_routes

    routers = (participant_routes.router, event_batch.router, job_stream.router, onboarding.router)
    checked = 0
    for router in routers:
        for route in router.routes:
            assert isinstance(route, APIRoute)
            if not route.path.startswith("/api/session"):
                continue  # the entry and public info come before there is a caller
            calls = [d.call for d in route.dependant.dependencies]
            assert calls in ([get_caller], [get_reader]), (route.path, calls)
            assert not route.dependant.dependencies[0].dependencies, route.path
            checked += 1
    assert checked >= 15


def test_a_participants_own_requests_take_no_pool_thread_on_sqlite(
    client, experiment, participant, monkeypatch
) -> None:
    """On SQLite a participant's reads and short writes run on the event loop (the hop to a
    pool thread and back cost more than their statements), and so do the dependencies that
    resolve the caller (a plain `def` dependency is run in a pool thread by FastAPI); on
    Postgres each request takes one hop, its transaction's."""
    p = participant(experiment(conditions=["dp"]), "inline")
    p.start_task()
    services: Services = client.app.state.services
    hops: list[str] = []
    real = anyio.to_thread.run_sync

    async def counted(func: Any, *args: Any, **kwargs: Any) -> Any:
        hops.append(getattr(func, "__name__", repr(func)))
        return await real(func, *args, **kwargs)

    monkeypatch.setattr(anyio.to_thread, "run_sync", counted)
    rev = p.state()["workspace_rev"]
    requests = [
        ("GET", "/api/session", None),
        ("POST", "/api/session/heartbeat", None),
        ("POST", "/api/session/events", {"kind": "open_recipe_book", "payload": {}}),
        ("PUT", "/api/session/workspace", {"workspace": {"blocks": {}}, "base_rev": rev}),
        ("POST", "/api/session/dp/run", {"program": ["input wood"]}),
    ]
    sqlite = services.engine.dialect.name == "sqlite"
    for method, path, body in requests:
        hops.clear()
        answer = client.request(method, path, json=body, headers=p.headers)
        assert answer.status_code == 200, answer.text
        assert len(hops) == (0 if sqlite else 1), (path, hops)
