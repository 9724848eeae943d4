"""Cached, thread-safe sentence embeddings.

The same few hundred hints (library entries, the teacher's wording) are compared again and
again — every search of every participant ranks the whole library — so each distinct text is
encoded once per process and then served from a cache. The study server calls this from
several request threads; one lock guards both the lazy model load and the cache, so the model
is loaded exactly once and a text is never encoded twice by a race.
"""

from __future__ import annotations

import threading
from collections.abc import Callable, Iterable, Sequence

import numpy as np

from natprog.embeddings.model import Encoder, load_model


class Embedder:
    """Unit-length sentence vectors, with the model loaded on first use.

    The cache is unbounded on purpose: a vector is 384 float32 (1.5 kB), so even a study's
    worth of distinct hints stays within a few MB, while evicting would make the cost of a
    search depend on what other participants asked before.
    """

    def __init__(self, loader: Callable[[], Encoder] = load_model) -> None:
        self._loader = loader
        self._model: Encoder | None = None
        self._cache: dict[str, np.ndarray] = {}
        self._lock = threading.Lock()
        self.encoded = 0  # texts actually passed to the model (cache misses), for tests and stats
        self.batches = 0  # calls into the model

    @property
    def loaded(self) -> bool:
        return self._model is not None

    @property
    def model(self) -> Encoder:
        """The model, loaded now if need be: call it behind a spinner to hide the wait.

        Also lets a second embedder share an already loaded model (`Embedder(lambda: m)`)
        while keeping its own cache and counters.
        """
        with self._lock:
            return self._ensure_model()

    def _ensure_model(self) -> Encoder:
        if self._model is None:
            self._model = self._loader()
        return self._model

    def _encode_missing(self, texts: Iterable[str]) -> None:
        """Encode, in one batch, the distinct texts not cached yet. Caller holds the lock."""
        missing = [t for t in dict.fromkeys(texts) if t not in self._cache]
        if not missing:
            return
        vectors = self._ensure_model().encode(
            missing, normalize_embeddings=True, convert_to_numpy=True, show_progress_bar=False
        )
        vectors = np.asarray(vectors, dtype=np.float32)
        for text, vector in zip(missing, vectors, strict=True):
            vector.setflags(write=False)  # shared by every caller: nobody may scale it in place
            self._cache[text] = vector
        self.encoded += len(missing)
        self.batches += 1

    def embed(self, texts: Sequence[str]) -> np.ndarray:
        """One unit-length row per text, in order (duplicates encoded once)."""
        _reject_bare_string(texts)
        with self._lock:
            self._encode_missing(texts)
            if not texts:
                dim = self._ensure_model().get_embedding_dimension()
                return np.empty((0, dim or 0), dtype=np.float32)
            return np.stack([self._cache[t] for t in texts])

    def similarity_map(self, query: str, texts: Iterable[str]) -> dict[str, float]:
        """Cosine similarity of each distinct text to `query`.

        This is the `similarity` argument of `planning.search.solve`. No texts, no model load:
        an empty library must not cost seconds of start-up.
        """
        _reject_bare_string(texts)
        distinct = list(dict.fromkeys(texts))
        if not distinct:
            return {}
        vectors = self.embed([query, *distinct])
        scores = vectors[1:] @ vectors[0]
        return {t: float(s) for t, s in zip(distinct, scores, strict=True)}

    def most_similar(self, query: str, candidates: Sequence[str]) -> tuple[str, float]:
        """The candidate closest to `query` and its score; the first one wins a tie."""
        _reject_bare_string(candidates)
        if not candidates:
            raise ValueError("most_similar needs at least one candidate")
        scores = self.similarity_map(query, candidates)
        best = max(dict.fromkeys(candidates), key=lambda c: scores[c])
        return best, scores[best]


def _reject_bare_string(texts: object) -> None:
    """A str is a Sequence[str] too; embedding its characters one by one is never intended."""
    if isinstance(texts, str):
        raise TypeError("expected a sequence of texts, got a single str")


_default: Embedder | None = None
_default_lock = threading.Lock()


def default_embedder() -> Embedder:
    """The process-wide embedder, so the model and the cache are shared by every caller."""
    global _default
    with _default_lock:
        if _default is None:
            _default = Embedder()
        return _default
