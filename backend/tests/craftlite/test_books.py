import json
import subprocess
import sys

import pytest

from natprog.craftlite import ALL_A, CRAFTABLE, RAW, RULES, RecipeBook, book


def _max_crafts() -> dict[str, int]:
    """The most crafts any book can need per item: each item's rule chosen independently."""
    worst = {x: 0 for x in RAW}
    for item in CRAFTABLE:
        worst[item] = 1 + max(worst[a] + worst[b] for a, b in RULES[item])
    return worst


def test_r0_is_the_all_a_book_and_r1_the_all_b_book() -> None:
    for seed in range(20):
        assert book(seed, 0.0).choice == ALL_A.choice
        assert set(book(seed, 1.0).choice) == {"B"}


def test_bread_takes_22_crafts_under_all_a() -> None:
    assert ALL_A.crafts_needed["bread"] == 22
    assert ALL_A.min_actions("bread") == 66


def test_bread_is_the_most_expensive_item_at_87_actions_in_the_worst_book() -> None:
    worst = _max_crafts()
    assert max(worst.values()) == worst["bread"] == 29
    # The worst book is realisable: choose every item's costlier rule.
    choice = tuple(
        "A" if worst[a1] + worst[a2] >= worst[b1] + worst[b2] else "B"
        for (a1, a2), (b1, b2) in (RULES[i] for i in CRAFTABLE)
    )
    assert RecipeBook(choice).min_actions("bread") == 87


def test_no_sampled_book_exceeds_the_worst_case() -> None:
    worst = _max_crafts()
    for seed in range(200):
        b = book(seed, 0.5)
        assert all(b.crafts_needed[i] <= worst[i] for i in CRAFTABLE)


def test_r_half_mixes_rules_about_evenly() -> None:
    bs = [book(seed, 0.5).choice.count("B") for seed in range(400)]
    mean = sum(bs) / len(bs)
    assert 11.5 < mean < 13.5  # 25 items, p = 0.5


def test_book_is_a_function_of_seed_and_r() -> None:
    assert book(7, 0.5) == book(7, 0.5)
    assert any(book(7, 0.5).choice != book(s, 0.5).choice for s in range(8, 20))


def test_book_is_the_same_in_another_process() -> None:
    code = (
        "import json; from natprog.craftlite import book; "
        "print(json.dumps([book(s, 0.5).choice for s in range(30)]))"
    )
    out = [
        subprocess.run(
            [sys.executable, "-c", code],
            capture_output=True,
            text=True,
            check=True,
            env={"PYTHONHASHSEED": seed},
        ).stdout
        for seed in ("1", "2")
    ]
    assert out[0] == out[1]
    assert json.loads(out[0]) == [list(book(s, 0.5).choice) for s in range(30)]


def test_recipes_roundtrip_through_json_form() -> None:
    b = book(3, 0.5)
    assert RecipeBook.from_recipes(b.recipes()).choice == b.choice


def test_from_recipes_rejects_an_impossible_rule() -> None:
    recipes = ALL_A.recipes()
    recipes["bread"] = ["wood", "wood"]
    with pytest.raises(ValueError, match="bread"):
        RecipeBook.from_recipes(recipes)


def test_r_outside_unit_interval_is_refused() -> None:
    with pytest.raises(ValueError, match="r must be"):
        book(1, 1.5)


def test_output_is_unordered() -> None:
    from natprog.craftlite import item_id

    a, b = item_id("clay"), item_id("clay")
    assert ALL_A.output(a, b) == item_id("brick")
    s, f = item_id("sand"), item_id("fire")
    assert ALL_A.output(s, f) == ALL_A.output(f, s) == item_id("glass")
