"""Analysis of study sessions, simulated or real, from one tidy table.

Every function takes a pandas DataFrame with one row per session and the columns
`condition`, `chain`, `generation`, `items_built`, `submissions`, `library_size` (the library
the session started with), so the study server can call them on real data unchanged.
"""

from natprog.analysis.bootstrap import bootstrap_ci, summarise
from natprog.analysis.regression import effort_effects, generation_trends
from natprog.analysis.report import REQUIRED_COLUMNS, analyse, check_sessions

__all__ = [
    "REQUIRED_COLUMNS",
    "analyse",
    "bootstrap_ci",
    "check_sessions",
    "effort_effects",
    "generation_trends",
    "summarise",
]
