"""What every part of the API shares: the error body, the error responses each operation
documents, and the two auth schemes."""

from __future__ import annotations

from typing import Any

from fastapi import Security
from fastapi.security import APIKeyHeader, HTTPBearer
from pydantic import BaseModel, Field

# The base lives below `api` so that the domain can build its views as response models.
from natprog.study.view_model import ResponseModel


class ErrorBody(BaseModel):
    """Every error answer (4xx and 503): one readable sentence, and for the cases a client
    must react to (not just show) a machine-readable `code`, e.g. `time_up`, `job_running`,
    `workspace_conflict`, `expired`. Request validation (422) also carries pydantic's
    `errors` list. A plain BaseModel, not a ResponseModel: the error handlers (api/errors.py)
    leave out `code` and `errors` where they do not apply, so the schema keeps them optional."""

    detail: str = Field(description="What was wrong, in one or more sentences.")
    code: str | None = Field(default=None, description="Names the case, for clients to branch on.")
    errors: list[dict[str, Any]] | None = Field(
        default=None, description="422 from request validation only: each problem found."
    )


class Ok(ResponseModel):
    ok: bool = True


ERROR_MEANINGS: dict[int, str] = {
    400: "The request could not be understood.",
    401: "The token is missing or unknown.",
    403: "Not allowed.",
    404: "No such experiment, session, job or slot.",
    409: "Valid, but not now: wrong phase, time up, a search already running, a stale save.",
    413: "The request body is too large.",
    415: "The request body is not JSON (Content-Type: application/json).",
    422: "The request is malformed or a value is out of range.",
    429: "Too many requests: wait and retry.",
    502: "Prolific's API failed or refused the request (the message says why).",
    503: "The database or another service the answer needs is unavailable.",
}


def errors(*codes: int) -> dict[int | str, dict[str, Any]]:
    """The `responses=` of a route that may answer with these error statuses."""
    return {code: {"model": ErrorBody, "description": ERROR_MEANINGS[code]} for code in codes}


# What the body check (api/strict_json.py `checked_body`) answers to any request that
# carries a body, before a route sees it: the statuses `declare_body_refusals` adds to those
# operations.
BODY_REFUSALS = (413, 415)
BODY_METHODS = frozenset({"post", "put", "patch", "delete"})


def declare_body_refusals(schema: dict[str, Any]) -> dict[str, Any]:
    """Add the body check's 413 and 415 to every operation whose method may carry a body (the
    guard is middleware, so no route declares them). Changes and returns `schema`."""
    for item in schema.get("paths", {}).values():
        for method, op in item.items():
            if method not in BODY_METHODS:
                continue
            for code in BODY_REFUSALS:
                op["responses"].setdefault(
                    str(code),
                    {
                        "description": ERROR_MEANINGS[code],
                        "content": {
                            "application/json": {
                                "schema": {"$ref": "#/components/schemas/ErrorBody"}
                            }
                        },
                    },
                )
    return schema


def declare_participant_auth(schema: dict[str, Any]) -> dict[str, Any]:
    """Add the participant's bearer scheme (`participant_bearer`) to the schema's components,
    as a route depending on it would have. Changes and returns `schema`."""
    schemes = schema.setdefault("components", {}).setdefault("securitySchemes", {})
    schemes[PARTICIPANT_SCHEME] = participant_bearer.model.model_dump(
        by_alias=True, exclude_none=True, mode="json"
    )
    return schema


def file_response(media_type: str, description: str) -> dict[int | str, dict[str, Any]]:
    """The 200 of a download: its media type, with a binary body."""
    return {
        200: {
            "description": description,
            "content": {media_type: {"schema": {"type": "string", "format": "binary"}}},
        }
    }


# The auth schemes, declared for the OpenAPI schema (and so for the generated client): the
# checks themselves are `deps.get_caller` and `deps.require_admin`. auto_error=False: a
# missing or malformed header is answered by those checks, with the app's own 401 body.
participant_bearer = HTTPBearer(
    scheme_name="ParticipantToken",
    description="The token `POST /api/experiments/{id}/enter` returned: `Bearer <token>`.",
    auto_error=False,
)
admin_bearer = HTTPBearer(
    scheme_name="AdminBearer",
    description="The admin token as `Authorization: Bearer <token>`.",
    auto_error=False,
)
admin_header = APIKeyHeader(
    name="X-Admin-Token",
    scheme_name="AdminToken",
    description="The admin token in the `X-Admin-Token` header (the alternative to bearer).",
    auto_error=False,
)

# The participant's scheme is declared on each route's operation (`openapi_extra`) and in the
# schema's components (`declare_participant_auth`), not as a dependency: `deps.get_caller`
# reads the header itself, so a participant request solves one dependency, not four
# (docs/decisions.md D14).
PARTICIPANT_SCHEME = "ParticipantToken"
PARTICIPANT_AUTH: dict[str, Any] = {"security": [{PARTICIPANT_SCHEME: []}]}
ADMIN_AUTH = [Security(admin_bearer), Security(admin_header)]
