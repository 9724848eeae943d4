import threading
import time

import pytest

from natprog.craftlite import (
    ALL_A,
    EMPTY,
    RecipeBook,
    book,
    curriculum,
    hint_for,
    parse_action,
    run,
)
from natprog.planning.baseline import baseline_solve
from natprog.planning.search import solve
from natprog.systems import Decomposition, NPLibrary, SubProblem
from tests.planning.conftest import teach

A = parse_action


def _check_plan(b: RecipeBook, goal: str, actions: list[str]) -> None:
    end = run(b, EMPTY, [A(a) for a in actions])
    assert end.count(goal) > EMPTY.count(goal)


@pytest.mark.parametrize("system", ["ds", "np"])
@pytest.mark.parametrize(("seed", "r"), [(0, 0.0), (1, 0.5), (5, 0.5)])
def test_same_first_plan_as_the_literal_enumeration(system, seed, r, taught) -> None:
    """The optimised search and the paper's enumeration agree, plan for plan."""
    b = book(seed, r)
    lib = taught(system, b, ["hut"])
    other = book(seed + 100, 0.5)
    queries = [(b, i) for i in curriculum(b, "pinwheel")] + [(other, "hut"), (other, "paper")]
    for qb, item in queries:
        kw = dict(proposer="naive", max_len=3, timeout=None, max_expansions=3_000_000)
        fast = solve(lib, qb, EMPTY, item, hint_for(qb, item), **kw)
        slow = baseline_solve(lib, qb, EMPTY, item, hint_for(qb, item), **kw)
        assert slow.status in ("solved", "failed"), "the oracle must finish"
        assert fast.status == slow.status, item
        assert fast.to_json()["tree"] == slow.to_json()["tree"], item
        assert fast.expansions < slow.expansions or fast.expansions < 100


@pytest.mark.parametrize("system", ["ds", "np"])
def test_curriculum_plans_execute_and_make_the_goal(system, taught) -> None:
    for seed in (2, 3):
        b = book(seed, 0.5)
        lib = taught(system, b, ["bread"])
        result = solve(lib, b, EMPTY, "bread", hint_for(b, "bread"), proposer="naive")
        assert result.solved
        _check_plan(b, "bread", result.actions)


def test_a_plan_must_make_a_new_copy_so_two_clays_need_two_solutions(taught) -> None:
    lib = taught("np", ALL_A, ["house"])
    result = solve(lib, ALL_A, EMPTY, "brick", "craft brick with clay and clay", proposer="naive")
    assert result.solved
    clay_nodes = [n for n in result.tree.nodes() if n.goal == "clay"]
    assert len(clay_nodes) >= 2
    _check_plan(ALL_A, "brick", result.actions)


def test_np_adapts_where_ds_programs_break() -> None:
    """pickaxe's decomposition still holds when only wood_plank's rule changes; DS's program
    hard-codes the old planks and is too long to re-synthesise from scratch."""
    new_book = RecipeBook(tuple("B" if i == 0 else "A" for i in range(25)))  # wood_plank = B
    assert new_book.recipe("wood_plank") == ("wood", "grass")
    outcome = {}
    for system in ("ds", "np"):
        from natprog.systems import new_library

        lib = new_library(system)
        teach(lib, ALL_A, curriculum(ALL_A, "pickaxe"))
        teach(lib, new_book, ["wood_plank"])
        result = solve(
            lib, new_book, EMPTY, "pickaxe", hint_for(new_book, "pickaxe"), proposer="naive"
        )
        outcome[system] = result.status
        if result.solved:
            _check_plan(new_book, "pickaxe", result.actions)
    assert outcome == {"ds": "failed", "np": "solved"}


def test_a_library_hit_reuses_the_known_decomposition_under_the_users_hint(taught) -> None:
    lib = taught("np", ALL_A, ["bread"])
    result = solve(lib, ALL_A, EMPTY, "bread", "bread please", proposer="naive")
    assert result.solved
    assert result.tree.hint == "bread please" and result.tree.entry is not None
    assert result.expansions < 2000  # found at length 1, not by enumeration
    before = len(lib)
    lib.learn(result.tree)
    assert len(lib) - before == len(result.tree.nodes())


def test_inner_search_never_recurses_into_a_goal_on_the_stack() -> None:
    lib = NPLibrary()
    clay_via_clay = (SubProblem("clay", "x"), A("input clay"), A("input sand"), A("craft"))
    lib.add(Decomposition("clay", "loop", clay_via_clay))
    result = solve(lib, ALL_A, EMPTY, "brick", "brick", proposer="naive", max_len=3)
    assert result.status == "failed"


@pytest.fixture(scope="module")
def hard_query() -> dict:
    """A search that runs for seconds: a big library, a foreign book, long sequences."""
    from natprog.systems import new_library

    b = book(1, 0.5)
    lib = new_library("np")
    for leaf in ("bread", "clock", "house"):
        teach(lib, b, curriculum(b, leaf))
    other = book(2, 0.5)
    return dict(
        library=lib,
        book=other,
        state=EMPTY,
        goal="bread",
        hint=hint_for(other, "bread"),
        proposer="naive",
        max_len=12,
    )


def test_budget_in_expansions_is_deterministic(hard_query) -> None:
    runs = [solve(**hard_query, timeout=None, max_expansions=20_000) for _ in range(2)]
    assert [r.status for r in runs] == ["timeout", "timeout"]
    assert runs[0].expansions == runs[1].expansions == 20_000


def test_timeout_stops_a_long_search(hard_query) -> None:
    result = solve(**hard_query, timeout=0.3)
    assert result.status == "timeout"
    # Without the deadline it would search for seconds and end solved or failed; how soon it
    # stops is bench/RESULTS.md §4's figure, a test only needs it stopped well short of that.
    assert result.seconds < 5.0


def test_cancel_stops_a_long_search(hard_query) -> None:
    flag = threading.Event()
    threading.Timer(0.2, flag.set).start()
    t0 = time.monotonic()
    result = solve(**hard_query, timeout=None, cancelled=flag.is_set)
    assert result.status == "cancelled"
    assert time.monotonic() - t0 < 5.0  # the cancel latency is bench/RESULTS.md §4's


def test_bad_problems_are_refused() -> None:
    with pytest.raises(ValueError, match="raw material"):
        solve(NPLibrary(), ALL_A, EMPTY, "wood", "wood")
    with pytest.raises(ValueError, match="unknown item"):
        solve(NPLibrary(), ALL_A, EMPTY, "dragon", "x")
    with pytest.raises(ValueError, match="empty"):
        solve(NPLibrary(), ALL_A, EMPTY, "brick", " ")


def test_the_sequence_of_beam_elements_is_fixed_before_the_inner_choices() -> None:
    """Regression: the literal enumeration tries (plank, paper) with every decomposition of
    plank before (plank, craft). Trying every continuation of plank's first decomposition
    first found a 9-action plan (two planks, then a bare craft of what it left in the slots)
    where the literal enumeration's is 6 actions."""
    lib = NPLibrary()
    steps = lambda *a: tuple(A(x) for x in a)  # noqa: E731
    lib.add(Decomposition("paper", "paper", steps("input wood_plank", "input grass", "craft")))
    lib.add(Decomposition("wood_plank", "plank", steps("input wood", "input wood", "craft")))
    two = ("input wood", "input wood", "craft") * 2 + ("input wood_plank", "input grass")
    lib.add(Decomposition("wood_plank", "two planks, one in a slot with grass", steps(*two)))
    kw = dict(proposer="naive", max_len=2, timeout=None)
    fast = solve(lib, ALL_A, EMPTY, "paper", "paper", **kw)
    slow = baseline_solve(lib, ALL_A, EMPTY, "paper", "paper", **kw)
    assert slow.actions == ["input wood", "input wood", "craft"] + [
        "input wood_plank", "input grass", "craft"
    ]  # fmt: skip
    assert fast.to_json()["tree"] == slow.to_json()["tree"]
