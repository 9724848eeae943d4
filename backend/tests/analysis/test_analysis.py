import numpy as np
import pandas as pd
import pytest

from natprog.analysis import (
    analyse,
    bootstrap_ci,
    check_sessions,
    effort_effects,
    generation_trends,
    summarise,
)


def test_bootstrap_of_a_constant_is_the_constant() -> None:
    assert bootstrap_ci([3.0] * 10) == (3.0, 3.0, 3.0)


def test_bootstrap_ci_matches_the_normal_approximation() -> None:
    x = np.random.default_rng(1).normal(5.0, 2.0, 400)
    mean, low, high = bootstrap_ci(x, n_boot=2000)
    half = 1.96 * x.std(ddof=1) / np.sqrt(len(x))
    assert mean == pytest.approx(x.mean())
    assert low < 5.0 < high
    assert (high - low) / 2 == pytest.approx(half, rel=0.15)


def test_bootstrap_is_reproducible_and_rejects_empty_input() -> None:
    x = [1, 2, 3, 5, 8]
    assert bootstrap_ci(x) == bootstrap_ci(x)
    with pytest.raises(ValueError):
        bootstrap_ci([])


def _chains(slopes: dict[str, float], n_chains: int = 8, generations: int = 12) -> pd.DataFrame:
    rng = np.random.default_rng(7)
    rows = []
    for condition, slope in slopes.items():
        for c in range(n_chains):
            intercept = 1.0 + rng.normal(0, 0.5)  # a random intercept per chain
            subs = rng.integers(5, 60, generations)
            for g in range(1, generations + 1):
                rows.append(
                    {
                        "condition": condition,
                        "chain": f"{condition}{c}",
                        "generation": g,
                        "items_built": intercept + slope * g + rng.normal(0, 0.3),
                        "submissions": int(subs[g - 1]),
                        "library_size": 10 * (g - 1),
                    }
                )
    return pd.DataFrame(rows)


def test_generation_trends_recover_known_slopes_and_their_difference() -> None:
    trends = generation_trends(_chains({"ds": 0.1, "np": 0.4}))
    slope = trends[trends.term == "slope"].set_index("condition")
    assert slope.loc["ds", "estimate"] == pytest.approx(0.1, abs=0.03)
    assert slope.loc["np", "estimate"] == pytest.approx(0.4, abs=0.03)
    assert (slope["model"] == "mixedlm").all()
    diff = trends[trends.term == "slope - slope[ds]"].iloc[0]
    assert diff["estimate"] == pytest.approx(0.3, abs=0.04)
    assert diff["ci_low"] > 0 and diff["p"] < 0.001


def test_effort_effects_recover_a_known_condition_difference() -> None:
    data = _chains({"ds": 0.0, "np": 0.0})
    data["items_built"] = (
        1.0 + 0.8 * np.log(data["submissions"]) + np.where(data["condition"] == "np", 0.5, 0.0)
    )
    data["items_built"] += np.random.default_rng(3).normal(0, 0.1, len(data))
    effects = effort_effects(data).set_index(["effort", "term"])
    assert effects.loc[("log_submissions", "log_submissions"), "estimate"] == pytest.approx(
        0.8, abs=0.05
    )
    assert effects.loc[("log_submissions", "np - ds"), "estimate"] == pytest.approx(0.5, abs=0.05)


def test_summarise_groups_and_orders() -> None:
    data = _chains({"ds": 0.1, "np": 0.4})
    s = summarise(data, ["condition", "generation"])
    assert len(s) == 24 and (s["n"] == 8).all()
    assert (s["ci_low"] <= s["mean"]).all() and (s["mean"] <= s["ci_high"]).all()


def test_simulation_tables_are_accepted_and_bad_tables_refused() -> None:
    sim = pd.DataFrame(
        {
            "r": [0.5] * 2,
            "batch": [1, 1],
            "system": ["ds", "np"],
            "proposer": ["distance"] * 2,
            "generation": [1, 1],
            "items_built": [2, 3],
            "submissions": [10, 9],
            "library_size": [0, 0],
        }
    )
    data = check_sessions(sim)
    assert list(data["condition"]) == ["ds", "np"] and data["chain"].nunique() == 2
    with pytest.raises(ValueError, match="lacks column"):
        check_sessions(sim.drop(columns=["items_built"]))


def test_analyse_writes_every_table_and_the_figure(tmp_path) -> None:
    written = analyse(_chains({"ds": 0.1, "np": 0.4}, n_chains=3), tmp_path)
    for path in written.values():
        assert path.exists() and path.stat().st_size > 0
    assert pd.read_csv(written["by_condition"])["condition"].tolist() == ["ds", "np"]
