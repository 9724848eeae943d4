"""What the participant app is shown of a search job: its state, and once final the plan
found (or why none was), as the response models themselves (`search_jobs.view` builds them;
`natprog.api.responses.participant` re-exports them; issue 21 item 3)."""

from __future__ import annotations

from typing import Any, Literal

from pydantic import Field

from natprog.states import JobStatus
from natprog.study.view_model import ResponseModel


class PlanNodeView(ResponseModel):
    """A node of a plan tree: a goal, its hint, and the steps (actions or nodes) that made it."""

    goal: str
    hint: str
    steps: list[str | PlanNodeView]
    entry: int | None = None


class FailureExplanation(ResponseModel):
    """Why a failed or timed-out search found no plan, in the participant's terms
    (`natprog.planning.explain`)."""

    reason: Literal["cannot_make", "too_long", "timeout"] = Field(
        description="cannot_make: an ingredient of the goal is more than a plan's length away; "
        "too_long: the goal is; timeout: the time ran out."
    )
    message: str = Field(description="One or two sentences for the participant, saying so.")
    missing: list[str] = Field(
        description="The goal's ingredients (item names) the system cannot make yet."
    )
    make_first: list[str] = Field(
        description="Items one request can make now, on the way to the goal: make these first."
    )
    max_len: int = Field(description="The most steps one plan may have.")
    steps_needed: int | None = Field(
        description="At least this many steps would make the goal from the current inventory."
    )


class PlanResultView(ResponseModel):
    status: str = Field(description="The search's verdict: solved, failed, timeout, cancelled.")
    actions: list[str]
    tree: PlanNodeView | None
    stats: dict[str, Any] = Field(default={})
    explanation: FailureExplanation | None = Field(
        default=None, description="For failed and timed-out searches: why (null otherwise)."
    )


class JobView(ResponseModel):
    id: str
    status: JobStatus
    goal: str
    hint: str
    elapsed: float = Field(description="Seconds since submission (until it finished).")
    queued_seconds: float | None = Field(description="Seconds it waited for a worker.")
    cancel_requested: bool
    queue_position: int | None = Field(
        default=None,
        description="While queued: how many queued searches were submitted before this one "
        "(0: it starts next). Null otherwise.",
    )
    poll_after_ms: int | None = Field(
        default=None,
        description="When to poll again, in ms: 250 while running (or being cancelled); while "
        "queued 500 + 250 per search ahead, at most 2000. Null once final.",
    )
    result: PlanResultView | None = Field(default=None, description="Once final.")
    error: str | None = Field(default=None, description="Once final: why, for errors.")
