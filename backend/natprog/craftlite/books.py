"""Recipe books: one of the two rules per craftable item, drawn from a seed.

`book(seed, r)` must give the same book on every machine and in every process, so it uses
`random.Random` seeded with a string (hashed with SHA-512 by CPython, independent of
PYTHONHASHSEED) rather than `hash()`.
"""

from __future__ import annotations

import random
from dataclasses import dataclass, field
from functools import cached_property

from natprog.craftlite.items import CRAFTABLE, INDEX, RAW, RULES, item_id


@dataclass(frozen=True)
class RecipeBook:
    """The dynamics of one context: for each craftable item, the rule ('A' or 'B') in force."""

    choice: tuple[str, ...]  # 'A' or 'B' per item of CRAFTABLE, in table order
    seed: int | None = None
    r: float | None = None
    _pairs: dict[tuple[int, int], int] = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        if len(self.choice) != len(CRAFTABLE) or any(c not in ("A", "B") for c in self.choice):
            raise ValueError(f"a recipe book chooses 'A' or 'B' for each of {len(CRAFTABLE)} items")
        pairs: dict[tuple[int, int], int] = {}
        for item, c in zip(CRAFTABLE, self.choice, strict=True):
            a, b = sorted(INDEX[x] for x in RULES[item][0 if c == "A" else 1])
            pairs[(a, b)] = INDEX[item]
        object.__setattr__(self, "_pairs", pairs)

    @classmethod
    def from_recipes(cls, recipes: dict[str, tuple[str, str] | list[str]]) -> RecipeBook:
        """Rebuild a book from `{item: [in1, in2]}` (the JSON form), checking every rule."""
        choice = []
        for item in CRAFTABLE:
            if item not in recipes:
                raise ValueError(f"recipe book has no rule for {item!r}")
            pair = sorted(recipes[item])
            if pair == sorted(RULES[item][0]):
                choice.append("A")
            elif pair == sorted(RULES[item][1]):
                choice.append("B")
            else:
                raise ValueError(f"{item!r} cannot be made from {' + '.join(pair)}")
        return cls(tuple(choice))

    def recipe(self, item: str) -> tuple[str, str]:
        """The two inputs of `item` in this book."""
        i = CRAFTABLE.index(item) if item in RULES else -1
        if i < 0:
            item_id(item)
            raise ValueError(f"{item!r} is a raw material and has no recipe")
        return RULES[item][0 if self.choice[i] == "A" else 1]

    def output(self, a: int, b: int) -> int | None:
        """The item made from inputs `a` and `b` (item ids, any order), or None."""
        return self._pairs.get((a, b) if a <= b else (b, a))

    def recipes(self) -> dict[str, list[str]]:
        """`{item: [in1, in2]}` for every craftable item: what the participant's UI shows."""
        return {item: list(pair) for item, pair in self.recipe_table.items()}

    @cached_property
    def recipe_table(self) -> dict[str, list[str]]:
        """`recipes`, worked out once per book (a book never changes, and every session view
        shows its book): shared, so never change it."""
        return {item: list(self.recipe(item)) for item in CRAFTABLE}

    @cached_property
    def crafts_needed(self) -> dict[str, int]:
        """Crafts to make one copy of each item from raw materials alone.

        Every book maps each item to exactly one rule and crafted inputs are consumed, so the
        crafting tree of an item is forced and this is also the minimum.
        """
        memo: dict[str, int] = {name: 0 for name in RAW}
        for item in CRAFTABLE:  # the table is in topological order
            a, b = self.recipe(item)
            memo[item] = 1 + memo[a] + memo[b]
        return memo

    def min_actions(self, item: str) -> int:
        """Fewest actions (input, input, craft per craft) to make `item` from an empty inventory."""
        return 3 * self.crafts_needed[item]


def book(seed: int, r: float) -> RecipeBook:
    """The recipe book of `(seed, r)`: rule B with probability r for each item, independently."""
    if not 0.0 <= r <= 1.0:
        raise ValueError(f"r must be within [0, 1], got {r}")
    rng = random.Random(f"craftlite/book/{seed}")
    choice = tuple("B" if rng.random() < r else "A" for _ in CRAFTABLE)
    return RecipeBook(choice, seed=seed, r=r)


ALL_A = RecipeBook(tuple("A" for _ in CRAFTABLE))
