"""What the participant API answers: the entry, the session view, DP runs, search jobs.

The session view and the job view (with their parts) are built by the domain, where the facts
are (`natprog.study.sessions.view_models`, `natprog.study.searches.view_models`): they are
re-exported here under the names the routes and the OpenAPI schema use. What only a route
builds (the entry, a heartbeat, a save's acknowledgement) is defined here."""

from __future__ import annotations

from typing import Annotated, Literal

from pydantic import Field

from natprog.api.responses.common import ResponseModel
from natprog.states import EntryKind, ExperimentStatus, Phase
from natprog.study.searches.view_models import (
    FailureExplanation,
    JobView,
    PlanNodeView,
    PlanResultView,
)
from natprog.study.sessions.view_models import (
    ActiveJobRef,
    CallStep,
    ComprehensionItem,
    ComprehensionResult,
    DPFailure,
    DPMacroView,
    DPRunResponse,
    DPTeachResponse,
    DSProgramView,
    GoalView,
    LibraryItem,
    LibraryItemBase,
    NPDecompositionView,
    SessionView,
    SubProblemStep,
    TaughtMacro,
    TutorialProgress,
)

__all__ = [
    "ActiveJobRef",
    "CallStep",
    "ComprehensionItem",
    "ComprehensionResult",
    "DPFailure",
    "DPMacroView",
    "DPRunResponse",
    "DPTeachResponse",
    "DSProgramView",
    "EnterResponse",
    "EnteredSession",
    "FailureExplanation",
    "GoalView",
    "Heartbeat",
    "JobView",
    "LibraryItem",
    "LibraryItemBase",
    "NPDecompositionView",
    "NotEntered",
    "PlanNodeView",
    "PlanResultView",
    "PublicInfo",
    "SessionEnded",
    "SessionView",
    "SubProblemStep",
    "SuggestedGoal",
    "TaughtMacro",
    "TutorialProgress",
    "WorkspaceSaved",
]


class PublicInfo(ResponseModel):
    """What the entry page may show before a participant has a session."""

    id: str
    status: ExperimentStatus
    session_minutes: float
    bonus_per_goal: float
    currency: str = Field(default="GBP", description="GBP or USD: what bonuses are paid in.")
    goals_per_generation: int


class EnteredSession(ResponseModel):
    """A session to work in (new, or resumed with the same Prolific PID)."""

    status: Literal[EntryKind.SESSION]
    message: str
    token: str
    session_id: int
    resumed: bool


class NotEntered(ResponseModel):
    """No session now: `wait` (retry after `retry_after` s), or no place / expired, with the
    completion code to return to Prolific with."""

    status: Literal[EntryKind.WAIT, EntryKind.NO_PLACE, EntryKind.EXPIRED]
    message: str
    retry_after: int | None = None
    completion_code: str | None = None
    redirect_url: str | None = None


EnterResponse = Annotated[EnteredSession | NotEntered, Field(discriminator="status")]


class SuggestedGoal(ResponseModel):
    goal: str
    hint: str


class WorkspaceSaved(ResponseModel):
    """The saved revision, and what a heartbeat says: a save keeps the lease as a heartbeat
    does, so the page skips its next heartbeat after one."""

    workspace_rev: int
    seconds_left: float | None
    phase: Phase


class Heartbeat(ResponseModel):
    ok: bool
    seconds_left: float | None
    phase: Phase
    workspace_rev: int


class SessionEnded(ResponseModel):
    """A session that has just ended early, with the code the participant takes to Prolific."""

    status: str
    end_reason: str | None
    ended_message: str | None
    completion_code: str | None
    redirect_url: str | None
