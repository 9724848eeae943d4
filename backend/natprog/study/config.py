"""An experiment's settings (DESIGN.md §6), validated once when the experiment is created."""

from __future__ import annotations

import secrets
from typing import Literal

from pydantic import BaseModel, ConfigDict, Field, field_validator, model_validator

from natprog.craftlite import LEAF_ITEMS

Condition = Literal["dp", "ds", "np"]


class Question(BaseModel):
    model_config = ConfigDict(extra="forbid")

    id: str = Field(pattern=r"^[a-z0-9_]{1,40}$")
    text: str = Field(min_length=1, max_length=500)
    kind: Literal["likert", "text"] = "text"


DEFAULT_QUESTIONS = [
    Question(
        id="difficulty",
        text="How difficult was the task? (1 = very easy, 7 = very hard)",
        kind="likert",
    ),
    Question(id="strategy", text="Briefly, how did you decide what to ask the system for?"),
    Question(id="comments", text="Anything else you would like to tell us?"),
]


def _code() -> str:
    return secrets.token_hex(4).upper()


class ExperimentConfig(BaseModel):
    """Everything that defines an experiment; stored with it as JSON."""

    model_config = ConfigDict(extra="forbid")

    name: str = Field(default="CraftLite study", min_length=1, max_length=200)
    conditions: list[Condition] = Field(default_factory=lambda: ["dp", "ds", "np"], min_length=1)
    generations: int = Field(default=12, ge=1, le=100)
    session_minutes: float = Field(default=10.0, gt=0, le=120)
    solver_timeout: float = Field(default=30.0, gt=0, le=300)
    r: float = Field(default=0.5, ge=0.0, le=1.0)
    goals_per_generation: int = Field(default=6, ge=1, le=len(LEAF_ITEMS))
    bonus_per_goal: float = Field(default=0.40, ge=0, le=100)
    base_seed: int = Field(default=0, ge=0, le=1_000_000)
    proposer: Literal["distance", "naive"] = "distance"
    max_len: int = Field(default=5, ge=1, le=8)
    grace_minutes: float = Field(default=5.0, ge=0, le=120)
    completion_code: str = Field(default_factory=_code, pattern=r"^[A-Za-z0-9]{4,32}$")
    no_place_code: str = Field(default_factory=_code, pattern=r"^[A-Za-z0-9]{4,32}$")
    questions: list[Question] = Field(default_factory=lambda: list(DEFAULT_QUESTIONS))

    @field_validator("conditions")
    @classmethod
    def _distinct(cls, value: list[str]) -> list[str]:
        if len(set(value)) != len(value):
            raise ValueError("each condition may appear once")
        return value

    @model_validator(mode="after")
    def _codes_differ(self) -> ExperimentConfig:
        if self.completion_code == self.no_place_code:
            raise ValueError("completion_code and no_place_code must differ")
        return self

    @property
    def session_seconds(self) -> float:
        return self.session_minutes * 60.0

    @property
    def lease_seconds(self) -> float:
        """Inactivity after which a lease expires: the session's length plus the grace."""
        return (self.session_minutes + self.grace_minutes) * 60.0
