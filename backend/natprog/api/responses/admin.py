"""What the experimenter API answers: experiments, the live grid, results, repairs, events."""

from __future__ import annotations

from datetime import datetime
from typing import Any, Literal

from pydantic import Field

from natprog.api.responses.common import ResponseModel
from natprog.states import Condition, ExperimentStatus, Phase, SessionStatus, SlotStatus
from natprog.study.experiments.slots import RepairInfo, SlotInfo

# The experiment, its grid and its results are the domain's own views (pattern: one field
# list, built where the values are): re-exported here with the API's other answers.
from natprog.study.experiments.views import ExperimentInfo as ExperimentInfo
from natprog.study.experiments.views import Grid as Grid
from natprog.study.experiments.views import Results as Results
from natprog.study.prolific_formats import participant_url


class ExperimentView(ExperimentInfo):
    participant_url: str = Field(description="The study link to give Prolific.")
    admin_url: str

    @classmethod
    def of(cls, info: ExperimentInfo, base: str) -> ExperimentView:
        """The experiment with its links on `base` (NATPROG_PUBLIC_URL, or the address this
        server is served on): the view is the domain's, every field of it, plus the links."""
        return cls(
            **dict(info),
            participant_url=participant_url(base, info.id),
            admin_url=f"{base}/admin/experiments/{info.id}",
        )


class Launched(ResponseModel):
    batches: list[int] = Field(description="Indices of the batches added.")
    status: ExperimentStatus


class SlotView(ResponseModel):
    id: int
    status: SlotStatus
    generation: int
    session_id: int | None

    @classmethod
    def of(cls, slot: SlotInfo) -> SlotView:
        return cls(
            id=slot.id, status=slot.status, generation=slot.generation, session_id=slot.session_id
        )


class Exclusion(ResponseModel):
    """A session excluded from approval and bonuses, and what Prolific is asked to do."""

    action: Literal["reject", "return"]
    sent: bool = Field(description="Prolific was asked: the exclusion can no longer change.")


class SessionBrief(ResponseModel):
    id: int
    status: SessionStatus
    phase: Phase
    condition: Condition
    generation: int
    built: list[str]
    submissions: int
    exclusion: Exclusion | None = Field(
        default=None, description="Set when the session is excluded (the console's Exclude)."
    )


class EventView(ResponseModel):
    id: int
    kind: str
    payload: dict[str, Any]
    server_time: datetime
    session_time: float | None = Field(description="Seconds since the task started.")


class SessionEvents(ResponseModel):
    session: SessionBrief
    events: list[EventView]


class PilotLink(ResponseModel):
    """A preview of the participant flow for the experimenter: takes no slot."""

    session_id: int
    token: str
    url: str = Field(description="Open in a browser to walk the participant flow.")
    condition: str
    generation: int
    chain_id: int


class RepairPlan(ResponseModel):
    """What rejecting a completed slot's session would do, before doing it."""

    slot_id: int
    generation: int
    session_id: int | None
    allowed: bool
    additions: int = Field(description="Library entries the session added to the chain.")
    explanation: str

    @classmethod
    def of(cls, plan: RepairInfo) -> RepairPlan:
        return cls(
            slot_id=plan.slot_id,
            generation=plan.generation,
            session_id=plan.session_id,
            allowed=plan.allowed,
            additions=plan.additions,
            explanation=plan.explanation,
        )


class ConfigUpdated(ResponseModel):
    id: str
    name: str
    status: str
    config: dict[str, Any]

    @classmethod
    def of(cls, info: ExperimentInfo) -> ConfigUpdated:
        """The config as stored: plain JSON (this answer's schema never named its fields)."""
        config = info.config.model_dump(mode="json")
        return cls(id=info.id, name=info.name, status=info.status, config=config)


class ParticipantLink(ResponseModel):
    """The study link and where its base comes from, with a warning when it is local only."""

    participant_url: str
    base_url: str
    source: str = Field(description="NATPROG_PUBLIC_URL, or the address the server serves on.")
    warning: str | None
