"""CraftLite states and the three kinds of action.

A state is immutable and hashable: the planner de-duplicates millions of them. The two input
slots are kept as a sorted tuple because their order never matters (crafting uses an
unordered pair and `clear` empties both), so equal situations compare equal.

Actions have a text form used at every boundary ("input wool", "craft", "clear") and an
integer code used inside the planner: 0..28 input that item, CRAFT, CLEAR.
"""

from __future__ import annotations

from typing import NamedTuple

from natprog.craftlite.books import RecipeBook
from natprog.craftlite.items import INDEX, ITEMS, N_ITEMS, RAW_IDS, item_id

CRAFT = N_ITEMS
CLEAR = N_ITEMS + 1
N_ACTIONS = N_ITEMS + 2
# What planners propose: the paper's 30 actions (29 inputs + craft); `clear` is for people.
PLANNER_ACTIONS: tuple[int, ...] = (*range(N_ITEMS), CRAFT)


class State(NamedTuple):
    counts: tuple[int, ...]  # copies of each item in the inventory (raw entries stay 0)
    slots: tuple[int, ...]  # item ids in the input slots, sorted, at most two

    def count(self, item: str) -> int:
        return self.counts[INDEX[item]]

    def inventory(self) -> dict[str, int]:
        """The crafted items held, by name (raw materials are unlimited and not listed)."""
        return {ITEMS[i]: n for i, n in enumerate(self.counts) if n}

    def slot_names(self) -> list[str]:
        return [ITEMS[i] for i in self.slots]

    def to_json(self) -> dict[str, object]:
        return {"inventory": self.inventory(), "slots": self.slot_names()}

    @classmethod
    def from_json(cls, data: dict[str, object]) -> State:
        inventory = data.get("inventory", {})
        slots = data.get("slots", [])
        if not isinstance(inventory, dict) or not isinstance(slots, list) or len(slots) > 2:
            raise ValueError("a state is {'inventory': {item: count}, 'slots': [at most 2 items]}")
        counts = [0] * N_ITEMS
        for name, n in inventory.items():
            i = _item(name)
            if i in RAW_IDS or not isinstance(n, int) or n < 0:
                raise ValueError(f"inventory count of {name!r} must be a crafted item and n >= 0")
            counts[i] = n
        return cls(tuple(counts), tuple(sorted(_item(s) for s in slots)))


EMPTY = State((0,) * N_ITEMS, ())


class Failure(NamedTuple):
    """Why an action was not allowed; the state it was tried on is unchanged."""

    reason: str


def _item(name: object) -> int:
    return item_id(str(name))


def parse_action(text: str) -> int:
    """The code of an action written as text; a clear error for anything else."""
    words = text.split()
    if words == ["craft"]:
        return CRAFT
    if words == ["clear"]:
        return CLEAR
    if len(words) == 2 and words[0] == "input":
        return _item(words[1])
    raise ValueError(f"unknown action {text!r} (actions are 'input <item>', 'craft', 'clear')")


def action_name(code: int) -> str:
    if code == CRAFT:
        return "craft"
    if code == CLEAR:
        return "clear"
    return f"input {ITEMS[code]}"


def is_action(text: str) -> bool:
    try:
        parse_action(text)
    except ValueError:
        return False
    return True


def apply(book: RecipeBook, state: State, code: int) -> State | Failure:
    """The state after one action, or a Failure saying why it is not allowed."""
    counts, slots = state
    if code < N_ITEMS:
        if len(slots) == 2:
            return Failure("no free slot")
        if code in RAW_IDS:
            new_slots = (code, *slots) if not slots or code <= slots[0] else (slots[0], code)
            return State(counts, new_slots)
        if counts[code] == 0:
            return Failure(f"no {ITEMS[code]} in inventory")
        new_counts = counts[:code] + (counts[code] - 1,) + counts[code + 1 :]
        new_slots = (code, *slots) if not slots or code <= slots[0] else (slots[0], code)
        return State(new_counts, new_slots)
    if code == CRAFT:
        if len(slots) < 2:
            return Failure(f"craft needs two items in the slots, they hold {len(slots)}")
        out = book.output(slots[0], slots[1])
        if out is None:
            return Failure(f"no recipe for {ITEMS[slots[0]]} + {ITEMS[slots[1]]} in this book")
        return State(counts[:out] + (counts[out] + 1,) + counts[out + 1 :], ())
    if code == CLEAR:
        if not slots:
            return state
        new = list(counts)
        for i in slots:
            if i not in RAW_IDS:
                new[i] += 1
        return State(tuple(new), ())
    raise ValueError(f"unknown action code {code}")


class ExecutionError(Exception):
    """A sequence of actions stopped at a failing action; nothing was changed."""

    def __init__(self, index: int, action: str, reason: str) -> None:
        super().__init__(f"action {index + 1} ({action}): {reason}")
        self.index = index
        self.action = action
        self.reason = reason


def run(book: RecipeBook, state: State, codes: list[int] | tuple[int, ...]) -> State:
    """Execute actions atomically: the final state, or ExecutionError at the first failure."""
    for i, code in enumerate(codes):
        nxt = apply(book, state, code)
        if isinstance(nxt, Failure):
            raise ExecutionError(i, action_name(code), nxt.reason)
        state = nxt
    return state
