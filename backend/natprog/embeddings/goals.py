"""What the rest of the system asks of embeddings: a goal for a hint, scores for a library."""

from __future__ import annotations

import re
from collections.abc import Sequence
from typing import Protocol

from natprog.craftlite import CRAFTABLE, ITEMS, RULES
from natprog.embeddings.embedder import Embedder, default_embedder
from natprog.systems import check_hint


class _Entry(Protocol):
    @property
    def hint(self) -> str: ...


class _HintedLibrary(Protocol):
    @property
    def entries(self) -> Sequence[_Entry]: ...  # read only: a list of any hinted entries


def item_phrase(item: str) -> str:
    """How an item is written in a sentence: the model reads 'stone mill', not 'stone_mill'."""
    return item.replace("_", " ")


# Common words one letter away from an item name ("and" ~ sand, "will" ~ mill, "good" ~
# wood): never read as a misspelt item.
_NOT_ITEMS = frozenset(
    [
        "and",
        "the",
        "put",
        "but",
        "will",
        "good",
        "food",
        "word",
        "door",
        "look",
        "took",
        "cook",
        "hook",
        "cool",
        "tool",
        "pool",
        "play",
        "near",
        "year",
        "hear",
        "wear",
        "bear",
        "dear",
        "fear",
        "tear",
        "here",
        "were",
        "wife",
        "wise",
        "wide",
        "wore",
        "five",
        "hire",
        "fine",
        "over",
        "even",
        "open",
        "break",
        "trick",
        "block",
        "click",
        "flock",
        "cloak",
        "night",
        "might",
        "right",
        "fight",
        "sight",
        "tight",
        "plant",
        "blank",
        "stuck",
        "stock",
        "class",
        "strong",
        "spring",
        "sting",
        "store",
        "stove",
        "horse",
        "mouse",
        "floor",
        "fill",
        "kill",
        "hill",
        "mile",
        "milk",
        "bead",
        "dread",
    ]
)
# The last word of a two-word item, as people shorten it ("planks", "a bulb", "the mill").
_SHORT = {"plank": "wood_plank", "stick": "wood_stick", "bulb": "light_bulb", "mill": "stone_mill"}
_WORD = re.compile(r"[a-z]+")


def _distance(a: str, b: str) -> int:
    """Optimal string alignment distance (Levenshtein plus adjacent transpositions)."""
    if abs(len(a) - len(b)) > 2:
        return 3
    prev2: list[int] = []
    prev = list(range(len(b) + 1))
    for i, ca in enumerate(a, 1):
        cur = [i] + [0] * len(b)
        for j, cb in enumerate(b, 1):
            cur[j] = min(prev[j] + 1, cur[j - 1] + 1, prev[j - 1] + (ca != cb))
            if i > 1 and j > 1 and ca == b[j - 2] and a[i - 2] == cb:
                cur[j] = min(cur[j], prev2[j - 2] + 1)
        prev2, prev = prev, cur
    return prev[-1]


def _singular(word: str) -> str:
    for suffix in ("es", "s"):
        stem = word[: -len(suffix)]
        if word.endswith(suffix) and (stem in _FORMS or stem in _SHORT):
            return stem
    return word


# An item's written forms without spaces: "lightbulb", "woodstick", "bread".
_FORMS = {item.replace("_", ""): item for item in ITEMS}


def _close(word: str, form: str) -> bool:
    """`word` is `form` misspelt: one edit (two for long names); a three-letter word only
    by a dropped letter ("ovn", "bok"), since many short words are one letter from an item."""
    if word in _NOT_ITEMS or len(word) < 3:
        return False
    if len(word) == 3 and len(form) == 3:
        return False
    return _distance(word, form) <= (2 if len(form) >= 8 else 1)


def _lookup(word: str) -> str | None:
    word = _singular(word)
    if word in _FORMS:
        return _FORMS[word]
    if word in _SHORT:
        return _SHORT[word]
    # A misspelt name, or a misspelt plural ("briks").
    for w in (word, word[:-1]) if word.endswith("s") else (word,):
        for forms in (_FORMS, _SHORT):
            for form, item in forms.items():
                if _close(w, form):
                    return item
    return None


def mentioned_items(hint: str) -> list[str]:
    """The items a hint names, in order, read as people write them: `wood_stick`,
    `wood stick`, `woodstick`, plurals, a two-word item by its last word, and misspellings."""
    words = _WORD.findall(hint.lower().replace("_", " "))
    found: list[str] = []
    i = 0
    while i < len(words):
        if i + 1 < len(words):
            pair = _singular(words[i] + words[i + 1])
            item = _FORMS.get(pair)
            if item is None:
                item = next((it for f, it in _FORMS.items() if "_" in it and _close(pair, f)), None)
            if item is not None and "_" in item:
                found.append(item)
                i += 2
                continue
        item = _lookup(words[i])
        if item is not None:
            found.append(item)
        i += 1
    return found


def goal_from_names(hint: str) -> str | None:
    """The goal a hint names, or None when it names no craftable item.

    Of the craftable items named, the goal is the one the others are inputs of (under
    either rule: people name the inputs they believe in, right or wrong); among equals,
    the first named. This reads "craft bed with wood_stick and wool", "wool and sticks
    into a bed" and "a bed from planks and cloth" alike.
    """
    named = list(dict.fromkeys(mentioned_items(hint)))
    goals = [item for item in named if item in RULES]
    if not goals:
        return None

    def inputs_named(item: str) -> int:
        return sum(any(x in pair for pair in RULES[item]) for x in named if x != item)

    return max(goals, key=lambda item: (inputs_named(item), -goals.index(item)))


def suggest_goal(hint: str, embedder: Embedder | None = None) -> str:
    """The goal of a hint asked without one: the craftable item it names (see
    `goal_from_names`), else the craftable item whose name is closest in meaning.

    Only craftable items are offered because a raw material can never be a goal.
    """
    hint = check_hint(hint)
    return goal_from_names(hint) or suggest_goal_by_embedding(hint, embedder)


def suggest_goal_by_embedding(hint: str, embedder: Embedder | None = None) -> str:
    """The craftable item whose name is closest to the whole hint (sentence embeddings)."""
    hint = check_hint(hint)
    phrases = {item_phrase(item): item for item in CRAFTABLE}
    best, _score = (embedder or default_embedder()).most_similar(hint, list(phrases))
    return phrases[best]


def library_similarity(
    library: _HintedLibrary, hint: str, embedder: Embedder | None = None
) -> dict[str, float]:
    """Similarity of every library hint to `hint`: the `similarity` map `solve` takes."""
    return (embedder or default_embedder()).similarity_map(hint, (e.hint for e in library.entries))
