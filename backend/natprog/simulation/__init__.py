"""The simulated study of the paper: idealised users teaching DS and NP along chains."""

from natprog.craftlite import generation_seed
from natprog.simulation.design import ChainSpec, run_chain
from natprog.simulation.runner import Design, check_writable, run_design, write_results
from natprog.simulation.user import SessionConfig, SessionResult, SimulatedSession

__all__ = [
    "ChainSpec",
    "Design",
    "SessionConfig",
    "SessionResult",
    "SimulatedSession",
    "check_writable",
    "generation_seed",
    "run_chain",
    "run_design",
    "write_results",
]
