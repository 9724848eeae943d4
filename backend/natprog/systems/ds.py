"""Direct Synthesis: a library of deterministic programs `(goal, hint) → [f1…fk]`.

Each `fi` is an action or a call of an earlier program, so a program always flattens to the
same action sequence: run under another recipe book, it does the same thing and often fails.
That brittleness is what the study measures.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

from natprog.craftlite import action_name, parse_action, require_craftable
from natprog.systems.steps import Call, PlanNode

DSStep = int | Call


@dataclass(frozen=True)
class Program:
    goal: str
    hint: str
    steps: tuple[DSStep, ...]
    meta: dict[str, Any] = field(default_factory=dict, compare=False, hash=False)

    def to_json(self, index: int) -> dict[str, Any]:
        return {
            "id": index,
            "goal": self.goal,
            "hint": self.hint,
            "steps": [
                {"call": s.program} if isinstance(s, Call) else action_name(s) for s in self.steps
            ],
            "meta": self.meta,
        }


class DSLibrary:
    """An append-only list of programs; a program may only call programs before it."""

    system = "ds"

    def __init__(self, entries: list[Program] | None = None) -> None:
        self.entries: list[Program] = []
        self._flat: list[tuple[int, ...]] = []
        for e in entries or []:
            self.add(e)

    def __len__(self) -> int:
        return len(self.entries)

    def add(self, program: Program) -> int:
        index = len(self.entries)
        flat: list[int] = []
        for s in program.steps:
            if isinstance(s, Call):
                if not 0 <= s.program < index:
                    raise ValueError(
                        f"program {index} calls program {s.program}, which is not defined before it"
                    )
                flat.extend(self._flat[s.program])
            else:
                flat.append(s)
        if not flat:
            raise ValueError("a program needs at least one step")
        self.entries.append(program)
        self._flat.append(tuple(flat))
        return index

    def flattened(self, index: int) -> tuple[int, ...]:
        return self._flat[index]

    def tree(self, index: int) -> PlanNode:
        """The program as a plan tree, calls expanded (what the participant is shown)."""
        p = self.entries[index]
        steps: list[int | PlanNode] = [
            self.tree(s.program) if isinstance(s, Call) else s for s in p.steps
        ]
        return PlanNode(p.goal, p.hint, steps, entry=index)

    def learn(self, tree: PlanNode, meta: dict[str, Any] | None = None) -> list[int]:
        """Add the program found by a search: its top-level steps, sub-programs as calls."""
        steps = tuple(
            Call(s.entry) if isinstance(s, PlanNode) and s.entry is not None else s
            for s in tree.steps
        )
        if any(isinstance(s, PlanNode) for s in steps):
            raise ValueError("a DS plan may only contain actions and library programs")
        return [self.add(Program(tree.goal, tree.hint, steps, dict(meta or {})))]  # type: ignore[arg-type]

    def to_json(self) -> dict[str, Any]:
        return {
            "system": self.system,
            "entries": [e.to_json(i) for i, e in enumerate(self.entries)],
        }

    @classmethod
    def from_json(cls, data: dict[str, Any]) -> DSLibrary:
        lib = cls()
        for i, e in enumerate(data.get("entries", [])):
            steps: list[DSStep] = []
            for s in e["steps"]:
                if isinstance(s, dict):
                    steps.append(Call(int(s["call"])))
                else:
                    steps.append(parse_action(str(s)))
            try:
                lib.add(
                    Program(
                        goal=require_craftable(str(e["goal"])),
                        hint=str(e.get("hint", "")),
                        steps=tuple(steps),
                        meta=dict(e.get("meta") or {}),
                    )
                )
            except ValueError as err:
                raise ValueError(f"entry {i}: {err}") from None
        return lib
