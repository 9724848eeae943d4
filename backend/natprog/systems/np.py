"""Natural Programming: a library of decompositions `(goal, hint) → [step…]`.

Execution is non-deterministic (each sub-problem is solved anew by the planner), so the
library is a multiset: the same decomposition learnt twice counts twice, and that count is
the frequency the inner proposer uses to prefer reusable decompositions.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

from natprog.craftlite import action_name, parse_action, require_craftable
from natprog.systems.steps import PlanNode, SubProblem, check_hint

NPStep = int | SubProblem
# What makes two decompositions the same for the inner proposer: their goal and their steps
# with sub-problems reduced to goals (the inner search ignores hints, as in the paper).
DecompositionKey = tuple[str, tuple[int | str, ...]]


@dataclass(frozen=True)
class Decomposition:
    goal: str
    hint: str
    steps: tuple[NPStep, ...]
    meta: dict[str, Any] = field(default_factory=dict, compare=False, hash=False)

    @property
    def key(self) -> DecompositionKey:
        return (self.goal, tuple(s.goal if isinstance(s, SubProblem) else s for s in self.steps))

    def to_json(self, index: int) -> dict[str, Any]:
        return {
            "id": index,
            "goal": self.goal,
            "hint": self.hint,
            "steps": [
                {"goal": s.goal, "hint": s.hint} if isinstance(s, SubProblem) else action_name(s)
                for s in self.steps
            ],
            "meta": self.meta,
        }

    @classmethod
    def from_json(cls, data: dict[str, Any]) -> Decomposition:
        steps: list[NPStep] = []
        for s in data["steps"]:
            if isinstance(s, dict):
                steps.append(SubProblem(require_craftable(str(s["goal"])), str(s.get("hint", ""))))
            else:
                steps.append(parse_action(str(s)))
        if not steps:
            raise ValueError("a decomposition needs at least one step")
        return cls(
            goal=require_craftable(str(data["goal"])),
            hint=str(data.get("hint", "")),
            steps=tuple(steps),
            meta=dict(data.get("meta") or {}),
        )


@dataclass(frozen=True)
class Candidate:
    """One distinct decomposition of a goal, with what the inner proposer scores it by."""

    steps: tuple[NPStep, ...]
    hint: str
    last: int  # library index of its newest occurrence
    count: int  # occurrences in the library
    entry: int  # the entry the steps are taken from (its newest occurrence)


class NPLibrary:
    """An append-only list of decompositions, indexed by goal for the inner proposer."""

    system = "np"

    def __init__(self, entries: list[Decomposition] | None = None) -> None:
        self.entries: list[Decomposition] = []
        self._by_goal: dict[str, dict[DecompositionKey, Candidate]] = {}
        for e in entries or []:
            self.add(e)

    def __len__(self) -> int:
        return len(self.entries)

    def add(self, entry: Decomposition) -> int:
        index = len(self.entries)
        self.entries.append(entry)
        group = self._by_goal.setdefault(entry.goal, {})
        old = group.get(entry.key)
        group[entry.key] = Candidate(
            steps=entry.steps,
            hint=entry.hint,
            last=index,
            count=1 if old is None else old.count + 1,
            entry=index,
        )
        return index

    def candidates(self, goal: str) -> list[Candidate]:
        """The distinct known decompositions of `goal`, oldest newest-occurrence first."""
        return sorted(self._by_goal.get(goal, {}).values(), key=lambda c: c.last)

    def goals(self) -> set[str]:
        return set(self._by_goal)

    def learn(self, tree: PlanNode, meta: dict[str, Any] | None = None) -> list[int]:
        """Add every height-2 subtree (a node and its children) of a successful search tree."""
        added = []
        for node in tree.nodes():
            steps = tuple(
                SubProblem(s.goal, s.hint) if isinstance(s, PlanNode) else s for s in node.steps
            )
            added.append(self.add(Decomposition(node.goal, node.hint, steps, dict(meta or {}))))
        return added

    def to_json(self) -> dict[str, Any]:
        return {
            "system": self.system,
            "entries": [e.to_json(i) for i, e in enumerate(self.entries)],
        }

    @classmethod
    def from_json(cls, data: dict[str, Any]) -> NPLibrary:
        return cls([Decomposition.from_json(e) for e in data.get("entries", [])])


def problem(goal: str, hint: str) -> SubProblem:
    """A checked search problem: a craftable goal and a non-empty hint of bounded length."""
    return SubProblem(require_craftable(goal), check_hint(hint))
