"""Percentile bootstrap confidence intervals (the paper's error bars: 95 %, 1000 resamples).

The paper resamples sessions. Sessions of one chain are not independent (each inherits the
library of the one before), so `summarise` also gives the interval from resampling whole
chains (`chain_ci_low`, `chain_ci_high`), which respects the design; where the two differ,
the chain interval is the honest one.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import pandas as pd

N_BOOT = 1000


def bootstrap_ci(
    values: Sequence[float] | np.ndarray,
    n_boot: int = N_BOOT,
    level: float = 0.95,
    seed: int = 0,
) -> tuple[float, float, float]:
    """(mean, low, high) of the mean of `values`; a fixed seed keeps reports reproducible."""
    x = np.asarray(values, dtype=float)
    if x.size == 0:
        raise ValueError("no values to bootstrap")
    rng = np.random.default_rng(seed)
    means = rng.choice(x, size=(n_boot, x.size), replace=True).mean(axis=1)
    alpha = (1.0 - level) / 2.0
    low, high = np.quantile(means, [alpha, 1.0 - alpha])
    return float(x.mean()), float(low), float(high)


def cluster_bootstrap_ci(
    values: Sequence[float] | np.ndarray,
    clusters: Sequence[object] | np.ndarray,
    n_boot: int = N_BOOT,
    level: float = 0.95,
    seed: int = 0,
) -> tuple[float, float, float]:
    """(mean, low, high) of the mean of `values`, resampling whole clusters (chains).

    Each resample draws as many clusters as there are, with replacement, and takes the mean
    of all their values (clusters of unequal size weigh by their size, as in the mean)."""
    x = np.asarray(values, dtype=float)
    if x.size == 0:
        raise ValueError("no values to bootstrap")
    labels, index = np.unique(np.asarray(clusters).astype(str), return_inverse=True)
    sums = np.bincount(index, weights=x, minlength=len(labels))
    sizes = np.bincount(index, minlength=len(labels)).astype(float)
    rng = np.random.default_rng(seed)
    draws = rng.integers(0, len(labels), size=(n_boot, len(labels)))
    means = sums[draws].sum(axis=1) / sizes[draws].sum(axis=1)
    alpha = (1.0 - level) / 2.0
    low, high = np.quantile(means, [alpha, 1.0 - alpha])
    return float(x.mean()), float(low), float(high)


def summarise(
    sessions: pd.DataFrame,
    by: Sequence[str],
    value: str = "items_built",
    n_boot: int = N_BOOT,
    seed: int = 0,
) -> pd.DataFrame:
    """Mean and bootstrap CI of `value` for each group of `by`, one row per group: over
    sessions (the paper's) and, when the table has a `chain` column, over chains."""
    rows = []
    chains = "chain" in sessions
    for key, group in sessions.groupby(list(by), sort=True):
        mean, low, high = bootstrap_ci(group[value].to_numpy(), n_boot=n_boot, seed=seed)
        keys = key if isinstance(key, tuple) else (key,)
        row = {
            **dict(zip(by, keys, strict=True)),
            "n": len(group),
            "mean": mean,
            "ci_low": low,
            "ci_high": high,
        }
        if chains:
            _, c_low, c_high = cluster_bootstrap_ci(
                group[value].to_numpy(), group["chain"].to_numpy(), n_boot=n_boot, seed=seed
            )
            row |= {"n_chains": group["chain"].nunique(), "chain_ci_low": c_low,
                    "chain_ci_high": c_high}  # fmt: skip
        rows.append(row)
    extra = ["n_chains", "chain_ci_low", "chain_ci_high"] if chains else []
    return pd.DataFrame(rows, columns=[*by, "n", "mean", "ci_low", "ci_high", *extra])
