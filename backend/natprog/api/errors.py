"""How every failure becomes an answer: one handler per kind of error, registered on the app.

Bad input is the client's to fix (4xx, saying what was wrong); a database that is full,
locked or unreachable is the server's (503 with Retry-After: nothing was saved, try again);
anything else is a bug: logged with its traceback and answered with a JSON 500, never a
bare text page.
"""

from __future__ import annotations

import logging
import math
import uuid
from typing import Any

from fastapi import FastAPI, Request
from fastapi.exceptions import RequestValidationError
from sqlalchemy import exc as sa_exc

from natprog.api.ratelimit import RateLimited
from natprog.api.strict_json import SafeJSONResponse
from natprog.study.errors import StudyError

log = logging.getLogger("natprog.api")
RETRY_AFTER_SECONDS = 5


def _location(loc: tuple | list) -> str:
    parts = [str(p) for p in loc if p not in ("body", "query", "path", "header")]
    return ".".join(parts) or "request"


def _readable(errors: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """Pydantic's errors without `input` and `ctx`: they can hold the raw body (bytes) or an
    exception object, which do not encode as JSON (a form-encoded body once made a 500)."""
    return [
        {"loc": [str(p) for p in e.get("loc", ())], "msg": str(e.get("msg")), "type": e.get("type")}
        for e in errors
    ]


def database_problem(err: BaseException) -> str:
    """A participant-facing sentence for a database error the server cannot work around."""
    text = str(getattr(err, "orig", err) or err).lower()
    if "full" in text or "no space" in text or "could not extend" in text:
        return "the server's storage is full: nothing was saved. Please try again in a minute"
    if "locked" in text or "busy" in text or "timeout" in text or "timed out" in text:
        return "the database is busy: nothing was saved. Please try again in a moment"
    return "the database is unavailable: nothing was saved. Please try again in a minute"


def _answer(status: int, detail: str, **extra: Any) -> SafeJSONResponse:
    headers = {"Retry-After": str(RETRY_AFTER_SECONDS)} if status in (429, 503) else None
    return SafeJSONResponse({"detail": detail, **extra}, status_code=status, headers=headers)


def install(app: FastAPI) -> None:
    """Register the handlers on `app`."""

    @app.exception_handler(StudyError)
    async def study_error(_: Request, err: StudyError) -> SafeJSONResponse:
        extra = {} if err.code is None else {"code": err.code}
        answer = _answer(err.status, err.message, **extra)
        if isinstance(err, RateLimited):
            answer.headers["Retry-After"] = str(max(1, math.ceil(err.retry_after)))
        return answer

    @app.exception_handler(RequestValidationError)
    async def invalid_request(_: Request, err: RequestValidationError) -> SafeJSONResponse:
        """One readable sentence per problem, e.g. "hint: String should have at most 500
        characters", instead of pydantic's nested structure."""
        errors = _readable(list(err.errors()))
        problems = [f"{_location(e['loc'])}: {e['msg']}" for e in errors]
        return _answer(422, "; ".join(problems) or "invalid request", errors=errors)

    @app.exception_handler(sa_exc.OperationalError)
    @app.exception_handler(sa_exc.TimeoutError)
    async def database_down(request: Request, err: Exception) -> SafeJSONResponse:
        log.warning("%s %s: database error: %s", request.method, request.url.path, err)
        return _answer(503, database_problem(err), code="database_unavailable")

    @app.exception_handler(sa_exc.DataError)
    async def out_of_range(request: Request, err: sa_exc.DataError) -> SafeJSONResponse:
        log.warning("%s %s: refused by the database: %s", request.method, request.url.path, err)
        return _answer(422, "a value is out of range or not storable")

    @app.exception_handler(sa_exc.IntegrityError)
    async def conflict(request: Request, err: sa_exc.IntegrityError) -> SafeJSONResponse:
        log.warning("%s %s: integrity error: %s", request.method, request.url.path, err)
        return _answer(409, "the change conflicts with one made at the same time: reload")

    @app.exception_handler(OverflowError)
    async def overflow(_: Request, err: OverflowError) -> SafeJSONResponse:
        # SQLite refuses integers beyond 64 bits (e.g. an id in a path) before running a query.
        return _answer(422, "a number is out of range (at most 2**63 - 1)")

    @app.exception_handler(sa_exc.StatementError)
    async def statement_error(request: Request, err: sa_exc.StatementError) -> Any:
        if isinstance(err.orig, OverflowError):
            return await overflow(request, err.orig)
        return await unexpected(request, err)

    @app.exception_handler(Exception)
    async def unexpected(request: Request, err: Exception) -> SafeJSONResponse:
        ref = uuid.uuid4().hex[:8]
        log.error("%s %s failed (ref %s)", request.method, request.url.path, ref, exc_info=err)
        return _answer(500, f"internal error (ref {ref}): it was logged; please try again")
