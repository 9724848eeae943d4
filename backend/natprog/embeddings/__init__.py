"""Sentence embeddings (all-MiniLM-L6-v2) for the distance proposer and goal suggestion.

Importing this package is cheap: the model, and torch with it, is loaded on first use.
"""

from natprog.embeddings.embedder import Embedder, default_embedder
from natprog.embeddings.goals import item_phrase, library_similarity, suggest_goal
from natprog.embeddings.model import MODEL_NAME, ModelUnavailable, load_model

__all__ = [
    "MODEL_NAME",
    "Embedder",
    "ModelUnavailable",
    "default_embedder",
    "item_phrase",
    "library_similarity",
    "load_model",
    "suggest_goal",
]
