"""The three programming systems (DP, DS, NP) and their libraries."""

from natprog.systems.dp import DPError, DPLibrary, Macro, RunResult
from natprog.systems.ds import DSLibrary, Program
from natprog.systems.library import (
    Library,
    LibraryError,
    entry_key,
    library_from_json,
    load_library,
    new_library,
    save_library,
    unique_size,
)
from natprog.systems.np import Decomposition, NPLibrary, problem
from natprog.systems.steps import Call, PlanNode, SubProblem, check_hint

__all__ = [
    "Call",
    "DPError",
    "DPLibrary",
    "DSLibrary",
    "Decomposition",
    "Library",
    "LibraryError",
    "Macro",
    "NPLibrary",
    "PlanNode",
    "Program",
    "RunResult",
    "SubProblem",
    "check_hint",
    "entry_key",
    "library_from_json",
    "load_library",
    "new_library",
    "problem",
    "save_library",
    "unique_size",
]
