"""Analysis of study sessions, simulated or real, from one tidy table.

Every function takes a pandas DataFrame with one row per session and the columns
`condition`, `chain`, `generation`, `items_built`, `submissions`, `library_size` (the library
the session started with, counted as the paper does: unique successful interactions, see
`natprog.systems.unique_size`), so the study server can call them on real data unchanged.
Paired comparisons also need `seed` (or `batch`) to match sessions across conditions.
"""

from natprog.analysis.bootstrap import bootstrap_ci, cluster_bootstrap_ci, summarise
from natprog.analysis.paired import paired_comparisons
from natprog.analysis.regression import effort_effects, generation_trends
from natprog.analysis.report import REQUIRED_COLUMNS, analyse, check_sessions

__all__ = [
    "REQUIRED_COLUMNS",
    "analyse",
    "bootstrap_ci",
    "check_sessions",
    "cluster_bootstrap_ci",
    "effort_effects",
    "generation_trends",
    "paired_comparisons",
    "summarise",
]
