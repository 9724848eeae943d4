"""Hostile and malformed input gets a 4xx that says what was wrong, never a 500 (issue 8,
defects 7 and 8), on SQLite and Postgres."""

from __future__ import annotations

import json

import pytest
from sqlalchemy import update

from natprog.api.strict_json import HostileJSON, SafeJSONResponse, loads_strict
from natprog.db.models import StudySession
from tests.api.conftest import ADMIN


def raw_post(client, path: str, body: str, headers: dict | None = None, method: str = "POST"):
    return client.request(
        method,
        path,
        content=body.encode("utf-8", "surrogatepass"),
        headers={"Content-Type": "application/json", **(headers or {})},
    )


def test_a_form_encoded_entry_is_refused_with_415(client, experiment) -> None:
    exp = experiment()
    r = client.post(f"/api/experiments/{exp}/enter", data={"PROLIFIC_PID": "a"})
    assert r.status_code == 415 and "must be JSON" in r.json()["detail"]


def test_duplicate_conditions_are_a_422_saying_so(client) -> None:
    r = client.post(
        "/api/admin/experiments",
        json={"name": "t", "conditions": ["dp", "dp"], "proposer": "naive"},
        headers=ADMIN,
    )
    assert r.status_code == 422
    assert "each condition may appear once" in r.json()["detail"]


@pytest.mark.parametrize("path", ["/api/session", "/api/admin/experiments"])
def test_a_non_ascii_authorization_header_is_a_401(client, path) -> None:
    for value in ("Bearer é".encode("latin-1"), "Bearer é".encode()):
        r = client.get(path, headers={"Authorization": value})
        assert r.status_code == 401 and "ASCII" in r.json()["detail"]
    r = client.get("/api/admin/experiments", headers={"X-Admin-Token": "é".encode("latin-1")})
    assert r.status_code == 401
    r = client.get(path, headers={"Authorization": "Bearer a\x01b"})
    assert r.status_code == 401, r.text


def test_nul_in_a_path_is_a_4xx_on_every_database(client) -> None:
    """Postgres text cannot hold NUL: the query is refused (DataError), which is a 422."""
    for path in ("/api/experiments/a%00b/public", "/api/admin/experiments/a%00b"):
        r = client.get(path, headers=ADMIN)
        assert r.status_code in (404, 422), (path, r.text)


@pytest.mark.parametrize("number", ["9223372036854775808", "99999999999999999999999"])
def test_out_of_range_ids_in_paths_are_4xx(client, number) -> None:
    for path in (
        f"/api/admin/slots/{number}/fail",
        f"/api/admin/slots/{number}/reopen",
    ):
        r = client.post(path, headers=ADMIN)
        assert r.status_code in (404, 422), r.text
    r = client.get(f"/api/admin/sessions/{number}/events", headers=ADMIN)
    assert r.status_code in (404, 422), r.text


HOSTILE = {
    "lone surrogate": ('{"a": "\\ud800"}', "lone surrogate U+D800"),
    "lone low surrogate in a key": ('{"\\udc00": 1}', "lone surrogate U+DC00"),
    "NUL": ('{"a": "x\\u0000y"}', "NUL character"),
    "NaN": ('{"a": NaN}', "NaN is not allowed"),
    "Infinity": ('{"a": [1, -Infinity]}', "-Infinity is not allowed"),
    "overflowing float": ('{"a": 1e400}', "out of range"),
    "huge integer": ('{"a": ' + "9" * 5000 + "}", "out of range"),
    "deep nesting": ('{"a": ' + "[" * 5000 + "]" * 5000 + "}", "nested deeper"),
}


@pytest.mark.parametrize("case", HOSTILE)
def test_unstorable_json_is_refused_in_every_body(client, experiment, participant, case) -> None:
    """One check for every body: event payloads, the workspace, hints, answers, configs."""
    exp = experiment(conditions=["dp"])
    p = participant(exp, "mallory")
    p.start_task()
    payload, reason = HOSTILE[case]
    bodies = [
        ("POST", "/api/session/events", f'{{"kind": "page_visible", "payload": {payload}}}'),
        ("PUT", "/api/session/workspace", f'{{"workspace": {payload}, "base_rev": 0}}'),
        ("POST", "/api/session/finish", f'{{"answers": {payload}}}'),
        ("POST", "/api/session/dp/run", f'{{"program": [{payload}]}}'),
    ]
    for method, path, body in bodies:
        r = raw_post(client, path, body, p.headers, method)
        assert r.status_code == 422, (path, r.text)
        assert reason in r.json()["detail"], (path, r.json())
    r = raw_post(client, "/api/admin/experiments", f'{{"name": {payload}}}', ADMIN)
    assert r.status_code == 422 and reason in r.json()["detail"]
    state = p.state()  # nothing was stored, the session is untouched
    assert state["workspace_rev"] == 0 and state["phase"] == "task"


def test_text_fields_refuse_surrogates_too(client, experiment, participant) -> None:
    exp = experiment(conditions=["np"])
    p = participant(exp, "mallory")
    p.start_task()
    r = raw_post(client, "/api/session/suggest-goal", '{"hint": "a \\ud83d bed"}', p.headers)
    assert r.status_code == 422 and "hint" in r.json()["detail"]
    r = raw_post(
        client,
        f"/api/experiments/{exp}/enter",
        '{"PROLIFIC_PID": "a\\u0000", "STUDY_ID": "s", "SESSION_ID": "x"}',
    )
    assert r.status_code == 422 and "PROLIFIC_PID" in r.json()["detail"]


def test_valid_unicode_is_kept(client, experiment, participant) -> None:
    """The check refuses only what cannot be stored: emoji (a valid surrogate pair) pass."""
    exp = experiment(conditions=["dp"])
    p = participant(exp, "zoe")
    p.start_task()
    workspace = {"blocks": {"name": "🧱 étagère", "n": 2**53, "x": -1.5e300}}
    r = client.put(
        "/api/session/workspace", json={"workspace": workspace, "base_rev": 0}, headers=p.headers
    )
    assert r.status_code == 200, r.text
    assert p.state()["workspace"] == workspace


def test_invalid_utf8_and_bad_json_are_422(client, experiment, participant) -> None:
    exp = experiment()
    p = participant(exp, "mallory")
    r = client.post(
        "/api/session/events",
        content=b'{"kind": "page_visible", "payload": {"a": "\xff"}}',
        headers={**p.headers, "Content-Type": "application/json"},
    )
    assert r.status_code == 422 and "not UTF-8" in r.json()["detail"]
    r = raw_post(client, "/api/session/events", '{"kind": ', p.headers)
    assert r.status_code == 422 and "not valid JSON" in r.json()["detail"]


def test_an_oversized_body_is_413_before_it_is_read_whole(client, experiment, participant) -> None:
    exp = experiment()
    p = participant(exp, "mallory")
    body = '{"kind": "page_visible", "payload": {"a": "' + "x" * 600_000 + '"}}'
    r = raw_post(client, "/api/session/events", body, p.headers)
    assert r.status_code == 413 and "kB" in r.json()["detail"]


def test_the_session_view_survives_bad_values_already_stored(
    client, database_url, experiment, participant
) -> None:
    """Stored before the checks existed: the participant's own view must still answer."""
    exp = experiment(conditions=["dp"])
    p = participant(exp, "old")
    p.start_task()
    services = client.app.state.services
    with services.sessions() as db:
        db.execute(
            update(StudySession)
            .where(StudySession.token == p.token)
            .values(workspace={"name": "bad \ud800 text", "list": ["\udfff"]})
        )
        db.commit()
    r = p.get("/api/session")
    assert r.status_code == 200, r.text
    assert r.json()["workspace"] == {"name": "bad \ufffd text", "list": ["\ufffd"]}


def test_loads_strict_and_safe_response_directly() -> None:
    assert loads_strict(b'{"a": [1, 2.5, "\\ud83d\\ude00"]}') == {"a": [1, 2.5, "😀"]}
    with pytest.raises(HostileJSON, match="nested deeper"):
        loads_strict(b"[" * 70 + b"]" * 70)
    body = SafeJSONResponse({"x": float("nan"), "s": "\ud800", "k": [float("inf")]}).body
    assert json.loads(body) == {"x": None, "s": "\ufffd", "k": [None]}
