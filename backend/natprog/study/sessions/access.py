"""Finding and locking a participant's session, and what every request reads with it.

A session is found by its token (the participant) or id (a finished job, the experimenter,
the sweeper); every write to it starts with `lock`/`lock_id`, so two writes to one session
run one after the other. The statements of the most frequent requests are built once here.
"""

from __future__ import annotations

from dataclasses import dataclass
from datetime import datetime
from typing import Any, TypeVar

from sqlalchemy import Select, and_, bindparam, select, update
from sqlalchemy.orm import Session, load_only
from sqlalchemy.orm.util import identity_key

from natprog.craftlite import Context, State, context
from natprog.db.base import columns
from natprog.db.models import Experiment, PlannerJob, StudySession, utcnow
from natprog.db.unit_of_work import wrote
from natprog.states import ACTIVE_JOB, Phase, SessionStatus
from natprog.study.config import ExperimentConfig, parsed
from natprog.study.errors import Unauthorized
from natprog.study.lru import Lru

S = TypeVar("S", "StudySession", "Lease")


def with_rev(*columns: Any) -> Select[Any]:
    """A session with its experiment's config revision (and `columns`), in one statement."""
    return select(StudySession, Experiment.config_rev, *columns).join(
        Experiment, Experiment.id == StudySession.experiment_id
    )


def note_rev(db: Session, session: S, rev: int) -> S:
    """Remember, for `config_for`, the config revision read with the session in `db`."""
    db.info.setdefault("config_revs", {})[session.experiment_id] = rev
    return session


@dataclass(frozen=True, slots=True)
class Lease:
    """A session's scalars as the statement that kept its lease returned them (`keep_lease`):
    what the page's most frequent writes (a heartbeat, a UI event, a workspace save) read of
    the session, without the ORM. Loading the session as an ORM object under its lock and
    flushing its one changed column cost three to four times the statements themselves
    (docs/decisions.md D14)."""

    id: int
    experiment_id: str
    status: SessionStatus
    phase: Phase
    end_reason: str | None
    created_at: datetime
    task_started_at: datetime | None
    task_ends_at: datetime | None
    phase_started_at: datetime | None
    workspace_rev: int


# The statements of the most frequent requests, built once (building a select costs more
# than SQLAlchemy's compiled-statement cache saves): each request only binds its values.
_BY_TOKEN = with_rev().where(StudySession.token == bindparam("token"))
_LOCKED = with_rev().with_for_update(of=StudySession, key_share=True)
_LOCK_BY_TOKEN = _LOCKED.where(StudySession.token == bindparam("token"))
_LOCK_BY_ID = _LOCKED.where(StudySession.id == bindparam("id"))
# What a `Lease` holds, in its fields' order, and the experiment's config revision with it.
_LEASE = (
    StudySession.id,
    StudySession.experiment_id,
    StudySession.status,
    StudySession.phase,
    StudySession.end_reason,
    StudySession.created_at,
    StudySession.task_started_at,
    StudySession.task_ends_at,
    StudySession.phase_started_at,
    StudySession.workspace_rev,
    select(Experiment.config_rev)
    .where(Experiment.id == StudySession.experiment_id)
    .scalar_subquery(),
)
# The lease kept (the last contact set) by the statement that locks the row: an UPDATE takes
# the same row lock as SELECT … FOR NO KEY UPDATE on Postgres, the write lock on SQLite.
# (Bound names differ from the columns': an UPDATE reserves those for its SET clause.)
_KEEP_LEASE = (
    update(StudySession)
    .where(StudySession.token == bindparam("b_token"))
    .values(last_seen_at=bindparam("b_now"))
    .returning(*_LEASE)
)
# A workspace save: stored, its revision counted and the lease kept, in one statement, only
# if the page's revision is the session's (else no row: `save_refusal` says why).
_SAVE_WORKSPACE = (
    update(StudySession)
    .where(
        StudySession.token == bindparam("b_token"),
        StudySession.workspace_rev == bindparam("b_base"),
    )
    .values(
        last_seen_at=bindparam("b_now"),
        workspace=bindparam("b_workspace"),
        workspace_rev=StudySession.workspace_rev + 1,
    )
    .returning(*_LEASE)
)
_LEASE_BY_TOKEN = select(*_LEASE).where(StudySession.token == bindparam("b_token"))
_TOKEN_ID = select(StudySession.id).where(StudySession.token == bindparam("token"))
_CONFIG_REV = select(Experiment.config_rev).where(Experiment.id == bindparam("id"))
_CONFIG = select(Experiment.config_rev, Experiment.config).where(Experiment.id == bindparam("id"))


# The session without its JSON columns (state, built, workspace, questionnaire): for a read
# that needs only who the caller is, the job poll above all (every 250 ms of a search). A
# column left out still loads if used, by a query of its own.
_LIGHT_BY_TOKEN = (
    select(StudySession)
    .options(
        load_only(
            StudySession.id,
            StudySession.experiment_id,
            StudySession.status,
            StudySession.phase,
            StudySession.condition,
        )
    )
    .where(StudySession.token == bindparam("token"))
)


def by_token_light(db: Session, token: str | None) -> StudySession:
    """As `by_token` (the same 401s), loading the session's scalar identity only."""
    if not token:
        raise Unauthorized("missing participant token")
    session = db.scalars(_LIGHT_BY_TOKEN, {"token": token}).first()
    if session is None:
        raise Unauthorized("unknown participant token")
    return session


def by_token(db: Session, token: str | None) -> StudySession:
    if not token:
        raise Unauthorized("missing participant token")
    row = db.execute(_BY_TOKEN, {"token": token}).first()
    if row is None:
        raise Unauthorized("unknown participant token")
    return note_rev(db, row[0], row[1])


# Tokens this process has found valid. A token is never changed, reused or deleted (sessions
# are kept for the study's data), so the early check of a write needs the database only the
# first time a process sees a token; the write itself still reads the session by its token
# under the row lock, so a token not in the database can never write.
TOKEN_CACHE_SIZE = 20_000
_known_tokens: Lru[str, bool] = Lru(TOKEN_CACHE_SIZE)


def token_known(token: str | None) -> bool:
    """Whether this process has seen `token` in the database already (no query)."""
    return token is not None and _known_tokens.get(token) is not None


def _remember_token(token: str) -> None:
    _known_tokens.put(token, True)


def forget_tokens() -> None:
    """Drop every remembered token (tests)."""
    _known_tokens.clear()


def check_token(db: Session, token: str | None) -> None:
    """As `by_token`, without loading the session: a request's early token check reads one
    column, not the whole row with its JSON state, and only for a token this process has
    not seen."""
    if not token:
        raise Unauthorized("missing participant token")
    if token_known(token):
        return
    if columns(db, _TOKEN_ID, {"token": token}).scalar() is None:
        raise Unauthorized("unknown participant token")
    _remember_token(token)


def _lease(db: Session, row: Any) -> Lease:
    return note_rev(db, Lease(*row[:-1]), row[-1])


def keep_lease(db: Session, token: str | None) -> Lease:
    """Keep the caller's session's lease (its last contact, now), with its row locked until
    the unit of work ends; the session's scalars. The caller still checks that the session
    may change (`ending.require_active`): a refusal raises, and the unit of work rolls the
    lease back with everything else."""
    if not token:
        raise Unauthorized("missing participant token")
    row = db.connection().execute(_KEEP_LEASE, {"b_token": token, "b_now": utcnow()}).first()
    if row is None:
        raise Unauthorized("unknown participant token")
    wrote(db)
    return _lease(db, row)


def store_workspace(
    db: Session, token: str | None, workspace: dict[str, Any], base_rev: int
) -> Lease | None:
    """Store the workspace of the session whose revision is `base_rev`, count the revision and
    keep the lease (one statement); None when no session has that token and revision."""
    if not token:
        raise Unauthorized("missing participant token")
    params = {"b_token": token, "b_base": base_rev, "b_now": utcnow(), "b_workspace": workspace}
    row = db.connection().execute(_SAVE_WORKSPACE, params).first()
    if row is None:
        return None
    wrote(db)
    return _lease(db, row)


def lease_of(db: Session, token: str | None) -> Lease:
    """The caller's session's scalars, read (not kept): for saying why a write was refused."""
    if not token:
        raise Unauthorized("missing participant token")
    row = db.connection().execute(_LEASE_BY_TOKEN, {"b_token": token}).first()
    if row is None:
        raise Unauthorized("unknown participant token")
    return _lease(db, row)


def lock(db: Session, token: str | None) -> StudySession:
    """The caller's session, read afresh under a row lock in `db`'s write transaction.

    Every write to a session starts here, so two writes to one session (two tabs, a double
    click, a job finishing, the sweeper) run one after the other, each on what the other
    committed: Postgres holds the row (SELECT … FOR NO KEY UPDATE) until the commit; SQLite's
    write transactions begin IMMEDIATE, so the whole database is the lock. The lock ends at
    the first commit; a function that commits and then writes again must lock again.

    NO KEY UPDATE, not UPDATE: rows that point at the session (a finished job's event) are
    inserted by others meanwhile, and their foreign-key checks take KEY SHARE on this row,
    which FOR UPDATE would block (and, with a job row locked the other way round, deadlock).
    OF sessions: the experiment's row, joined for its config revision, is not locked (every
    session of the experiment would queue on it).

    The page's most frequent writes take the lock with `keep_lease` instead (no ORM object).
    """
    if not token:
        raise Unauthorized("missing participant token")
    session = _locked(db, _LOCK_BY_TOKEN, {"token": token})
    if session is None:
        raise Unauthorized("unknown participant token")
    return session


def _locked(db: Session, statement: Select[Any], params: dict[str, Any]) -> StudySession | None:
    row = db.execute(statement, params, execution_options={"populate_existing": True}).first()
    if row is None:
        return None
    return note_rev(db, row[0], row[1])


def lock_id(db: Session, session_id: int | None) -> StudySession | None:
    """As `lock`, by the session's id: for writers that are not the participant (a finished
    job, the experimenter, the lease sweeper)."""
    if session_id is None:
        return None
    return _locked(db, _LOCK_BY_ID, {"id": session_id})


def config_for(db: Session, session: StudySession | Lease) -> ExperimentConfig:
    """The session's experiment config, parsed once per revision in this process
    (`config.parsed`). The revision is the one read with the session (`by_token`, `lock`),
    or else read now; an experiment this database session has loaded itself (and may have
    changed) is parsed from that object."""
    loaded = db.identity_map.get(identity_key(Experiment, session.experiment_id))
    if isinstance(loaded, Experiment):
        return ExperimentConfig.model_validate(loaded.config)
    eid = session.experiment_id
    rev = db.info.get("config_revs", {}).get(eid)
    if rev is None:
        rev = columns(db, _CONFIG_REV, {"id": eid}).scalar()
        assert rev is not None
        db.info.setdefault("config_revs", {})[eid] = rev

    def load() -> tuple[int, dict[str, Any]]:
        row = columns(db, _CONFIG, {"id": eid}).one()
        return row.config_rev, row.config

    return parsed(eid, rev, load)


def context_for(session: StudySession, config: ExperimentConfig) -> Context:
    return context(session.seed, config.r, config.goals_per_generation)


def seconds_left(session: StudySession | Lease) -> float | None:
    if session.task_ends_at is None:
        return None
    return max(0.0, (session.task_ends_at - utcnow()).total_seconds())


def touch(session: StudySession) -> None:
    session.last_seen_at = utcnow()


# The session's active job (at most one): the ORM object here, its view's columns in `views`.
ACTIVE_JOB_OF_SESSION = and_(
    PlannerJob.session_id == bindparam("session_id"), PlannerJob.status.in_(ACTIVE_JOB)
)
_ACTIVE_JOB = select(PlannerJob).where(ACTIVE_JOB_OF_SESSION)


def active_job(db: Session, session: StudySession) -> PlannerJob | None:
    return db.scalars(_ACTIVE_JOB, {"session_id": session.id}).first()


def record_built(session: StudySession, ctx: Context, before: State, after: State) -> list[str]:
    new = [g for g in ctx.goals if g not in session.built and after.count(g) > before.count(g)]
    if new:
        session.built = [*session.built, *new]
    return new
