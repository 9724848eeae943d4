"""The 29 CraftLite items and the two candidate rules of each craftable item (DESIGN.md §2).

Items are referred to by name at every boundary and by their index in `ITEMS` inside hot
loops: the planner hashes millions of states, and tuples of small ints hash fastest.
"""

from __future__ import annotations

RAW: tuple[str, ...] = ("wood", "stone", "wool", "grass")

# item: (rule A, rule B); each rule an unordered pair of inputs.
RULES: dict[str, tuple[tuple[str, str], tuple[str, str]]] = {
    "wood_plank": (("wood", "wood"), ("wood", "grass")),
    "string": (("wool", "wool"), ("wool", "grass")),
    "sand": (("stone", "stone"), ("stone", "grass")),
    "fire": (("wood", "stone"), ("grass", "grass")),
    "wood_stick": (("wood_plank", "wood_plank"), ("wood_plank", "wood")),
    "cloth": (("string", "string"), ("string", "wool")),
    "paper": (("wood_plank", "grass"), ("wood_plank", "string")),
    "glass": (("sand", "fire"), ("sand", "sand")),
    "iron": (("stone", "fire"), ("stone", "wool")),
    "pickaxe": (("wood_stick", "stone"), ("wood_stick", "iron")),
    "stone_mill": (("pickaxe", "stone"), ("iron", "stone")),
    "clay": (("sand", "pickaxe"), ("sand", "string")),
    "gear": (("iron", "iron"), ("iron", "wood_plank")),
    "wire": (("iron", "fire"), ("iron", "string")),
    "brick": (("clay", "clay"), ("clay", "fire")),
    "flour": (("stone_mill", "grass"), ("stone_mill", "sand")),
    "oven": (("brick", "fire"), ("brick", "stone")),
    "bread": (("flour", "oven"), ("flour", "fire")),
    "book": (("paper", "paper"), ("paper", "cloth")),
    "bed": (("wood_plank", "cloth"), ("wood_stick", "wool")),
    "pinwheel": (("wood_stick", "paper"), ("wood_stick", "cloth")),
    "hut": (("grass", "string"), ("wood_stick", "grass")),
    "house": (("brick", "glass"), ("brick", "wood_plank")),
    "light_bulb": (("glass", "wire"), ("glass", "iron")),
    "clock": (("gear", "wire"), ("gear", "glass")),
}

CRAFTABLE: tuple[str, ...] = tuple(RULES)
ITEMS: tuple[str, ...] = RAW + CRAFTABLE
INDEX: dict[str, int] = {name: i for i, name in enumerate(ITEMS)}
N_ITEMS = len(ITEMS)
RAW_IDS: frozenset[int] = frozenset(INDEX[name] for name in RAW)

# Craftable items that are an input to no rule at all: the goals of a generation.
LEAF_ITEMS: tuple[str, ...] = tuple(
    item
    for item in CRAFTABLE
    if not any(item in pair for rules in RULES.values() for pair in rules)
)


class UnknownItem(ValueError):
    """An item name that is not one of the 29 CraftLite items."""


def item_id(name: str) -> int:
    """The index of `name`, or a clear error listing what the valid names look like."""
    try:
        return INDEX[name]
    except KeyError:
        raise UnknownItem(f"unknown item {name!r} (items are e.g. wood, clay, bread)") from None


def is_raw(name: str) -> bool:
    return name in RAW


def require_craftable(name: str) -> str:
    """Check that `name` can be a goal: a known item that is not a raw material."""
    item_id(name)
    if is_raw(name):
        raise UnknownItem(f"{name!r} is a raw material: it is always available, not a goal")
    return name
