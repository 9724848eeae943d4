"""The OpenAPI schema is the contract the generated TypeScript client is built from: every
operation declares its answer and its error answers, and the errors the app really gives
match what is declared."""

from __future__ import annotations

import re
from typing import Any

import pytest
from fastapi.routing import APIRoute

from natprog.api.main import create_app
from natprog.api.responses.common import ErrorBody
from tests.api.conftest import ADMIN, make_settings

ERROR_REF = "#/components/schemas/ErrorBody"


@pytest.fixture(scope="module")
def app():
    return create_app(make_settings("sqlite://"))


@pytest.fixture(scope="module")
def schema(app) -> dict[str, Any]:
    return app.openapi()


def _routes(app) -> list[APIRoute]:
    """Every API route, also those of included routers (which this FastAPI keeps wrapped)."""
    out: list[APIRoute] = []

    def walk(routes) -> None:
        for route in routes:
            if isinstance(route, APIRoute):
                if route.include_in_schema:
                    out.append(route)
            elif hasattr(route, "original_router"):
                walk(route.original_router.routes)

    walk(app.routes)
    return out


def _operations(schema: dict[str, Any]):
    for path, item in schema["paths"].items():
        for method, op in item.items():
            yield path, method, op


def test_every_route_declares_its_answer(app) -> None:
    """A JSON answer has a response model; a download declares its media type instead."""
    routes = _routes(app)
    assert len(routes) >= 27
    for route in routes:
        if route.response_model is None:
            content = route.responses.get(200, {}).get("content", {})
            assert content and "application/json" not in content, route.path
        else:
            assert route.response_model is not Any, route.path


def test_every_operation_documents_its_errors_with_the_shared_body(schema) -> None:
    for path, method, op in _operations(schema):
        responses = op["responses"]
        errors = {int(code): r for code, r in responses.items() if int(code) >= 400}
        for code, response in errors.items():
            ref = response["content"]["application/json"]["schema"]["$ref"]
            # Health checks answer 503 with their own report (what is failing), not an error.
            own = responses.get("200", {}).get("content", {}).get("application/json", {})
            allowed = {ERROR_REF, own.get("schema", {}).get("$ref")} if code == 503 else {ERROR_REF}
            assert ref in allowed, (method, path, code)
        has_params = bool(op.get("parameters")) or "requestBody" in op
        if has_params:
            assert 422 in errors, (method, path)
        if op.get("security"):
            assert 401 in errors, (method, path)
        if re.search(r"\{\w+_id\}", path):
            assert 404 in errors, (method, path)
    # FastAPI's own validation-error model would describe a body the app never sends.
    assert "HTTPValidationError" not in schema["components"]["schemas"]


def test_auth_schemes_cover_the_participant_and_admin_apis(schema) -> None:
    schemes = schema["components"]["securitySchemes"]
    assert schemes["ParticipantToken"] == {
        "type": "http",
        "scheme": "bearer",
        "description": schemes["ParticipantToken"]["description"],
    }
    assert schemes["AdminToken"]["in"] == "header"
    for path, method, op in _operations(schema):
        names = {name for req in op.get("security", []) for name in req}
        if path.startswith("/api/admin/"):
            assert names == {"AdminBearer", "AdminToken"}, (method, path)
        elif path.startswith("/api/session"):
            assert names == {"ParticipantToken"}, (method, path)
        else:
            assert not names, (method, path)


def test_state_names_are_enums_in_the_schema(schema) -> None:
    components = schema["components"]["schemas"]
    assert components["Phase"]["enum"] == [
        "consent",
        "instructions",
        "task",
        "questionnaire",
        "done",
    ]
    assert set(components["JobStatus"]["enum"]) >= {"queued", "running", "solved", "error"}
    view = components["SessionView"]["properties"]
    assert view["phase"] == {"$ref": "#/components/schemas/Phase"}
    assert view["status"] == {"$ref": "#/components/schemas/SessionStatus"}


def _concrete(path: str) -> str:
    return re.sub(
        r"\{(\w+)\}", lambda m: "1" if m.group(1) in ("slot_id", "session_id") else "x", path
    )


def test_the_errors_the_app_gives_are_the_declared_ones(client, schema) -> None:
    """Without a token every protected operation answers 401 with the shared error body; with
    the admin token and unknown ids, 404 (both declared)."""
    for path, method, op in _operations(schema):
        if not op.get("security"):
            continue
        url = _concrete(path)
        body = {} if "requestBody" in op else None
        r = client.request(method.upper(), url, json=body)
        # A body is validated before the token is looked at: an empty one may be refused first.
        assert r.status_code in ((401,) if body is None else (401, 422)), (method, path, r.text)
        assert str(r.status_code) in op["responses"]
        ErrorBody.model_validate(r.json())
        if path.startswith("/api/admin/") and re.search(r"\{\w+_id\}", path) and body is None:
            r = client.request(method.upper(), url, headers=ADMIN)
            # Unknown ids: 404, unless the operation refuses sooner (Prolific off: 409).
            assert r.status_code in (404, 409), (method, path, r.text)
            assert str(r.status_code) in op["responses"], (method, path, r.status_code)
            assert set(r.json()) <= {"detail", "code"}
            ErrorBody.model_validate(r.json())


def test_a_validation_error_matches_the_shared_body(client, schema) -> None:
    r = client.post("/api/experiments/x/enter", json={"PROLIFIC_PID": 5})
    assert r.status_code == 422
    body = ErrorBody.model_validate(r.json())
    assert body.detail and body.errors


def test_a_conflict_carries_its_code(client) -> None:
    r = client.post(
        "/api/admin/experiments", json={"name": "contract", "generations": 1}, headers=ADMIN
    )
    experiment = r.json()["id"]
    client.post(f"/api/admin/experiments/{experiment}/launch", json={"batches": 1}, headers=ADMIN)
    entry = client.post(
        f"/api/experiments/{experiment}/enter",
        json={"PROLIFIC_PID": "contract1", "STUDY_ID": "s", "SESSION_ID": "s1"},
    ).json()
    assert entry["status"] == "session"
    r = client.post(
        "/api/session/dp/run",
        json={"program": ["x"]},
        headers={"Authorization": f"Bearer {entry['token']}"},
    )
    assert r.status_code == 409
    assert ErrorBody.model_validate(r.json()).code in ("wrong_phase", None)


def _refs(node: Any, out: set[str]) -> None:
    if isinstance(node, dict):
        for key, value in node.items():
            if key == "$ref":
                out.add(value.rsplit("/", 1)[-1])
            else:
                _refs(value, out)
    elif isinstance(node, list):
        for value in node:
            _refs(value, out)


def _reachable(schema: dict[str, Any], part: str) -> set[str]:
    """The component schemas the `part` ("responses" or "requestBody") of some operation uses."""
    components = schema["components"]["schemas"]
    todo: set[str] = set()
    for _, _, op in _operations(schema):
        _refs(op.get(part, {}), todo)
    seen: set[str] = set()
    while todo:
        name = todo.pop()
        if name not in seen:
            seen.add(name)
            _refs(components[name], todo)
    return seen


def test_answers_list_every_field_as_required(schema) -> None:
    """The server always sends a defaulted field, so the response schema requires it (and the
    generated TypeScript type is not optional). ErrorBody alone has fields the handlers omit."""
    components = schema["components"]["schemas"]
    answers = _reachable(schema, "responses") - {"ErrorBody"}
    assert {"SessionView", "ExperimentView", "ExperimentConfig-Output"} <= answers
    for name in answers:
        props = set(components[name].get("properties", {}))
        assert props <= set(components[name].get("required", [])), (name, props)
    assert components["ErrorBody"]["required"] == ["detail"]


def test_request_bodies_keep_defaults_optional_and_state_them(schema) -> None:
    """A client may leave a defaulted field out of a request; the schema says what it gets."""
    components = schema["components"]["schemas"]
    config = components["ExperimentConfig-Input"]
    assert "required" not in config
    assert config["properties"]["conditions"]["default"] == ["dp", "ds", "np"]
    assert config["properties"]["comprehension"]["default"] == []
    assert [q["id"] for q in config["properties"]["questions"]["default"]] == [
        "difficulty",
        "strategy",
        "comments",
    ]
    assert "ExperimentConfig-Input" not in _reachable(schema, "responses")


def test_a_view_sends_every_field_its_schema_requires(client, schema) -> None:
    components = schema["components"]["schemas"]
    r = client.post("/api/admin/experiments", json={"name": "required"}, headers=ADMIN)
    assert r.status_code == 201, r.text
    view = r.json()
    assert set(view) == set(components["ExperimentView"]["required"])
    assert set(view["config"]) == set(components["ExperimentConfig-Output"]["required"])
    assert view["config"]["conditions"] == ["dp", "ds", "np"]
