"""The planner against the literal enumeration on random problems (see
`natprog.planning.differential`): no disagreement in status, actions or tree."""

from collections import Counter

from natprog.planning.differential import compare, random_case

CASES = 300  # ~20 s here; `bench/planner_differential.py` runs thousands


def test_random_problems_give_the_literal_enumerations_first_plan() -> None:
    seen: Counter[str] = Counter()
    disagreements = []
    for seed in range(CASES):
        outcome = compare(random_case(seed))
        if not outcome.compared:
            seen["baseline out of budget"] += 1
            continue
        seen[outcome.baseline["status"]] += 1
        if not outcome.agree:
            disagreements.append(
                (
                    seed,
                    outcome.planner["status"],
                    outcome.baseline["status"],
                    outcome.planner["actions"],
                    outcome.baseline["actions"],
                )
            )
    assert not disagreements, disagreements[:5]
    # The cases must exercise both answers, not only unsolvable problems.
    assert seen["solved"] >= CASES // 6 and seen["failed"] >= CASES // 6, seen
    assert seen["baseline out of budget"] <= CASES // 20, seen
