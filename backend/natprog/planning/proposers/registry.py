"""The registered proposers, by name: the one list every part of the system reads."""

from __future__ import annotations

from natprog.planning.proposers.base import Proposer
from natprog.planning.proposers.distance import Distance
from natprog.planning.proposers.llm import DistanceLLM
from natprog.planning.proposers.naive import Naive

_REGISTRY: dict[str, Proposer] = {}


def register(proposer: Proposer) -> None:
    if proposer.name in _REGISTRY:
        raise ValueError(f"proposer {proposer.name!r} is registered twice")
    _REGISTRY[proposer.name] = proposer


def names() -> tuple[str, ...]:
    """Every registered proposer, in registration order."""
    return tuple(_REGISTRY)


def available() -> tuple[str, ...]:
    """The proposers that need nothing outside this process."""
    return tuple(n for n, p in _REGISTRY.items() if p.offline)


def get(name: str) -> Proposer:
    try:
        return _REGISTRY[name]
    except KeyError:
        raise ValueError(
            f"unknown proposer {name!r} (proposers are {', '.join(_REGISTRY)})"
        ) from None


register(Naive())
register(Distance())
register(DistanceLLM())
