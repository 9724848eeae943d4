"""Response models of the study-flow endpoints: declining consent, the comprehension check,
pilot links, chain repair plans and config edits (issue 10)."""

from __future__ import annotations

from typing import Any

from pydantic import Field

from natprog.api.responses.common import ResponseModel


class SessionEnded(ResponseModel):
    """A session that has just ended early, with the code the participant takes to Prolific."""

    status: str
    end_reason: str | None
    ended_message: str | None
    completion_code: str | None
    redirect_url: str | None


class ComprehensionResult(ResponseModel):
    passed: bool
    wrong: list[str] = Field(description="Ids of the questions answered wrongly.")
    attempts_left: int
    screened_out: bool = Field(description="True: no attempts left, the session has ended.")
    completion_code: str | None = Field(default=None, description="Once screened out.")
    redirect_url: str | None = None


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


class ConfigUpdated(ResponseModel):
    id: str
    name: str
    status: str
    config: dict[str, Any]


class ParticipantLink(ResponseModel):
    """The study link and where its base comes from, with a warning when it is local only."""

    participant_url: str
    base_url: str
    source: str = Field(description="NATPROG_PUBLIC_URL, or the address the server serves on.")
    warning: str | None
