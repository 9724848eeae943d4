"""Hints as people write them, for the simulated users.

People do not type the book's recipe verbatim: they paraphrase, misspell, name the wrong
input, put the goal last, write one word, or ramble. Each style below turns (item, its two
inputs) into a hint; every variant is fixed (no randomness inside), so the set of hints a
simulated user can say is finite and their similarities can be computed once, before the
workers start. Which style a request uses is drawn by the session from its seed.
"""

from __future__ import annotations

import random

from natprog.craftlite import CRAFTABLE, RULES

STYLES = ("template", "paraphrase", "typo", "wrong_item", "wrong_order", "one_word", "rambling")
# Styles drawn for "human" hints: every style but the book's own template.
HUMAN_STYLES = STYLES[1:]


def _say(item: str) -> str:
    return item.replace("_", " ")


def _typo(word: str) -> str:
    """Swap two letters in the middle of each word longer than three letters."""
    out = []
    for w in word.split():
        if len(w) > 3:
            i = len(w) // 2
            w = w[: i - 1] + w[i] + w[i - 1] + w[i + 1 :]
        out.append(w)
    return " ".join(out)


def _other_input(item: str, a: str, b: str) -> str:
    """An input of the item's other rule: what someone who remembers the wrong rule says."""
    for pair in RULES[item]:
        if sorted(pair) != sorted((a, b)):
            return next((x for x in pair if x not in (a, b)), pair[0])
    return a


def hint(item: str, a: str, b: str, style: str) -> str:
    if style == "template":
        return f"craft {item} with {a} and {b}"
    if style == "paraphrase":
        return f"make a {_say(item)} out of {_say(a)} and {_say(b)}"
    if style == "typo":
        return _typo(f"craft {_say(item)} with {_say(a)} and {_say(b)}")
    if style == "wrong_item":
        return f"{_say(item)} from {_say(_other_input(item, a, b))} and {_say(b)}"
    if style == "wrong_order":
        return f"{_say(a)} and {_say(b)} into {_say(item)}"
    if style == "one_word":
        return _say(item)
    if style == "rambling":
        return (
            f"ok so i think we need some {_say(a)} first and then {_say(b)}, "
            f"and then put them together to end up with the {_say(item)}"
        )
    raise ValueError(f"unknown hint style {style!r} (styles are {', '.join(STYLES)})")


def all_hints() -> list[str]:
    """Every hint a simulated user can say: each style for each rule of every item."""
    return list(
        dict.fromkeys(
            hint(item, a, b, s) for item in CRAFTABLE for a, b in RULES[item] for s in STYLES
        )
    )


def choose_style(rng: random.Random, mode: str) -> str:
    """`template` (the book's recipe verbatim, as before) or one of the human styles."""
    if mode == "template":
        return "template"
    if mode in STYLES:
        return mode
    if mode == "human":
        return rng.choice(HUMAN_STYLES)
    raise ValueError(f"unknown hint mode {mode!r} (template, human or a style)")
