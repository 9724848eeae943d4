import pytest

from natprog.craftlite import (
    ALL_A,
    CRAFT,
    EMPTY,
    ExecutionError,
    Failure,
    State,
    action_name,
    apply,
    book,
    parse_action,
    run,
)


def _run(text: str, state: State = EMPTY, b=ALL_A) -> State:
    return run(b, state, [parse_action(a) for a in text.split(";")])


def test_raw_materials_are_unlimited() -> None:
    s = _run("input wood; input wood; craft; input wood; input wood; craft")
    assert s.inventory() == {"wood_plank": 2}
    assert s.slots == ()


def test_craft_consumes_crafted_inputs() -> None:
    s = _run("input wood; input wood; craft; input wood; input wood; craft")
    s = _run("input wood_plank; input wood_plank; craft", s)
    assert s.inventory() == {"wood_stick": 1}


def test_failures_change_nothing_and_say_why() -> None:
    full = _run("input wool; input wool")
    assert apply(ALL_A, full, parse_action("input grass")) == Failure("no free slot")
    assert apply(ALL_A, EMPTY, parse_action("input clay")) == Failure("no clay in inventory")
    wrong = _run("input wood; input wool")
    assert apply(ALL_A, wrong, CRAFT) == Failure("no recipe for wood + wool in this book")
    assert apply(ALL_A, EMPTY, CRAFT).reason.startswith("craft needs two items")


def test_rule_b_recipe_only_works_in_a_b_book() -> None:
    b_book = book(0, 1.0)
    assert _run("input wood; input grass; craft", b=b_book).inventory() == {"wood_plank": 1}
    with pytest.raises(ExecutionError, match="no recipe for wood \\+ grass"):
        _run("input wood; input grass; craft")


def test_clear_returns_crafted_items_to_the_inventory() -> None:
    s = _run("input wood; input wood; craft; input wood_plank; input grass")
    assert s.inventory() == {} and s.slot_names() == ["grass", "wood_plank"]
    s = _run("clear", s)
    assert s.inventory() == {"wood_plank": 1} and s.slots == ()
    assert _run("clear") == EMPTY


def test_slot_order_does_not_matter() -> None:
    assert _run("input wood; input grass") == _run("input grass; input wood")


def test_run_reports_the_failing_action_index() -> None:
    with pytest.raises(ExecutionError) as err:
        _run("input wood; input wood; input wood")
    assert err.value.index == 2 and err.value.reason == "no free slot"


def test_action_text_round_trips_and_rejects_garbage() -> None:
    for text in ("input wool", "craft", "clear", "input light_bulb"):
        assert action_name(parse_action(text)) == text
    for bad in ("input", "input dragon", "make bread", "", "craft now"):
        with pytest.raises(ValueError):
            parse_action(bad)


def test_state_json_round_trip_and_validation() -> None:
    s = _run("input wood; input wood; craft; input wood_plank")
    assert State.from_json(s.to_json()) == s
    with pytest.raises(ValueError):
        State.from_json({"inventory": {"wood": 3}, "slots": []})
    with pytest.raises(ValueError):
        State.from_json({"inventory": {}, "slots": ["wood", "wood", "wood"]})
