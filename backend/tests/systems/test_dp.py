import pytest

from natprog.craftlite import ALL_A, EMPTY
from natprog.systems import DPError, DPLibrary, library_from_json


def _planks() -> DPLibrary:
    lib = DPLibrary()
    lib.define("plank", ["input wood", "input wood", "craft"])
    lib.define("two planks", ["plank", "plank"])
    lib.define("stick", ["two planks", "input wood_plank", "input wood_plank", "craft"])
    return lib


def test_macros_expand_recursively_and_run() -> None:
    result = _planks().run(ALL_A, EMPTY, ["stick"])
    assert result.ok
    assert result.state.inventory() == {"wood_stick": 1}
    assert len(result.actions) == 9


def test_a_name_that_exists_is_refused() -> None:
    lib = _planks()
    with pytest.raises(DPError, match="already exists"):
        lib.define("plank", ["input wool", "input wool", "craft"])
    with pytest.raises(DPError, match="primitive"):
        lib.define("craft", ["input wool"])


def test_unknown_steps_and_self_calls_are_refused() -> None:
    lib = _planks()
    with pytest.raises(DPError, match="unknown step 'dragon'"):
        lib.define("x", ["dragon"])
    with pytest.raises(DPError, match="calls itself"):
        lib.define("loop", ["plank", "loop"])


def test_a_cycle_in_a_loaded_library_is_a_clear_error() -> None:
    data = {
        "system": "dp",
        "macros": [{"name": "a", "steps": ["b"]}, {"name": "b", "steps": ["a"]}],
    }
    with pytest.raises(ValueError, match="macro cycle: a → b → a"):
        library_from_json(data)


def test_a_failing_run_changes_nothing_and_names_the_step() -> None:
    lib = _planks()
    start = lib.run(ALL_A, EMPTY, ["plank"]).state
    result = lib.run(ALL_A, start, ["plank", "input cloth", "craft"])
    assert not result.ok
    assert result.state == start
    assert result.failure is not None
    assert result.failure.step == 1 and result.failure.action == 3
    assert result.failure.message() == "step 2 'input cloth' failed: no cloth in inventory"


def test_failure_inside_a_macro_names_the_macro_and_the_action() -> None:
    lib = _planks()
    result = lib.run(ALL_A, EMPTY, ["input wool", "plank"])
    assert not result.ok
    assert result.failure.message() == "step 2 'plank' (input wood) failed: no free slot"


def test_exponential_expansion_is_bounded() -> None:
    lib = DPLibrary()
    lib.define("m0", ["input wood", "clear"])
    for i in range(1, 13):
        lib.define(f"m{i}", [f"m{i - 1}", f"m{i - 1}"])  # m12 expands to 8192 actions
    with pytest.raises(DPError, match="more than 10000 actions"):
        lib.define("m13", ["m12", "m12"])
    with pytest.raises(DPError, match="more than 10000 actions"):
        lib.run(ALL_A, EMPTY, ["m12", "m12"])


def test_json_round_trip_is_lossless() -> None:
    lib = _planks()
    lib.define("meta", ["plank"], meta={"session": 3})
    again = library_from_json(lib.to_json())
    assert again.to_json() == lib.to_json()


def test_nesting_deeper_than_twenty_is_refused() -> None:
    lib = DPLibrary()
    lib.define("m0", ["input wood", "clear"])
    for i in range(1, 20):
        lib.define(f"m{i}", [f"m{i - 1}"])
    assert lib.run(ALL_A, EMPTY, ["m19"]).ok  # m19 → … → m0: 20 levels
    with pytest.raises(DPError, match="deeper than 20"):
        lib.define("m20", ["m19"])
