"""Direct Programming: named macros `name → [step…]`, a step an action or another macro.

No search: running expands names recursively and executes the actions atomically, so a
failing run leaves the state exactly as it was and says which step failed and why.
"""

from __future__ import annotations

from collections import Counter
from dataclasses import dataclass, field
from functools import lru_cache
from typing import Any

from natprog.craftlite import (
    ExecutionError,
    RecipeBook,
    State,
    action_name,
    is_action,
    parse_action,
    run,
)

# Parsing an action string is the cost of sizing a library: its few distinct actions are
# parsed once.
_is_action = lru_cache(maxsize=4096)(lambda step: is_action(step.strip()))
MAX_EXPANDED_ACTIONS = 10_000
MAX_NESTING = 20
MAX_NAME_CHARS = 64


class DPError(ValueError):
    """A macro or program that cannot be defined or expanded, with the reason."""


@dataclass(frozen=True)
class Macro:
    name: str
    steps: tuple[str, ...]
    meta: dict[str, Any] = field(default_factory=dict, compare=False, hash=False)


@dataclass(frozen=True)
class RunFailure:
    """Where an atomic run stopped: the top-level step, the action inside it, and why."""

    step: int  # index of the top-level step the failing action came from
    step_text: str
    action: int  # index of the failing action in the expanded sequence
    action_text: str
    reason: str

    def message(self) -> str:
        via = "" if self.step_text == self.action_text else f" ({self.action_text})"
        return f"step {self.step + 1} '{self.step_text}'{via} failed: {self.reason}"


@dataclass(frozen=True)
class RunResult:
    ok: bool
    state: State  # the new state on success, the unchanged one on failure
    actions: list[str]
    failure: RunFailure | None = None


def check_name(name: str) -> str:
    name = name.strip()
    if not name:
        raise DPError("a macro needs a name")
    if len(name) > MAX_NAME_CHARS:
        raise DPError(f"a macro name has at most {MAX_NAME_CHARS} characters")
    if is_action(name):
        raise DPError(f"{name!r} is a primitive action and cannot be redefined")
    return name


class DPLibrary:
    """Macros by name, in the order they were taught (which is what the library browser shows)."""

    system = "dp"

    def __init__(self, macros: list[Macro] | None = None) -> None:
        self.macros: dict[str, Macro] = {}
        # (expanded length, nesting depth) of each macro, each computed once: checking a
        # loaded library by expanding every macro took O(macros × actions), 0.8 s for 150
        # macros of 10 000 actions on every request of the chain.
        self._sizes: dict[str, tuple[int, int]] = {}
        for m in macros or []:
            if m.name in self.macros:
                raise DPError(f"macro {m.name!r} is defined twice")
            self.macros[m.name] = m
        for name in self.macros:
            self._size(name, ())  # reject cycles, unknown names and oversized macros on load

    def _size(self, name: str, path: tuple[str, ...]) -> tuple[int, int]:
        """(actions `name` expands to, macro levels it nests), with the limits `expand`
        applies; `path` is the chain of macros being sized, to find cycles."""
        known = self._sizes.get(name)
        if known is not None:
            return known
        if name in path:
            cycle = " → ".join((*path[path.index(name) :], name))
            raise DPError(f"macro cycle: {cycle}")
        macro = self.macros.get(name)
        if macro is None:
            raise DPError(f"unknown step {name!r}: not an action and no macro has that name")
        length, depth = 0, 0
        for step, times in Counter(s.strip() for s in macro.steps).items():
            if step not in self.macros and _is_action(step):  # no macro is named as an action
                length += times
            else:
                sub_length, sub_depth = self._size(step, (*path, name))
                length, depth = length + times * sub_length, max(depth, sub_depth)
        depth += 1
        if depth > MAX_NESTING:
            raise DPError(f"macros nest deeper than {MAX_NESTING} levels (via {name!r})")
        if length > MAX_EXPANDED_ACTIONS:
            raise DPError(f"the program expands to more than {MAX_EXPANDED_ACTIONS} actions")
        self._sizes[name] = (length, depth)
        return length, depth

    def expanded_length(self, steps: list[str]) -> int:
        """How many actions `steps` expand to, without expanding them."""
        total = 0
        for step in (s.strip() for s in steps):
            is_plain = step not in self.macros and _is_action(step)
            total += 1 if is_plain else self._size(step, ())[0]  # unknown names raise here
        return total

    def __len__(self) -> int:
        return len(self.macros)

    @property
    def entries(self) -> list[Macro]:
        return list(self.macros.values())

    def define(self, name: str, steps: list[str], meta: dict[str, Any] | None = None) -> Macro:
        """Teach a macro: a unique name and steps that are actions or existing macros."""
        name = check_name(name)
        if name in self.macros:
            raise DPError(
                f"a program named {name!r} already exists in the library: choose another name"
            )
        if not steps:
            raise DPError(f"macro {name!r} has no steps")
        if name in steps:
            raise DPError(f"macro {name!r} calls itself: that would never finish")
        self.expand(steps, inside=name)
        macro = Macro(name, tuple(s.strip() for s in steps), dict(meta or {}))
        self.macros[name] = macro
        return macro

    def expand(self, steps: list[str], inside: str | None = None) -> list[tuple[int, int]]:
        """`(top-level step index, action code)` for every action the steps expand to.

        `inside` names the macro these steps are the body of, so that its own level counts
        towards the nesting limit exactly as when it is run.
        """
        out: list[tuple[int, int]] = []

        def visit(step: str, top: int, path: tuple[str, ...]) -> None:
            step = step.strip()
            if is_action(step):
                out.append((top, parse_action(step)))
                if len(out) > MAX_EXPANDED_ACTIONS:
                    raise DPError(
                        f"the program expands to more than {MAX_EXPANDED_ACTIONS} actions"
                    )
                return
            if step in path:
                cycle = " → ".join((*path[path.index(step) :], step))
                raise DPError(f"macro cycle: {cycle}")
            if len(path) == MAX_NESTING:
                raise DPError(f"macros nest deeper than {MAX_NESTING} levels (via {path[0]!r})")
            macro = self.macros.get(step)
            if macro is None:
                raise DPError(f"unknown step {step!r}: not an action and no macro has that name")
            for s in macro.steps:
                visit(s, top, (*path, step))

        for i, s in enumerate(steps):
            visit(s, i, () if inside is None else (inside,))
        return out

    def run(self, book: RecipeBook, state: State, steps: list[str]) -> RunResult:
        """Expand and execute atomically (raises DPError for a program that cannot expand)."""
        expanded = self.expand(steps)
        codes = [c for _, c in expanded]
        names = [action_name(c) for c in codes]
        try:
            new_state = run(book, state, codes)
        except ExecutionError as err:
            top = expanded[err.index][0]
            failure = RunFailure(top, steps[top].strip(), err.index, err.action, err.reason)
            return RunResult(False, state, names, failure)
        return RunResult(True, new_state, names)

    def to_json(self) -> dict[str, Any]:
        return {
            "system": self.system,
            "macros": [
                {"name": m.name, "steps": list(m.steps), "meta": m.meta}
                for m in self.macros.values()
            ],
        }

    @classmethod
    def from_json(cls, data: dict[str, Any]) -> DPLibrary:
        macros = [
            Macro(
                check_name(str(m["name"])),
                tuple(str(s) for s in m["steps"]),
                dict(m.get("meta") or {}),
            )
            for m in data.get("macros", [])
        ]
        return cls(macros)
