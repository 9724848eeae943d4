"""CraftLite: 29 items, random recipe books, two input slots, unlimited raw materials."""

from natprog.craftlite.books import ALL_A, RecipeBook, book
from natprog.craftlite.context import GOALS_PER_CONTEXT, Context, context, generation_seed
from natprog.craftlite.curriculum import craftable_inputs, curriculum, hint_for
from natprog.craftlite.items import (
    CRAFTABLE,
    ITEMS,
    LEAF_ITEMS,
    RAW,
    RULES,
    UnknownItem,
    is_raw,
    item_id,
    require_craftable,
)
from natprog.craftlite.state import (
    CLEAR,
    CRAFT,
    EMPTY,
    PLANNER_ACTIONS,
    ExecutionError,
    Failure,
    State,
    action_name,
    apply,
    is_action,
    parse_action,
    run,
)

__all__ = [
    "ALL_A",
    "CLEAR",
    "CRAFT",
    "CRAFTABLE",
    "EMPTY",
    "GOALS_PER_CONTEXT",
    "ITEMS",
    "LEAF_ITEMS",
    "PLANNER_ACTIONS",
    "RAW",
    "RULES",
    "Context",
    "ExecutionError",
    "Failure",
    "RecipeBook",
    "State",
    "UnknownItem",
    "action_name",
    "apply",
    "book",
    "context",
    "craftable_inputs",
    "curriculum",
    "generation_seed",
    "hint_for",
    "is_action",
    "is_raw",
    "item_id",
    "parse_action",
    "require_craftable",
    "run",
]
