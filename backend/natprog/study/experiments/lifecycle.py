"""Creating, launching and watching experiments."""

from __future__ import annotations

import secrets
from collections import Counter
from collections.abc import Sequence

from sqlalchemy import func, select
from sqlalchemy.orm import Session

from natprog.craftlite import generation_seed
from natprog.db.models import Batch, Chain, Experiment, Participant, Slot, StudySession, utcnow
from natprog.states import ExperimentStatus, SessionStatus, SlotStatus
from natprog.study import events
from natprog.study.config import ExperimentConfig, parsed
from natprog.study.errors import Conflict, Invalid, NotFound
from natprog.study.experiments import rehearsal
from natprog.study.experiments.views import (
    ActiveParticipant,
    ExperimentInfo,
    Grid,
    GridChain,
    GridSlot,
    SlotCounts,
)

# What the chains and slots of a batch were made from.
CHAIN_FIELDS = ("conditions", "generations", "base_seed", "r", "goals_per_generation")
STATUSES = tuple(ExperimentStatus)
TRANSITIONS = {
    ExperimentStatus.LIVE: {ExperimentStatus.DRAFT, ExperimentStatus.PAUSED},
    ExperimentStatus.PAUSED: {ExperimentStatus.LIVE},
    ExperimentStatus.FINISHED: {
        ExperimentStatus.DRAFT,
        ExperimentStatus.LIVE,
        ExperimentStatus.PAUSED,
    },
}


def config_of(experiment: Experiment) -> ExperimentConfig:
    return ExperimentConfig.model_validate(experiment.config)


def get(db: Session, experiment_id: str) -> Experiment:
    experiment = db.get(Experiment, experiment_id)
    if experiment is None:
        raise NotFound(f"no experiment {experiment_id!r}")
    return experiment


def get_with_config(db: Session, experiment_id: str) -> tuple[Experiment, ExperimentConfig]:
    """The experiment and its config, parsed once per revision in this process
    (`config.parsed`): the entry page asks for it as every newcomer arrives, and validating
    the whole config each time cost more than reading it."""
    experiment = get(db, experiment_id)
    stored = (experiment.config_rev, experiment.config)
    return experiment, parsed(experiment.id, experiment.config_rev, lambda: stored)


def create(db: Session, config: ExperimentConfig) -> Experiment:
    experiment = Experiment(
        id=secrets.token_hex(5),
        name=config.name,
        config=config.model_dump(mode="json"),
        status=ExperimentStatus.DRAFT,
        created_at=utcnow(),
    )
    db.add(experiment)
    db.flush()
    events.log(db, experiment.id, "experiment_created", {"config": experiment.config})
    return experiment


def update_config(db: Session, experiment: Experiment, config: ExperimentConfig) -> Experiment:
    """Replace the config of a draft (before launch). Once batches exist, what shaped their
    chains (conditions, generations, seeds, goals) is fixed; texts, codes and deadlines
    may still change until it goes live."""
    if experiment.status != ExperimentStatus.DRAFT:
        raise Conflict(f"the experiment is {experiment.status}: its config can no longer change")
    if db.scalar(select(func.count(Batch.id)).where(Batch.experiment_id == experiment.id)):
        old = config_of(experiment)
        for field in CHAIN_FIELDS:
            if getattr(old, field) != getattr(config, field):
                raise Conflict(f"batches were added: {field} can no longer change")
    experiment.name = config.name
    experiment.config = config.model_dump(mode="json")
    events.log(db, experiment.id, "config_updated", {"config": experiment.config})
    return experiment


def launch(
    db: Session,
    experiment: Experiment,
    batches: int,
    conditions: Sequence[str] | None = None,
    live: bool = True,
) -> list[Batch]:
    """Add `batches` batches (one chain per condition, seed-matched) and make it live.

    `conditions` gives these batches a condition set of their own, a subset of the
    experiment's (the paper ran 6 batches of DP/DS/NP and 6 of DS/NP); `live=False` keeps a
    draft a draft, so it can be piloted before anyone is recruited."""
    if experiment.status == ExperimentStatus.FINISHED:
        raise Conflict("the experiment is finished: no batches can be added")
    if not 1 <= batches <= 100:
        raise Conflict("launch between 1 and 100 batches at a time")
    config = config_of(experiment)
    chosen = list(config.conditions) if conditions is None else list(conditions)
    if not chosen or len(set(chosen)) != len(chosen):
        raise Invalid("a batch needs one or more distinct conditions")
    outside = [c for c in chosen if c not in config.conditions]
    if outside:
        raise Invalid(
            f"condition {outside[0]!r} is not one of this experiment's "
            f"({', '.join(config.conditions)})"
        )
    first = (
        db.scalar(select(func.max(Batch.index)).where(Batch.experiment_id == experiment.id)) or 0
    ) + 1
    now = utcnow()
    created = []
    for index in range(first, first + batches):
        batch = Batch(experiment_id=experiment.id, index=index, created_at=now)
        db.add(batch)
        db.flush()
        for condition in chosen:
            chain = Chain(experiment_id=experiment.id, batch_id=batch.id, condition=condition)
            db.add(chain)
            db.flush()
            for g in range(1, config.generations + 1):
                seed = generation_seed(config.base_seed, index, g)
                db.add(
                    Slot(
                        chain_id=chain.id,
                        experiment_id=experiment.id,
                        generation=g,
                        seed=seed,
                        status=SlotStatus.OPEN,
                    )
                )
        created.append(batch)
    if experiment.status == ExperimentStatus.PAUSED or (
        experiment.status == ExperimentStatus.DRAFT and live
    ):
        rehearsal.refuse_going_live(db, experiment)
        experiment.status = ExperimentStatus.LIVE
    events.log(
        db,
        experiment.id,
        "batches_launched",
        {"batches": [b.index for b in created], "conditions": chosen, "live": live},
    )
    return created


def set_status(db: Session, experiment: Experiment, status: str | ExperimentStatus) -> Experiment:
    if status not in TRANSITIONS:
        raise Conflict(f"unknown status {status!r}")
    status = ExperimentStatus(status)
    if experiment.status not in TRANSITIONS[status]:
        raise Conflict(f"an experiment that is {experiment.status} cannot become {status}")
    if status == ExperimentStatus.LIVE and not db.scalar(
        select(func.count(Batch.id)).where(Batch.experiment_id == experiment.id)
    ):
        raise Conflict("launch at least one batch before going live")
    if status == ExperimentStatus.LIVE:
        rehearsal.refuse_going_live(db, experiment)
    previous, experiment.status = experiment.status, status
    events.log(db, experiment.id, "experiment_status", {"from": previous, "to": status})
    return experiment


def status_grid(db: Session, experiment: Experiment) -> Grid:
    """Chains × generations with slot states, and who is active now."""
    chains = db.scalars(
        select(Chain).where(Chain.experiment_id == experiment.id).order_by(Chain.batch_id, Chain.id)
    ).all()
    slots = db.scalars(select(Slot).where(Slot.experiment_id == experiment.id)).all()
    by_chain: dict[int, list[Slot]] = {}
    for slot in slots:
        by_chain.setdefault(slot.chain_id, []).append(slot)
    batch_index = {
        b.id: b.index for b in db.scalars(select(Batch).where(Batch.experiment_id == experiment.id))
    }
    active = db.execute(
        select(StudySession, Participant.prolific_pid)
        .join(Participant, Participant.id == StudySession.participant_id)
        .where(
            StudySession.experiment_id == experiment.id,
            StudySession.status == SessionStatus.ACTIVE,
            StudySession.pilot.is_(False),
        )
        .order_by(StudySession.id)
    ).all()
    piloted = set(
        db.scalars(
            select(StudySession.chain_id)
            .where(StudySession.experiment_id == experiment.id, StudySession.pilot.is_(True))
            .distinct()
        )
    )
    now = utcnow()
    counts = Counter(slot.status for slot in slots)
    return Grid(
        experiment=summary(experiment),
        counts=SlotCounts(
            open=counts[SlotStatus.OPEN],
            leased=counts[SlotStatus.LEASED],
            completed=counts[SlotStatus.COMPLETED],
        ),
        chains=[
            GridChain(
                id=c.id,
                batch=batch_index[c.batch_id],
                condition=c.condition,
                rehearsal=c.rehearsal,
                piloted=c.id in piloted,
                slots=[
                    GridSlot(
                        id=s.id,
                        generation=s.generation,
                        status=s.status,
                        session_id=s.session_id,
                        abandoned=s.abandoned_count,
                    )
                    for s in sorted(by_chain.get(c.id, []), key=lambda s: s.generation)
                ],
            )
            for c in chains
        ],
        active=[
            ActiveParticipant(
                session_id=s.id,
                prolific_pid=pid,
                chain_id=s.chain_id,
                generation=s.generation,
                condition=s.condition,
                phase=s.phase,
                built=len(s.built),
                seconds_left=None
                if s.task_ends_at is None
                else max(0.0, round((s.task_ends_at - now).total_seconds(), 1)),
                last_seen_seconds=round((now - s.last_seen_at).total_seconds(), 1),
            )
            for s, pid in active
        ],
    )


def summary(experiment: Experiment) -> ExperimentInfo:
    """Every field of the view is the row's column of the same name (the config validated as
    `config_of` does), so it is read from the row's attributes."""
    return ExperimentInfo.model_validate(experiment, from_attributes=True)
