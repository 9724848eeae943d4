"""The planner behind DS and NP: depth-first search over the outer beam, with backtracking
into alternative NP decompositions.

It finds the same first plan as the paper's literal enumeration (`baseline.py`) — sequences of
length 1, 2, … in beam order, each NP sub-problem expanded depth-first in inner-propose order —
but shares work between candidates:

- prefix sharing: candidates are the paths of one search tree, so a common prefix is executed
  once, and a prefix is abandoned at its first failing action;
- memoised sub-problems: the ways to solve `(goal, state, call stack)` are computed lazily,
  once, and replayed wherever the same sub-problem recurs;
- de-duplicated states: alternatives of a sub-problem that end in the same state are kept once,
  and a top-level `(state, steps left)` that has failed is never searched again (the rest of
  a plan depends on nothing else).

Skipping an alternative whose continuation is identical to one already tried can only skip
failures, which is why the first plan found is the literal enumeration's.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Iterator, Mapping
from typing import Literal

from natprog.craftlite import Failure, RecipeBook, State, apply, item_id, require_craftable
from natprog.planning.budget import Budget, Stop
from natprog.planning.propose import BEAM_SIZE, BeamElement, inner_propose, outer_beam
from natprog.planning.result import PlanResult
from natprog.systems import Call, DSLibrary, NPLibrary, PlanNode, check_hint
from natprog.systems.np import NPStep

MAX_LEN = 5
# Memo tables are emptied when they reach this many entries. They only save work, so
# emptying them changes no answer, and it bounds a 30 s search to a few hundred MB.
MEMO_LIMIT = 400_000
System = Literal["ds", "np"]
Realised = int | PlanNode


class _Replay:
    """A lazily computed sequence that any number of readers can iterate from the start."""

    __slots__ = ("_gen", "_items")

    def __init__(self, gen: Iterator[tuple[State, list[Realised], int]]) -> None:
        self._gen: Iterator[tuple[State, list[Realised], int]] | None = gen
        self._items: list[tuple[State, list[Realised], int]] = []

    def __iter__(self) -> Iterator[tuple[State, list[Realised], int]]:
        i = 0
        while True:
            if i < len(self._items):
                yield self._items[i]
                i += 1
            elif self._gen is None:
                return
            else:
                try:
                    self._items.append(next(self._gen))
                except StopIteration:
                    self._gen = None


class Search:
    """One search: a book, a library frozen for its duration, and a budget."""

    def __init__(self, book: RecipeBook, library: DSLibrary | NPLibrary, budget: Budget) -> None:
        self.book = book
        self.library = library
        self.budget = budget
        self._streams: dict[tuple[str, State, frozenset[str]], _Replay] = {}
        self._inner: dict[tuple[str, frozenset[str]], list] = {}
        self._programs: dict[tuple[int, State], State | None] = {}
        self._trees: dict[int, PlanNode] = {}

    # -- NP sub-problems ------------------------------------------------------------------
    def solutions(self, goal: str, state: State, stack: frozenset[str]) -> _Replay:
        """The distinct end states (with steps and entry) in which `goal` has one more copy."""
        key = (goal, state, stack)
        stream = self._streams.get(key)
        if stream is None:
            if len(self._streams) >= MEMO_LIMIT:
                self._streams.clear()
            stream = self._streams[key] = _Replay(self._solve(goal, state, stack))
        return stream

    def _solve(
        self, goal: str, state: State, stack: frozenset[str]
    ) -> Iterator[tuple[State, list[Realised], int]]:
        inner = stack | {goal}
        key = (goal, inner)
        candidates = self._inner.get(key)
        if candidates is None:
            candidates = self._inner[key] = inner_propose(self.library, goal, inner)  # type: ignore[arg-type]
        g = item_id(goal)
        before = state.counts[g]
        seen: set[State] = set()
        for cand in candidates:
            self.budget.tick()
            for end, steps in self._run(cand.steps, 0, state, inner):
                if end.counts[g] > before and end not in seen:
                    seen.add(end)
                    yield end, steps, cand.entry

    def _run(
        self, steps: tuple[NPStep, ...], i: int, state: State, stack: frozenset[str]
    ) -> Iterator[tuple[State, list[Realised]]]:
        if i == len(steps):
            yield state, []
            return
        step = steps[i]
        if isinstance(step, int):
            self.budget.tick()
            nxt = apply(self.book, state, step)
            if isinstance(nxt, Failure):
                return
            for end, rest in self._run(steps, i + 1, nxt, stack):
                yield end, [step, *rest]
            return
        for mid, sub, entry in self.solutions(step.goal, state, stack):
            node = PlanNode(step.goal, step.hint, sub, entry)
            for end, rest in self._run(steps, i + 1, mid, stack):
                yield end, [node, *rest]

    # -- DS programs ----------------------------------------------------------------------
    def _program(self, index: int, state: State) -> State | None:
        key = (index, state)
        if key in self._programs:
            return self._programs[key]
        if len(self._programs) >= MEMO_LIMIT:
            self._programs.clear()
        assert isinstance(self.library, DSLibrary)
        result: State | None = state
        for code in self.library.flattened(index):
            nxt = apply(self.book, result, code)  # type: ignore[arg-type]
            if isinstance(nxt, Failure):
                result = None
                break
            result = nxt
        self._programs[key] = result
        return result

    def _tree(self, index: int) -> PlanNode:
        tree = self._trees.get(index)
        if tree is None:
            assert isinstance(self.library, DSLibrary)
            tree = self._trees[index] = self.library.tree(index)
        return tree

    # -- the top level --------------------------------------------------------------------
    def _apply(
        self, element: BeamElement, state: State, root: str
    ) -> Iterator[tuple[State, Realised]]:
        self.budget.tick()
        if isinstance(element, int):
            nxt = apply(self.book, state, element)
            if not isinstance(nxt, Failure):
                yield nxt, element
        elif isinstance(element, Call):
            end = self._program(element.program, state)
            if end is not None:
                yield end, self._tree(element.program)
        else:
            # A sub-problem of the root goal itself is how a known solution is reused.
            stack = frozenset() if element.goal == root else frozenset((root,))
            for end, sub, entry in self.solutions(element.goal, state, stack):
                yield end, PlanNode(element.goal, element.hint, sub, entry)

    def top_level(
        self, goal: str, hint: str, start: State, beam: list[BeamElement], max_len: int
    ) -> PlanNode | None:
        g = item_id(goal)
        before = start.counts[g]
        failed: set[tuple[State, int]] = set()

        def dfs(state: State, left: int) -> list[Realised] | None:
            if left == 0:
                return [] if state.counts[g] > before else None
            if (state, left) in failed:
                return None
            for element in beam:
                for nxt, realised in self._apply(element, state, goal):
                    rest = dfs(nxt, left - 1)
                    if rest is not None:
                        return [realised, *rest]
            if len(failed) >= MEMO_LIMIT:
                failed.clear()
            failed.add((state, left))
            return None

        for length in range(1, max_len + 1):
            steps = dfs(start, length)
            if steps is not None:
                only = steps[0]
                if length == 1 and isinstance(only, PlanNode) and only.goal == goal:
                    # A known solution of the goal itself: record it under the user's hint.
                    return PlanNode(goal, hint, only.steps, only.entry)
                return PlanNode(goal, hint, steps)
        return None


def solve(
    library: DSLibrary | NPLibrary,
    book: RecipeBook,
    state: State,
    goal: str,
    hint: str,
    *,
    proposer: str = "distance",
    similarity: Mapping[str, float] | None = None,
    timeout: float | None = 30.0,
    max_expansions: int | None = None,
    cancelled: Callable[[], bool] | None = None,
    max_len: int = MAX_LEN,
    beam_size: int = BEAM_SIZE,
    search_cls: type | None = None,
) -> PlanResult:
    """Search for a plan that makes a new copy of `goal` from `state` under `book`.

    The system is the library's: a DSLibrary searches programs, an NPLibrary decompositions.
    `similarity` maps library hints to their similarity with `hint` (distance proposer).
    """
    require_craftable(goal)
    hint = check_hint(hint)
    budget = Budget(timeout=timeout, max_expansions=max_expansions, cancelled=cancelled)
    beam = outer_beam(library, proposer, hint, similarity, beam_size)
    search = (search_cls or Search)(book, library, budget)
    t0 = time.perf_counter()
    try:
        tree = search.top_level(goal, hint, state, beam, max_len)
        status = "solved" if tree is not None else "failed"
    except Stop as stop:
        tree, status = None, stop.status
    return PlanResult(
        status=status,  # type: ignore[arg-type]
        tree=tree,
        expansions=budget.expansions,
        seconds=time.perf_counter() - t0,
        proposer=proposer,
        stats={"beam": len(beam), "library_size": len(library)},
    )
