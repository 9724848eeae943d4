from natprog.craftlite import PLANNER_ACTIONS, parse_action
from natprog.planning.propose import inner_propose, outer_beam, rank_entries
from natprog.systems import Call, Decomposition, DSLibrary, NPLibrary, Program, SubProblem

A = parse_action
CRAFT = A("craft")


def _np(entries: list[tuple[str, str, tuple]]) -> NPLibrary:
    return NPLibrary([Decomposition(g, h, s) for g, h, s in entries])


def test_naive_ranks_by_recency_and_distance_adds_similarity() -> None:
    hints = ["old", "middle", "new"]
    assert rank_entries(hints, "naive", "q") == [2, 1, 0]
    sim = {"old": 1.0, "middle": 0.0, "new": 0.0}
    # old: 1.0 + 0.0, middle: 0 + 0.5, new: 0 + 1.0 -> tie between old and new, newer first
    assert rank_entries(hints, "distance", "q", sim) == [2, 0, 1]
    sim["old"] = 1.2
    assert rank_entries(hints, "distance", "q", sim)[0] == 0


def test_np_beam_keeps_one_sub_problem_per_goal_then_the_primitives() -> None:
    lib = _np(
        [
            (
                f"g{i % 3}".replace("g0", "clay").replace("g1", "sand").replace("g2", "fire"),
                f"h{i}",
                (CRAFT,),
            )
            for i in range(6)
        ]
    )
    beam = outer_beam(lib, "naive", "q", beam_size=12)
    subs = [b for b in beam if isinstance(b, SubProblem)]
    assert [s.goal for s in subs] == ["fire", "sand", "clay"]  # newest first, one per goal
    assert subs[0].hint == "h5"
    assert beam[len(subs) :] == list(PLANNER_ACTIONS)


def test_beam_is_cut_at_k_entries() -> None:
    lib = DSLibrary()
    for i in range(20):
        lib.add(
            Program("wood_plank", f"h{i}", (A("input wood"),) * (i % 2 + 1) + (CRAFT,) * (i + 1))
        )
    beam = outer_beam(lib, "naive", "q", beam_size=12)
    calls = [b for b in beam if isinstance(b, Call)]
    assert len(calls) == 12 and calls[0] == Call(19)
    assert len(beam) == 12 + 30


def test_ds_beam_drops_programs_that_do_the_same_thing() -> None:
    lib = DSLibrary()
    body = (A("input wood"), A("input wood"), CRAFT)
    lib.add(Program("wood_plank", "a", body))
    lib.add(Program("wood_plank", "b", body))
    assert [b for b in outer_beam(lib, "naive", "q") if isinstance(b, Call)] == [Call(1)]


def test_inner_propose_weighs_recency_over_frequency() -> None:
    often = (A("input sand"), A("input sand"), CRAFT)
    once = (A("input stone"), A("input stone"), CRAFT)
    newest = (A("input sand"), A("input stone"), CRAFT)
    lib = _np(
        [
            ("glass", "x", often),
            ("glass", "x", often),
            ("glass", "x", often),
            ("glass", "x", once),
            ("glass", "x", newest),
        ]
    )
    # candidates by newest occurrence: often (2), once (3), newest (4)
    # scores: often 0.8*0 + 0.2*1 = 0.2, once 0.8*0.5 + 0 = 0.4, newest 0.8*1 + 0 = 0.8
    order = [c.steps for c in inner_propose(lib, "glass", frozenset({"glass"}))]
    assert order == [newest, once, often]


def test_frequency_breaks_near_ties_of_recency() -> None:
    a = (A("input sand"), A("input sand"), CRAFT)
    b = (A("input stone"), A("input stone"), CRAFT)
    lib = _np(
        [
            ("glass", "x", b),
            ("glass", "x", a),
            ("glass", "x", a),
            ("glass", "x", a),
            ("glass", "x", b),
        ]
    )
    # b newest (1.0*0.8 + 0) = 0.8 vs a (0*0.8 + 1*0.2) = 0.2: recency still wins
    assert inner_propose(lib, "glass", frozenset({"glass"}))[0].steps == b


def test_inner_propose_skips_decompositions_recursing_into_the_stack() -> None:
    loop = (SubProblem("brick", "b"), A("craft"))
    fine = (A("input sand"), A("input pickaxe"), CRAFT)
    lib = _np([("clay", "x", loop), ("clay", "y", fine)])
    assert [c.steps for c in inner_propose(lib, "clay", frozenset({"clay", "brick"}))] == [fine]
    assert len(inner_propose(lib, "clay", frozenset({"clay"}))) == 2
