"""The real all-MiniLM-L6-v2 model, loaded once for the whole test session.

Tests that count encodings get a fresh Embedder (own cache and counters) that shares the
already loaded model, so the ~5 s load is paid once however many tests run.
"""

from __future__ import annotations

import pytest

from natprog.embeddings import Embedder, default_embedder
from natprog.embeddings.model import Encoder


@pytest.fixture(scope="session")
def model() -> Encoder:
    return default_embedder().model


@pytest.fixture
def fresh(model: Encoder) -> Embedder:
    return Embedder(loader=lambda: model)
