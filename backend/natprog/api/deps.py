"""Typed dependencies: the database session, the services, who is calling."""

from __future__ import annotations

import hmac
from collections.abc import Iterator
from typing import Annotated

from fastapi import Depends, Header, Request
from sqlalchemy.orm import Session

from natprog.api.services import Services
from natprog.db.models import StudySession
from natprog.study import sessions
from natprog.study.errors import Unauthorized


def get_services(request: Request) -> Services:
    return request.app.state.services


ServicesDep = Annotated[Services, Depends(get_services)]


def get_db(services: ServicesDep) -> Iterator[Session]:
    with services.sessions() as db:
        yield db


DbDep = Annotated[Session, Depends(get_db)]


def get_read_db(services: ServicesDep) -> Iterator[Session]:
    """For requests that only read: on SQLite they never wait for the write lock."""
    with services.read_sessions() as db:
        yield db


ReadDbDep = Annotated[Session, Depends(get_read_db)]


def _bearer(authorization: str | None) -> str | None:
    if authorization and authorization.lower().startswith("bearer "):
        return authorization[7:].strip()
    return None


def get_participant(
    db: DbDep, authorization: Annotated[str | None, Header()] = None
) -> StudySession:
    """The caller's session. The lookup's transaction is ended at once: FastAPI runs this
    dependency and the endpoint in two threadpool calls, and a connection (on SQLite, the
    write lock) held between them lets a burst of requests take every thread and every
    connection and wait on each other for good."""
    session = sessions.by_token(db, _bearer(authorization))
    db.commit()
    return session


ParticipantDep = Annotated[StudySession, Depends(get_participant)]


def get_reading_participant(
    db: ReadDbDep, authorization: Annotated[str | None, Header()] = None
) -> StudySession:
    session = sessions.by_token(db, _bearer(authorization))
    db.commit()  # as in get_participant: hold no connection between threadpool calls
    return session


ReadParticipantDep = Annotated[StudySession, Depends(get_reading_participant)]


def require_admin(
    services: ServicesDep,
    authorization: Annotated[str | None, Header()] = None,
    x_admin_token: Annotated[str | None, Header()] = None,
) -> None:
    token = _bearer(authorization) or x_admin_token
    if not token:
        raise Unauthorized("missing admin token")
    if not hmac.compare_digest(token, services.admin_token):
        raise Unauthorized("wrong admin token")
