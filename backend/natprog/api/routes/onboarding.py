"""The participant's steps between entry and the task (issue 10): declining consent, which
ends the session, the tutorial's saved progress, and the comprehension check."""

from __future__ import annotations

from fastapi import APIRouter
from pydantic import Field
from sqlalchemy.orm import Session

from natprog.api.deps import CallerDep
from natprog.api.responses.common import PARTICIPANT_AUTH, errors
from natprog.api.responses.participant import ComprehensionResult, SessionEnded, TutorialProgress
from natprog.api.schemas import Body
from natprog.db.models import StudySession
from natprog.study.prolific_formats import completion_url
from natprog.study.sessions import access, ending, phases

router = APIRouter(tags=["participant"])


class ComprehensionBody(Body):
    answers: dict[str, int] = Field(max_length=20, description="Question id → option index.")


class ProgressBody(Body):
    step: int = Field(ge=0, le=50, description="The tutorial step shown (0 = the first).")
    checking: bool = Field(default=False, description="The comprehension check is shown.")


def _ended(db: Session, session: StudySession) -> SessionEnded:
    code = ending.end_code(session, access.config_for(db, session))
    return SessionEnded(
        status=session.status,
        end_reason=session.end_reason,
        ended_message=ending.ENDED.get(session.end_reason or ""),
        completion_code=code,
        redirect_url=completion_url(code) if code else None,
    )


@router.post(
    "/api/session/decline",
    response_model=SessionEnded,
    responses=errors(401, 409, 422),
    openapi_extra=PARTICIPANT_AUTH,
)
async def decline(caller: CallerDep) -> SessionEnded:
    """Not consenting ends the session at once; the slot goes to the next person."""
    return await caller.write(lambda db, s: _ended(db, phases.decline(db, s)))


@router.post(
    "/api/session/progress",
    response_model=TutorialProgress,
    responses=errors(401, 409, 422),
    openapi_extra=PARTICIPANT_AUTH,
)
async def progress(body: ProgressBody, caller: CallerDep) -> TutorialProgress:
    """Where the participant is in the instructions, saved before it is acknowledged, so
    that a refresh resumes at that step (or at the comprehension check); the phase's
    deadline does not move."""
    return await caller.write(lambda db, s: phases.save_progress(db, s, body.step, body.checking))


@router.post(
    "/api/session/comprehension",
    response_model=ComprehensionResult,
    responses=errors(401, 409, 422),
    openapi_extra=PARTICIPANT_AUTH,
)
async def comprehension(body: ComprehensionBody, caller: CallerDep) -> ComprehensionResult:
    def work(db: Session, session: StudySession) -> ComprehensionResult:
        result = phases.check_comprehension(db, session, body.answers)
        if result.screened_out:
            ended = _ended(db, session)
            result.completion_code, result.redirect_url = ended.completion_code, ended.redirect_url
        return result

    return await caller.write(work)
