"""Response models of the rehearsal endpoints (`natprog rehearse`, issue 23)."""

from __future__ import annotations

from pydantic import Field

from natprog.api.responses.common import ResponseModel

# What removing a rehearsal deleted is the domain's own count (study/experiments/rehearsal.py).
from natprog.study.experiments.views import RehearsalCleaned as RehearsalCleaned


class RehearsalSeat(ResponseModel):
    """A simulated participant's place: a session in the next open slot, or why not."""

    status: str = Field(
        description="session; wait (every open chain's next generation is taken, ask again); "
        "done (every chain asked for is complete)."
    )
    session_id: int | None = None
    token: str | None = Field(default=None, description="The participant token of the session.")
    condition: str | None = None
    generation: int | None = None
    chain_id: int | None = None
    seed: int | None = None
    retry_after: int | None = Field(default=None, description="Seconds to wait (status wait).")


class RehearsalStopped(ResponseModel):
    stopped: int = Field(description="Active rehearsal sessions abandoned (slots reopened).")
