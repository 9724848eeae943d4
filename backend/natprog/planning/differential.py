"""Random problems on which the planner (`search.py`) and the literal enumeration
(`baseline.py`) must agree: status, actions and tree.

Why: the planner shares work between candidates and must still return the literal
enumeration's first plan. Fixed queries miss the orders where the two can part: goals with
several decompositions, some of which leave items in the input slots, start states with
items held or in a slot, similarity maps that reorder the beam, short beams and lengths.
The unit tests run a few hundred of these cases; `bench/planner_differential.py` runs more.
"""

from __future__ import annotations

import random
from dataclasses import dataclass
from typing import Any

from natprog.craftlite import CRAFT, CRAFTABLE, RAW, RULES, RecipeBook, State, item_id
from natprog.craftlite.items import N_ITEMS
from natprog.planning.baseline import baseline_solve
from natprog.planning.search import solve
from natprog.systems import Decomposition, DSLibrary, NPLibrary, Program, SubProblem
from natprog.systems.steps import Call

# item -> [(item, other input)] for every rule that uses it.
RULES_OF: dict[str, list[tuple[str, str]]] = {}
for _item, _rules in RULES.items():
    for _x, _y in _rules:
        RULES_OF.setdefault(_x, []).append((_item, _y))
        RULES_OF.setdefault(_y, []).append((_item, _x))
HINT_WORDS = ("make", "craft", "get", "build", "the", "it", "from", "with", "first", "then")
FINISHED = ("solved", "failed")


@dataclass
class Case:
    """One problem for both searches."""

    seed: int
    system: str
    library: DSLibrary | NPLibrary
    book: RecipeBook
    state: State
    goal: str
    hint: str
    similarity: dict[str, float]
    proposer: str
    beam_size: int
    max_len: int

    def kwargs(self) -> dict[str, Any]:
        return {
            "proposer": self.proposer,
            "similarity": self.similarity,
            "beam_size": self.beam_size,
            "max_len": self.max_len,
        }


def _hint(rng: random.Random, goal: str) -> str:
    words = rng.sample(HINT_WORDS, rng.randint(1, 3))
    return " ".join([*words, goal] if rng.random() < 0.7 else words)


def _goal_pool(rng: random.Random, book: RecipeBook) -> list[str]:
    """A few related goals: a random item, the crafted items its recipe needs in `book`
    (transitively, up to six), and two unrelated items."""
    root = rng.choice(CRAFTABLE)
    pool = [root]
    for item in pool:
        if len(pool) >= 6:
            break
        pool += [x for x in book.recipe(item) if x in RULES and x not in pool]
    extra = rng.sample(CRAFTABLE, 2)
    return list(dict.fromkeys([*pool, *extra]))


def _decomposition(rng: random.Random, book: RecipeBook, goal: str, known: list[str]) -> tuple:
    """A plausible decomposition of `goal`: mostly the book's rule, sometimes the other one,
    each input a sub-problem when it is a known goal and an input otherwise; some leave an
    item in a slot or make a detour through another goal first, as people's plans do."""
    a, b = book.recipe(goal) if rng.random() < 0.75 else rng.choice(RULES[goal])
    # Sub-problems for crafted inputs the library knows, unless the plan counts on the
    # inventory (then it works only from states that hold them).
    from_inventory = rng.random() < 0.3
    steps: list[int | SubProblem] = []
    for x in (a, b):
        if x in RULES and not from_inventory and (x in known or rng.random() < 0.1):
            steps.append(SubProblem(x, _hint(rng, x)))
    core = [item_id(a), item_id(b), CRAFT]
    steps += core
    r = rng.random()
    if r < 0.2:  # leaves a raw item in a slot
        steps.append(item_id(rng.choice(RAW)))
    elif r < 0.35:  # leaves two raw items in the slots
        steps += [item_id(rng.choice(RAW)), item_id(rng.choice(RAW))]
    elif r < 0.6 and not any(isinstance(s, SubProblem) for s in steps):
        # makes two, then puts one in a slot beside what a recipe that uses it needs
        partners = [y for x, y in (RULES_OF.get(goal, [])) if y in RAW] or list(RAW)
        steps += [*core, item_id(goal), item_id(rng.choice(partners))]
    elif r < 0.7 and known:  # a detour through another goal first
        steps.insert(0, SubProblem(rng.choice(known), "detour"))
    return tuple(steps)


def random_np_library(rng: random.Random, b: RecipeBook, goals: list[str]) -> NPLibrary:
    lib = NPLibrary()
    # Half the time the first goal has no decomposition of its own: only its inputs do.
    own = goals if rng.random() < 0.5 else goals[1:]
    order = [g for g in own for _ in range(rng.randint(1, 3))]
    rng.shuffle(order)
    for goal in order:
        steps = _decomposition(rng, b, goal, [g for g in goals if g != goal])
        lib.add(Decomposition(goal, _hint(rng, goal), steps))
        if rng.random() < 0.2:  # the same decomposition again: frequency counts
            lib.add(Decomposition(goal, _hint(rng, goal), steps))
    return lib


def random_ds_library(rng: random.Random, b: RecipeBook, goals: list[str]) -> DSLibrary:
    lib = DSLibrary()
    for _ in range(rng.randint(2, 8)):
        goal = rng.choice(goals)
        steps: list[int | Call] = []
        if len(lib) and rng.random() < 0.5:
            steps.append(Call(rng.randrange(len(lib))))
        x, y = b.recipe(goal) if rng.random() < 0.75 else rng.choice(RULES[goal])
        steps += [item_id(x), item_id(y), CRAFT]
        if rng.random() < 0.3:
            steps.append(item_id(rng.choice(RAW)))
        lib.add(Program(goal, _hint(rng, goal), tuple(steps)))
    return lib


def _slot_family(rng: random.Random, book: RecipeBook, lib: NPLibrary) -> str | None:
    """Add the family where the first plan is easiest to get wrong, and return its goal: a
    goal whose recipe takes a crafted item `a` and a raw one, a decomposition of the goal
    that takes `a` from the inventory, and several decompositions of `a`, some of which
    leave `a` and the raw item in the slots (so a bare craft finishes the goal)."""
    options = [
        (g, x, y)
        for g in CRAFTABLE
        for x, y in (book.recipe(g), book.recipe(g)[::-1])
        if x in RULES and y in RAW
    ]
    if not options:
        return None
    goal, a, raw = rng.choice(options)
    x, y = book.recipe(a)
    core = [item_id(x), item_id(y), CRAFT]
    made = [SubProblem(v, v) for v in (x, y) if v in RULES]
    entries = [
        Decomposition(goal, f"{goal} from {a}", (item_id(a), item_id(raw), CRAFT)),
        Decomposition(a, a, (*made, *core)),
        Decomposition(a, f"two {a}", (*made, *core, *made, *core, item_id(a), item_id(raw))),
        Decomposition(a, f"{a} and {raw}", (*made, *core, item_id(raw))),
    ]
    rng.shuffle(entries)
    for e in entries[: rng.randint(2, 4)]:
        lib.add(e)
    return goal


def random_state(rng: random.Random, goals: list[str]) -> State:
    counts = [0] * N_ITEMS
    slots: list[int] = []
    if rng.random() < 0.6:
        for g in rng.sample(goals, min(len(goals), rng.randint(1, 2))):
            counts[item_id(g)] = rng.randint(1, 2)
    if rng.random() < 0.5:
        held = [g for g in goals if counts[item_id(g)]]
        slots.append(item_id(rng.choice([*RAW, *held] if held else RAW)))
    return State(tuple(counts), tuple(sorted(slots)))


def random_case(seed: int, system: str | None = None) -> Case:
    """Case `seed`: the same on every machine. Four in ten NP cases ask the slot family's
    goal (see `_slot_family`) on top of a random library."""
    rng = random.Random(f"differential/{seed}")
    system = system or ("np" if rng.random() < 0.8 else "ds")
    b = RecipeBook(tuple(rng.choice("AB") for _ in CRAFTABLE))
    goals = _goal_pool(rng, b)
    make = random_np_library if system == "np" else random_ds_library
    library = make(rng, b, goals)
    np_library = library if isinstance(library, NPLibrary) else None
    family = (
        _slot_family(rng, b, np_library)
        if np_library is not None and system == "np" and rng.random() < 0.4
        else None
    )
    goal = family or (goals[0] if rng.random() < 0.5 else rng.choice(goals))
    hints = sorted({e.hint for e in library.entries})
    similarity = {h: round(rng.random(), 3) for h in hints if rng.random() < 0.8}
    return Case(
        seed=seed,
        system=system,
        library=library,
        book=b,
        state=random_state(rng, goals),
        goal=goal,
        hint=_hint(rng, goal),
        similarity=similarity,
        proposer=rng.choice(("naive", "distance", "distance")),
        beam_size=rng.randint(2 if family else 1, 6),
        max_len=rng.randint(2 if family else 1, 3),
    )


@dataclass
class Outcome:
    case: Case
    planner: dict[str, Any]
    baseline: dict[str, Any]
    planner_expansions: int
    baseline_expansions: int

    @property
    def compared(self) -> bool:
        """The baseline finished within its budget (otherwise nothing is compared)."""
        return self.baseline["status"] in FINISHED

    @property
    def agree(self) -> bool:
        keys = ("status", "actions", "tree")
        return all(self.planner[k] == self.baseline[k] for k in keys)


def compare(case: Case, baseline_expansions: int = 200_000) -> Outcome:
    """Run both searches on `case`; the planner gets ten times the baseline's budget."""
    args = (case.library, case.book, case.state, case.goal, case.hint)
    fast = solve(*args, **case.kwargs(), timeout=None, max_expansions=10 * baseline_expansions)
    slow = baseline_solve(*args, **case.kwargs(), timeout=None, max_expansions=baseline_expansions)
    return Outcome(case, fast.to_json(), slow.to_json(), fast.expansions, slow.expansions)
