"""RQ1's paired comparisons: conditions compared on seed-matched sessions.

The chains of one batch share the seed of each generation (its goals and recipe book), so a
session of one condition has a twin in every other condition. The paper compares conditions
with paired t-tests over those twins. Twins of one pair of chains are not independent — a
chain's library carries over from one generation to the next — so the clustered version
first averages the differences of each pair of chains and tests those averages, one per pair.
Both are reported; where they differ, the clustered one is the one that respects the design.
"""

from __future__ import annotations

from itertools import combinations

import numpy as np
import pandas as pd
from scipy import stats

from natprog.analysis.bootstrap import cluster_bootstrap_ci

PAIRED_COLUMNS = (
    "a", "b", "method", "n", "n_chain_pairs", "mean_diff", "ci_low", "ci_high", "t", "df", "p",
)  # fmt: skip


def _pair_key(sessions: pd.DataFrame) -> list[str]:
    """Columns that identify a twin across conditions: the generation's seed when the table
    has it, else (batch, generation) or (r, batch, generation) for a simulation."""
    if "seed" in sessions:
        return [c for c in ("r", "seed", "generation") if c in sessions]
    if "batch" in sessions:
        return [c for c in ("r", "batch", "generation") if c in sessions]
    raise ValueError("paired comparisons need a 'seed' or a 'batch' column to match sessions")


def _t(diffs: np.ndarray) -> tuple[float, float, float, float, float]:
    """(t, df, p, ci_low, ci_high) of a one-sample t-test of the mean difference against 0."""
    n = diffs.size
    mean = float(diffs.mean())
    if n < 2:
        return float("nan"), float(n - 1), float("nan"), float("nan"), float("nan")
    se = float(diffs.std(ddof=1)) / np.sqrt(n)
    half = float(stats.t.ppf(0.975, n - 1)) * se
    if se == 0:
        return float("nan"), float(n - 1), float("nan"), mean, mean
    t = mean / se
    p = float(2 * stats.t.sf(abs(t), n - 1))
    return float(t), float(n - 1), p, mean - half, mean + half


def matched(sessions: pd.DataFrame, a: str, b: str, value: str = "items_built") -> pd.DataFrame:
    """One row per twin: the key, the two chains, and `value` under a and under b."""
    key = _pair_key(sessions)
    cols = [*key, "chain", value]
    left = sessions.loc[sessions["condition"] == a, cols]
    right = sessions.loc[sessions["condition"] == b, cols]
    pairs = left.merge(right, on=key, suffixes=("_a", "_b"))
    if pairs.duplicated(key).any():
        raise ValueError(
            f"several {a} or {b} sessions share one of {', '.join(key)}: they cannot be paired"
        )
    return pairs.assign(diff=pairs[f"{value}_a"] - pairs[f"{value}_b"])


def paired_comparisons(sessions: pd.DataFrame, value: str = "items_built") -> pd.DataFrame:
    """For every pair of conditions (a, b): mean of a − b over seed-matched sessions with
    the paper's paired t-test, and the same by pair of chains (t-test on chain-pair means,
    and a bootstrap over chain pairs)."""
    rows = []
    conditions = sorted(sessions["condition"].unique())
    for a, b in combinations(conditions, 2):
        pairs = matched(sessions, a, b, value)
        if pairs.empty:
            continue
        diffs = pairs["diff"].to_numpy(dtype=float)
        chain_pairs = pairs.groupby(["chain_a", "chain_b"])["diff"].mean().to_numpy(dtype=float)
        n_cp = len(chain_pairs)
        t, df, p, low, high = _t(diffs)
        rows.append(
            {"a": a, "b": b, "method": "paired t-test, sessions (paper)", "n": len(diffs),
             "n_chain_pairs": n_cp, "mean_diff": float(diffs.mean()), "ci_low": low,
             "ci_high": high, "t": t, "df": df, "p": p}
        )  # fmt: skip
        t, df, p, low, high = _t(chain_pairs)
        rows.append(
            {"a": a, "b": b, "method": "paired t-test, chain-pair means", "n": len(diffs),
             "n_chain_pairs": n_cp, "mean_diff": float(chain_pairs.mean()), "ci_low": low,
             "ci_high": high, "t": t, "df": df, "p": p}
        )  # fmt: skip
        mean, low, high = cluster_bootstrap_ci(
            pairs["diff"].to_numpy(dtype=float),
            (pairs["chain_a"] + "|" + pairs["chain_b"]).to_numpy(),
        )
        rows.append(
            {"a": a, "b": b, "method": "bootstrap over chain pairs", "n": len(diffs),
             "n_chain_pairs": n_cp, "mean_diff": mean, "ci_low": low, "ci_high": high,
             "t": float("nan"), "df": float("nan"), "p": float("nan")}
        )  # fmt: skip
    return pd.DataFrame(rows, columns=list(PAIRED_COLUMNS))
