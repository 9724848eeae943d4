from natprog.craftlite import (
    ALL_A,
    EMPTY,
    LEAF_ITEMS,
    book,
    context,
    craftable_inputs,
    curriculum,
    hint_for,
)


def test_context_has_six_distinct_leaf_goals_and_an_empty_start() -> None:
    for seed in range(50):
        c = context(seed, 0.5)
        assert len(c.goals) == 6 and len(set(c.goals)) == 6
        assert set(c.goals) <= set(LEAF_ITEMS)
        assert c.start == EMPTY
        assert c.book == book(seed, 0.5)


def test_goals_depend_on_the_seed_not_on_r() -> None:
    assert context(4, 0.0).goals == context(4, 0.5).goals
    assert len({context(s, 0.5).goals for s in range(30)}) > 10


def test_context_json_shape() -> None:
    data = context(1, 0.25).to_json()
    assert set(data) == {"seed", "r", "book", "goals"}
    assert len(data["book"]) == 25 and all(len(v) == 2 for v in data["book"].values())


def test_hint_names_the_books_recipe() -> None:
    assert hint_for(ALL_A, "brick") == "craft brick with clay and clay"
    assert craftable_inputs(ALL_A, "brick") == ["clay"]
    assert craftable_inputs(ALL_A, "hut") == ["string"]


def test_curriculum_lists_inputs_before_outputs_once_each() -> None:
    for seed in range(20):
        b = book(seed, 0.5)
        for leaf in LEAF_ITEMS:
            order = curriculum(b, leaf)
            assert order[-1] == leaf and len(order) == len(set(order))
            for i, item in enumerate(order):
                assert all(x in order[:i] for x in craftable_inputs(b, item))
