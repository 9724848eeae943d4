"""What the participant app is shown of its session: the session view and its parts, a DP
run's and a Teach's result, the comprehension check's verdict. They are the response models
themselves, built here with keywords where the domain has the facts (`views.view`,
`dp.dp_run`, `phases.check_comprehension`), so the pydantic mypy plugin checks every field
where its value is made; `natprog.api.responses.participant` re-exports them (issue 21 item 3).
"""

from __future__ import annotations

from datetime import datetime
from typing import Any

from pydantic import Field

from natprog.states import Condition, JobStatus, Phase
from natprog.states import SessionStatus as SessionState
from natprog.study.config import Question
from natprog.study.view_model import ResponseModel


class GoalView(ResponseModel):
    item: str
    built: bool


class LibraryItemBase(ResponseModel):
    id: int = Field(description="Database id of the entry.")
    position: int = Field(description="Position in the chain's library (DS calls use it).")
    generation: int
    mine: bool = Field(description="Added by this session.")


class DPMacroView(LibraryItemBase):
    """DP: a named macro; a step is an action or another macro's name."""

    name: str
    steps: list[str]


class CallStep(ResponseModel):
    call: int = Field(description="Position of an earlier DS program.")


class DSProgramView(LibraryItemBase):
    """DS: a deterministic program; a step is an action or a call of an earlier program."""

    goal: str
    hint: str
    steps: list[str | CallStep]


class SubProblemStep(ResponseModel):
    goal: str
    hint: str


class NPDecompositionView(LibraryItemBase):
    """NP: a decomposition; a step is an action or a sub-problem solved anew at run time."""

    goal: str
    hint: str
    steps: list[str | SubProblemStep]


LibraryItem = DPMacroView | DSProgramView | NPDecompositionView


class ActiveJobRef(ResponseModel):
    id: str
    status: JobStatus
    goal: str


class ComprehensionItem(ResponseModel):
    """A comprehension-check question as the participant sees it (without its answer)."""

    id: str
    text: str
    options: list[str]


class TutorialProgress(ResponseModel):
    """How far the participant has come through the instructions: a refresh resumes there."""

    step: int = Field(ge=0, description="The tutorial step shown (0 = the first).")
    checking: bool = Field(description="True: the comprehension check is shown.")


class SessionView(ResponseModel):
    """Everything the participant app shows, from the server's point of view."""

    session_id: int
    status: SessionState
    phase: Phase
    mode: Condition
    generation: int
    goals: list[GoalView]
    score: int
    inventory: dict[str, int] = Field(description="Crafted items held (raw materials unlisted).")
    slots: list[str] = Field(description="The 0–2 items in the input slots.")
    seconds_left: float | None
    session_seconds: float
    task_ends_at: datetime | None
    recipe_book: dict[str, list[str]] = Field(description="`{item: [in1, in2]}`.")
    library: list[LibraryItem]
    library_size: int = Field(
        description="Unique successful interactions in the library (the paper's library "
        "size; `library` lists every entry, repeats included)."
    )
    job: ActiveJobRef | None
    submissions: int
    questions: list[Question]
    bonus_per_goal: float
    currency: str = Field(
        default="GBP", description="GBP or USD (NATPROG_PROLIFIC_CURRENCY): bonuses are paid in it."
    )
    solver_timeout: float
    workspace: dict[str, Any] | None
    workspace_rev: int
    completion_code: str | None = Field(default=None, description="Once done or abandoned.")
    redirect_url: str | None = Field(default=None, description="Prolific's completion URL.")
    # The experimenter's study texts and comprehension check (`views.study_text`).
    consent_text: str = ""
    ethics_reference: str = ""
    contact: str = ""
    data_retention: str = ""
    instructions_text: str = ""
    comprehension: list[ComprehensionItem] = Field(default=[])
    comprehension_attempts: int = 0
    # Where the session stands (`views.phase_view`).
    end_reason: str | None = Field(default=None, description="Why an abandoned session ended.")
    ended_message: str | None = None
    deadline_at: datetime | None = None
    deadline_phase: str | None = Field(
        default=None, description="The phase the deadline bounds, or `absolute`."
    )
    deadline_seconds: float | None = None
    comprehension_passed: bool = True
    comprehension_attempts_left: int = 0
    pilot: bool = False
    time_up: bool = Field(default=False, description="The task ended because its time ran out.")
    tutorial_progress: TutorialProgress | None = Field(
        default=None,
        description="In the instructions phase: the step (or the comprehension check) last "
        "shown, saved by POST /api/session/progress; None before any or after the phase.",
    )


class DPFailure(ResponseModel):
    step: int
    step_text: str
    action: int
    action_text: str
    reason: str
    message: str


# What a DP run did, as `dp.dp_run` returns it (a comment, not a docstring: the docstring
# would become DPRunResponse's description too); the route adds the session's view.
class DPRunResult(ResponseModel):
    ok: bool
    actions: list[str]
    failure: DPFailure | None
    built: list[str]


class DPRunResponse(DPRunResult):
    session: SessionView


class TaughtMacro(ResponseModel):
    name: str
    steps: list[str]
    id: int


class DPTeachResponse(ResponseModel):
    macro: TaughtMacro
    session: SessionView


class ComprehensionResult(ResponseModel):
    passed: bool
    wrong: list[str] = Field(description="Ids of the questions answered wrongly.")
    attempts_left: int
    screened_out: bool = Field(description="True: no attempts left, the session has ended.")
    completion_code: str | None = Field(default=None, description="Once screened out.")
    redirect_url: str | None = None
