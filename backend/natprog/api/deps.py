"""Typed dependencies: the database session, the services, who is calling."""

from __future__ import annotations

import hmac
from collections.abc import Callable, Iterator
from typing import Annotated, TypeVar

from fastapi import Depends, Header, Request
from sqlalchemy.orm import Session

from natprog.api.ratelimit import Limits, LimitsDep, client_address
from natprog.api.services import Services
from natprog.db.models import StudySession
from natprog.db.unit_of_work import keep
from natprog.study.errors import Unauthorized
from natprog.study.sessions import access, ending, views
from natprog.study.sessions.view_models import SessionView

T = TypeVar("T")


# `async def`, as every dependency of a request should be that neither blocks nor waits:
# FastAPI runs a plain `def` dependency in a pool thread, a hop there and back per request
# (issue 20's profile, after the statements themselves left the pool on SQLite).
async def get_services(request: Request) -> Services:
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
        return _ascii(authorization[7:].strip())
    return None


def _ascii(token: str | None) -> str | None:
    """Tokens are URL-safe ASCII: anything else is refused here (comparing a non-ASCII str
    with `hmac.compare_digest` raised TypeError, a 500; a NUL reached Postgres)."""
    if token is not None and not (token.isascii() and token.isprintable()):
        raise Unauthorized("the token contains characters no token has (tokens are ASCII)")
    return token


class Caller:
    """A participant's request, before it touches the database: the token and the services.

    Writes go through `write`, which re-reads the session under its row lock inside the write
    transaction (`access.lock`) and runs the whole transaction in one call (a pool thread's,
    or on SQLite the event loop's: `Services.inline`); it is the one way the participant's
    write endpoints change a session."""

    def __init__(self, services: Services, token: str | None, limits: Limits) -> None:
        self.services = services
        self.token = token
        self.limits = limits

    async def write(self, work: Callable[[Session, StudySession], T]) -> T:
        """`work` on the session locked."""
        return await self.services.write(
            lambda db: _ending_overdue(db, work, access.lock(db, self.token)), quick=True
        )

    async def keep(self, work: Callable[[Session, str | None], T]) -> T:
        """`work(db, token)`, a write that locks the session by keeping its lease
        (`access.keep_lease`: the page's most frequent writes, with no ORM object). A session
        found past its deadline is then ended as `write` ends it, and the refusal raised."""
        try:
            return await self.services.write(lambda db: work(db, self.token), quick=True)
        except ending.Overdue:  # rolled back: end it in a unit of work of its own
            await self.write(lambda _db, session: ending.require_active(session))
            # Reached only if it was no longer overdue once locked again (its phase moved on).
            return await self.services.write(lambda db: work(db, self.token), quick=True)

    async def write_then_view(
        self, work: Callable[[Session, StudySession], T]
    ) -> tuple[T, SessionView]:
        """`write`, then the session's view, for the write routes that answer with it.

        Both in one unit of work and transaction: the view is built from the session object
        the write locked (not read again), after the write, and answered once the unit has
        committed. On Postgres that is one hop to a thread and back fewer on the routes that
        cost the most (a DP run, a phase refresh); on SQLite, where both run on the event
        loop, the session row with its JSON state is read once, not twice, and no second
        transaction begins (docs/decisions.md D14)."""

        def both(db: Session) -> tuple[T, SessionView]:
            session = access.lock(db, self.token)
            result = _ending_overdue(db, work, session)
            return result, views.view(db, session)

        return await self.services.write(both, quick=True)

    async def read(self, work: Callable[[Session, StudySession], T]) -> T:
        return await self.services.read(
            lambda db: work(db, access.by_token(db, self.token)), quick=True
        )

    async def read_light(self, work: Callable[[Session, StudySession], T]) -> T:
        """As `read`, with the session's JSON columns not loaded (`access.by_token_light`)."""
        return await self.services.read(
            lambda db: work(db, access.by_token_light(db, self.token)), quick=True
        )

    async def view(self) -> SessionView:
        """The session's view (`views.view_by_token`: session, config revision and active
        job in one statement)."""
        return await self.services.read(lambda db: views.view_by_token(db, self.token), quick=True)


def _ending_overdue(
    db: Session, work: Callable[[Session, StudySession], T], session: StudySession
) -> T:
    """`work` on the locked session; a session it finds past its deadline (`Overdue`, a pure
    check) is ended here, and that end is committed with the refusal, so no request extends
    the session, not even a heartbeat."""
    try:
        return work(db, session)
    except ending.Overdue:
        ending.expire(db, session)
        keep(db, "a session found past its deadline ends before the refusal")
        raise


async def get_caller(request: Request) -> Caller:
    """The token is checked here, before the body is (a request without a valid token is a
    401 whatever its body), in a read transaction of its own that ends at once, the first
    time this process sees the token (`access.token_known`: a token once valid stays
    valid); the write checks it again under the lock.

    The one dependency of a participant's route: it takes the request and reads the
    services, limits and Authorization header from it, where sub-dependencies for each
    (and a Security one for the scheme, declared in the schema instead: PARTICIPANT_AUTH)
    cost a quarter of a heartbeat's framework time (docs/decisions.md D14)."""
    caller = await get_reader(request)
    if not access.token_known(caller.token):
        token = caller.token
        await caller.services.read(lambda db: access.check_token(db, token), quick=True)
    return caller


CallerDep = Annotated[Caller, Depends(get_caller)]


async def get_reader(request: Request) -> Caller:
    """For routes with neither body nor parameters that only read: their read checks the
    token itself (`access.by_token`, the same 401s), so a check in a transaction and
    thread-pool call of its own first would only repeat it (docs/decisions.md D4)."""
    state = request.app.state
    return Caller(state.services, _bearer(request.headers.get("authorization")), state.limits)


ReaderDep = Annotated[Caller, Depends(get_reader)]


async def require_admin(
    request: Request,
    services: ServicesDep,
    limits: LimitsDep,
    authorization: Annotated[str | None, Header()] = None,
    x_admin_token: Annotated[str | None, Header()] = None,
) -> None:
    """The admin token, with guessing bounded: after a burst of wrong tokens from one
    client address, every wrong or missing token from it is a 429 until the allowance
    refills. The correct token is accepted whatever its address's count, so no one can
    lock the experimenter out, even from the experimenter's own address (a shared NAT, or
    a proxy that is not trusted). The cost: from a locked address a 429 still tells a
    wrong guess from the right one, so what bounds guessing is the token itself (a
    generated one has 192 random bits); the limit keeps a guesser's wrong tokens from
    being answered, logged and counted at full speed."""
    client = client_address(request)
    token = _bearer(authorization) or _ascii(x_admin_token)
    if token and hmac.compare_digest(token, services.admin_token):
        return
    limits.check_admin(client)
    if not token:
        raise Unauthorized("missing admin token")
    limits.admin_failed(client)
    raise Unauthorized("wrong admin token")
