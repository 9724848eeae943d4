"""Response models of the Prolific endpoints (console and webhook)."""

from __future__ import annotations

from decimal import Decimal

from pydantic import Field

from natprog.api.responses.common import ResponseModel

# What the console shows of a study, a sync and a pay run are the domain's own views
# (natprog.prolific.views builds them): re-exported with the other answers.
from natprog.prolific.views import PayReport as PayReport
from natprog.prolific.views import ProlificStatus as ProlificStatus
from natprog.prolific.views import SyncResult as SyncResult
from natprog.prolific.webhook import HookResult as HookResult


class ProlificPricing(ResponseModel):
    """Prolific's minimums for the server's currency, for forms with no experiment yet."""

    currency: str = Field(description="GBP or USD (NATPROG_PROLIFIC_CURRENCY).")
    minimum_hourly: Decimal = Field(
        description="Prolific's minimum reward per hour, on the estimated time."
    )
    minimum_screen_out: Decimal = Field(description="Prolific's least fixed screen-out payment.")


class Approved(ResponseModel):
    approved: int = Field(
        description="Submissions Prolific was asked to approve (those it shows awaiting "
        "review); a later sync confirms them."
    )


class Excluded(ResponseModel):
    session_id: int
    excluded: bool
