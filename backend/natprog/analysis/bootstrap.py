"""Percentile bootstrap confidence intervals (the paper's error bars: 95 %, 1000 resamples)."""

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


def summarise(
    sessions: pd.DataFrame,
    by: Sequence[str],
    value: str = "items_built",
    n_boot: int = N_BOOT,
    seed: int = 0,
) -> pd.DataFrame:
    """Mean and bootstrap CI of `value` for each group of `by`, one row per group."""
    rows = []
    for key, group in sessions.groupby(list(by), sort=True):
        mean, low, high = bootstrap_ci(group[value].to_numpy(), n_boot=n_boot, seed=seed)
        keys = key if isinstance(key, tuple) else (key,)
        rows.append(
            {
                **dict(zip(by, keys, strict=True)),
                "n": len(group),
                "mean": mean,
                "ci_low": low,
                "ci_high": high,
            }
        )
    return pd.DataFrame(rows, columns=[*by, "n", "mean", "ci_low", "ci_high"])
