"""What the experimenter's side of the study shows: an experiment, its live grid and its
results, as the response models the API answers with (built here, so that mypy checks each
field where the value is made; `natprog.api.responses.admin` re-exports them)."""

from __future__ import annotations

from datetime import datetime

from pydantic import Field

from natprog.states import Condition, ExperimentStatus, Phase, SlotStatus
from natprog.study.config import ExperimentConfig
from natprog.study.view_model import ResponseModel


class ExperimentInfo(ResponseModel):
    id: str
    name: str
    status: ExperimentStatus
    created_at: datetime
    config: ExperimentConfig


class SlotCounts(ResponseModel):
    open: int
    leased: int
    completed: int


class GridSlot(ResponseModel):
    id: int
    generation: int
    status: SlotStatus
    session_id: int | None
    abandoned: int = Field(description="How many sessions in this slot were abandoned.")


class GridChain(ResponseModel):
    id: int
    batch: int
    condition: Condition
    rehearsal: bool = Field(description="A rehearsal (natprog rehearse) filled generations of it.")
    piloted: bool = Field(
        default=False, description="The experimenter piloted it: a pilot session played it."
    )
    slots: list[GridSlot]


class ActiveParticipant(ResponseModel):
    session_id: int
    prolific_pid: str
    chain_id: int
    generation: int
    condition: Condition
    phase: Phase
    built: int
    seconds_left: float | None
    last_seen_seconds: float


class Grid(ResponseModel):
    """Chains × generations with slot states, and who is active now."""

    experiment: ExperimentInfo
    counts: SlotCounts
    chains: list[GridChain]
    active: list[ActiveParticipant]


class ResultSession(ResponseModel):
    session_id: int
    condition: Condition
    chain: str
    generation: int
    items_built: int
    submissions: int
    library_size: int


class SummaryRow(ResponseModel):
    """Mean goals built with a bootstrap CI, by condition (and generation)."""

    condition: Condition
    n: int
    mean: float | None
    ci_low: float | None
    ci_high: float | None


class GenerationRow(SummaryRow):
    generation: int


class CoefRow(ResponseModel):
    term: str
    model: str
    estimate: float | None
    ci_low: float | None
    ci_high: float | None
    p: float | None
    n: int | None = Field(default=None, description="Sessions the estimate rests on.")
    n_chains: int | None = Field(default=None, description="Chains those sessions are in.")


class TrendRow(CoefRow):
    condition: Condition


class EffortRow(CoefRow):
    effort: str


class Results(ResponseModel):
    """The paper's analyses on the sessions completed so far."""

    n_sessions: int
    sessions: list[ResultSession]
    by_condition: list[SummaryRow]
    by_generation: list[GenerationRow]
    trends: list[TrendRow]
    effort: list[EffortRow]
    trends_error: str | None = Field(default=None, description="Why trends are missing.")
    effort_error: str | None = Field(default=None, description="Why effort rows are missing.")


class RehearsalCleaned(ResponseModel):
    """What removing a draft's rehearsal deleted."""

    sessions: int
    participants: int
    events: int
    library_entries: int
    planner_jobs: int
