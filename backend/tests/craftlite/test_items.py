import itertools

from natprog.craftlite import CRAFTABLE, ITEMS, LEAF_ITEMS, RAW, RULES


def test_there_are_29_items_4_raw_25_craftable() -> None:
    assert len(ITEMS) == 29 and len(set(ITEMS)) == 29
    assert RAW == ("wood", "stone", "wool", "grass")
    assert len(CRAFTABLE) == 25


def test_leaf_items_are_the_eight_of_the_design() -> None:
    assert set(LEAF_ITEMS) == {
        "bread", "book", "bed", "pinwheel", "hut", "house", "light_bulb", "clock",
    }  # fmt: skip


def test_every_input_pair_is_used_by_exactly_one_rule() -> None:
    pairs = [tuple(sorted(p)) for rules in RULES.values() for p in rules]
    assert len(pairs) == 50
    assert len(set(pairs)) == 50


def test_rules_only_use_known_items_and_two_different_rules_per_item() -> None:
    for item, (a, b) in RULES.items():
        assert sorted(a) != sorted(b), item
        for x in (*a, *b):
            assert x in ITEMS and x != item


def test_every_item_only_needs_items_listed_before_it() -> None:
    """The table is topologically ordered, so every one of the 2^25 books is acyclic."""
    position = {x: i for i, x in enumerate(ITEMS)}
    for item, rules in RULES.items():
        for x in itertools.chain(*rules):
            assert position[x] < position[item], (item, x)
