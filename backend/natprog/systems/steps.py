"""Steps of library entries and plan trees, shared by the three systems.

A primitive step is an action code (see `craftlite.state`); the other kinds are a
sub-problem (NP), a call of another program (DS) or of a macro (DP, by name).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import NamedTuple

from natprog.craftlite import action_name, parse_action, require_craftable

MAX_HINT_CHARS = 500


class SubProblem(NamedTuple):
    """An NP step `(goal, hint)`: solved anew, in the current state, at execution time."""

    goal: str
    hint: str


class Call(NamedTuple):
    """A DS step: run library program `program` (its index) exactly as it was found."""

    program: int


def check_hint(hint: str) -> str:
    hint = hint.strip()
    if not hint:
        raise ValueError("the hint is empty: say how the goal could be made")
    if len(hint) > MAX_HINT_CHARS:
        raise ValueError(f"the hint has {len(hint)} characters, at most {MAX_HINT_CHARS} allowed")
    return hint


@dataclass
class PlanNode:
    """A node of a plan tree: a goal, the hint it was asked with, and the steps that made it.

    `entry` names the library entry the steps came from (a DS program or an NP decomposition),
    None for a decomposition found by the top-level search.
    """

    goal: str
    hint: str
    steps: list[int | PlanNode] = field(default_factory=list)
    entry: int | None = None

    def actions(self) -> list[int]:
        out: list[int] = []
        stack: list[int | PlanNode] = [self]
        while stack:
            node = stack.pop()
            if isinstance(node, PlanNode):
                stack.extend(reversed(node.steps))
            else:
                out.append(node)
        return out

    def nodes(self) -> list[PlanNode]:
        """Every node, children before their parent (the order NP learns them in)."""
        out: list[PlanNode] = []
        for s in self.steps:
            if isinstance(s, PlanNode):
                out.extend(s.nodes())
        out.append(self)
        return out

    def to_json(self) -> dict[str, object]:
        data: dict[str, object] = {
            "goal": self.goal,
            "hint": self.hint,
            "steps": [
                s.to_json() if isinstance(s, PlanNode) else action_name(s) for s in self.steps
            ],
        }
        if self.entry is not None:
            data["entry"] = self.entry
        return data

    @classmethod
    def from_json(cls, data: dict[str, object]) -> PlanNode:
        steps_in = data.get("steps", [])
        if not isinstance(steps_in, list):
            raise ValueError("plan steps must be a list")
        steps: list[int | PlanNode] = [
            cls.from_json(s) if isinstance(s, dict) else parse_action(str(s)) for s in steps_in
        ]
        entry = data.get("entry")
        return cls(
            goal=require_craftable(str(data["goal"])),
            hint=str(data.get("hint", "")),
            steps=steps,
            entry=int(entry) if isinstance(entry, int) else None,
        )
