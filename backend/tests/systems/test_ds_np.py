import pytest

from natprog.craftlite import book, curriculum, hint_for, parse_action
from natprog.systems import (
    Call,
    Decomposition,
    DSLibrary,
    LibraryError,
    NPLibrary,
    PlanNode,
    Program,
    SubProblem,
    library_from_json,
    load_library,
    problem,
    save_library,
)

A = parse_action


def _plank_tree() -> PlanNode:
    return PlanNode("wood_plank", "plank from wood", [A("input wood"), A("input wood"), A("craft")])


def test_ds_programs_flatten_through_calls() -> None:
    lib = DSLibrary()
    p = lib.add(Program("wood_plank", "plank", (A("input wood"), A("input wood"), A("craft"))))
    q = lib.add(
        Program(
            "wood_stick",
            "stick",
            (Call(p), Call(p), A("input wood_plank"), A("input wood_plank"), A("craft")),
        )
    )
    assert len(lib.flattened(q)) == 9
    assert lib.tree(q).actions() == list(lib.flattened(q))


def test_ds_calls_must_point_backwards() -> None:
    lib = DSLibrary()
    with pytest.raises(ValueError, match="not defined before"):
        lib.add(Program("wood_plank", "x", (Call(0),)))


def test_ds_learns_one_program_with_subprograms_as_calls() -> None:
    lib = DSLibrary()
    [p] = lib.learn(_plank_tree())
    tree = PlanNode(
        "wood_stick",
        "stick",
        [lib.tree(p), lib.tree(p), A("input wood_plank"), A("input wood_plank"), A("craft")],
    )
    [q] = lib.learn(tree)
    assert lib.entries[q].steps[:2] == (Call(p), Call(p))


def test_np_learns_every_height_two_subtree() -> None:
    plank = _plank_tree()
    stick = PlanNode(
        "wood_stick",
        "stick from planks",
        [plank, _plank_tree(), A("input wood_plank"), A("input wood_plank"), A("craft")],
    )
    lib = NPLibrary()
    added = lib.learn(stick)
    assert len(added) == 3  # two plank nodes and the stick node; never the whole tree
    top = lib.entries[added[-1]]
    assert top.goal == "wood_stick"
    assert top.steps[:2] == (SubProblem("wood_plank", "plank from wood"),) * 2
    # The same plank decomposition learnt twice counts twice.
    [plank_candidate] = lib.candidates("wood_plank")
    assert plank_candidate.count == 2


def test_np_candidates_are_distinct_by_goal_and_steps_ignoring_sub_hints() -> None:
    lib = NPLibrary()
    lib.add(
        Decomposition(
            "brick",
            "h1",
            (
                SubProblem("clay", "a"),
                SubProblem("clay", "a"),
                A("input clay"),
                A("input clay"),
                A("craft"),
            ),
        )
    )
    lib.add(
        Decomposition(
            "brick",
            "h2",
            (
                SubProblem("clay", "b"),
                SubProblem("clay", "b"),
                A("input clay"),
                A("input clay"),
                A("craft"),
            ),
        )
    )
    [c] = lib.candidates("brick")
    assert c.count == 2 and c.last == 1 and c.hint == "h2"


def test_libraries_round_trip_through_json_and_files(tmp_path) -> None:
    b = book(2, 0.5)
    np_lib = NPLibrary()
    for item in curriculum(b, "hut"):
        np_lib.add(Decomposition(item, hint_for(b, item), (A("craft"),), {"generation": 1}))
    ds_lib = DSLibrary()
    ds_lib.add(Program("wood_plank", "p", (A("input wood"), A("input wood"), A("craft")), {"s": 1}))
    ds_lib.add(Program("wood_stick", "s", (Call(0), Call(0))))
    for lib in (np_lib, ds_lib):
        assert library_from_json(lib.to_json()).to_json() == lib.to_json()
        path = tmp_path / f"{lib.system}.json"
        save_library(lib, path)
        assert load_library(path, lib.system).to_json() == lib.to_json()


def test_invalid_library_files_are_refused_with_a_reason(tmp_path) -> None:
    bad = tmp_path / "bad.json"
    bad.write_text("{not json")
    with pytest.raises(LibraryError, match="not valid JSON"):
        load_library(bad, "np")
    bad.write_text('{"system": "np", "entries": [{"goal": "dragon", "steps": ["craft"]}]}')
    with pytest.raises(LibraryError, match="unknown item 'dragon'"):
        load_library(bad, "np")
    bad.write_text('{"system": "ds", "entries": []}')
    with pytest.raises(LibraryError, match="a np library is needed"):
        load_library(bad, "np")
    with pytest.raises(LibraryError, match="does not exist"):
        load_library(tmp_path / "missing.json", "np")
    assert len(load_library(tmp_path / "missing.json", "np", missing_ok=True)) == 0


def test_search_problems_are_checked() -> None:
    assert problem("brick", "  with clay ") == SubProblem("brick", "with clay")
    with pytest.raises(ValueError, match="raw material"):
        problem("wood", "x")
    with pytest.raises(ValueError, match="empty"):
        problem("brick", "   ")
    with pytest.raises(ValueError, match="at most 500"):
        problem("brick", "x" * 501)


def test_plan_tree_json_round_trip() -> None:
    tree = PlanNode("wood_stick", "s", [_plank_tree(), A("craft")], entry=4)
    assert PlanNode.from_json(tree.to_json()).to_json() == tree.to_json()
    assert tree.actions() == [*_plank_tree().actions(), A("craft")]


def test_library_size_counts_unique_successful_interactions_the_library_keeps_repeats() -> None:
    from natprog.craftlite import parse_action
    from natprog.systems import Decomposition, NPLibrary, unique_size

    lib = NPLibrary()
    plank = tuple(parse_action(a) for a in ("input wood", "input wood", "craft"))
    for _ in range(3):  # learnt three times: the inner proposer's frequency is 3
        lib.add(Decomposition("wood_plank", "make a plank", plank, {"session": 1}))
    lib.add(Decomposition("wood_plank", "plank please", plank))
    assert len(lib) == 4 and lib.candidates("wood_plank")[0].count == 4
    assert unique_size(lib) == 2
    assert unique_size(lib.to_json()["entries"]) == 2
