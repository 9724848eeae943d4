from __future__ import annotations

import os
import threading

import numpy as np
import pytest

from natprog.embeddings import Embedder, default_embedder
from natprog.embeddings.model import Encoder


def test_each_distinct_text_is_encoded_once(fresh: Embedder) -> None:
    first = fresh.embed(["make clay", "make sand", "make clay"])
    assert first.shape == (3, 384)
    assert (fresh.encoded, fresh.batches) == (2, 1)
    np.testing.assert_array_equal(first[0], first[2])

    second = fresh.embed(["make sand", "make fire"])
    assert (fresh.encoded, fresh.batches) == (3, 2)  # only "make fire" was new
    np.testing.assert_array_equal(second[0], first[1])

    fresh.embed(["make fire", "make clay", "make sand"])
    fresh.similarity_map("make clay", ["make sand", "make fire"])
    assert (fresh.encoded, fresh.batches) == (3, 2)  # everything came from the cache


def test_rows_are_unit_length_and_match_an_uncached_encoding(
    fresh: Embedder, model: Encoder
) -> None:
    texts = ["craft brick with clay and clay", "a bed to sleep in", "x"]
    rows = fresh.embed(texts)
    np.testing.assert_allclose(np.linalg.norm(rows, axis=1), 1.0, atol=1e-5)
    # Encoding a text in a batch with others must give the vector it gets on its own.
    alone = Embedder(loader=lambda: model).embed([texts[1]])[0]
    np.testing.assert_allclose(rows[1], alone, atol=1e-4)


def test_returned_arrays_do_not_alias_the_cache(fresh: Embedder) -> None:
    rows = fresh.embed(["make paper"])
    rows *= 0.0
    again = fresh.embed(["make paper"])
    assert np.linalg.norm(again[0]) == pytest.approx(1.0, abs=1e-5)


def test_empty_input_has_the_model_dimension(fresh: Embedder) -> None:
    assert fresh.embed([]).shape == (0, 384)
    assert fresh.encoded == 0


def test_a_bare_string_is_refused(fresh: Embedder) -> None:
    with pytest.raises(TypeError):
        fresh.embed("make clay")  # type: ignore[arg-type]
    with pytest.raises(TypeError):
        fresh.similarity_map("make clay", "make sand")


def test_similarity_ranks_the_matching_recipe_first(fresh: Embedder) -> None:
    scores = fresh.similarity_map(
        "make a brick from clay",
        ["craft brick with clay and clay", "craft bread with flour and oven"],
    )
    brick = scores["craft brick with clay and clay"]
    assert brick > scores["craft bread with flour and oven"] + 0.3
    assert all(-1.0 <= s <= 1.0 for s in scores.values())


def test_similarity_map_is_keyed_by_distinct_texts(fresh: Embedder) -> None:
    scores = fresh.similarity_map("weave cloth", ["weave cloth", "bake bread", "weave cloth"])
    assert list(scores) == ["weave cloth", "bake bread"]
    assert scores["weave cloth"] == pytest.approx(1.0, abs=1e-5)
    assert scores["bake bread"] < 0.9


def test_similarity_map_of_nothing_does_not_load_the_model() -> None:
    def refuse() -> Encoder:
        raise AssertionError("the model must not be loaded for an empty library")

    assert Embedder(loader=refuse).similarity_map("make clay", []) == {}


def test_most_similar(fresh: Embedder) -> None:
    best, score = fresh.most_similar(
        "I want something to tell the time",
        ["craft bread with flour and fire", "make a clock from gears", "weave some cloth"],
    )
    assert best == "make a clock from gears"
    assert 0.0 < score <= 1.0
    with pytest.raises(ValueError):
        fresh.most_similar("anything", [])


def test_concurrent_callers_load_once_and_encode_once(model: Encoder) -> None:
    loads = []

    def load() -> Encoder:
        loads.append(1)
        return model

    embedder = Embedder(loader=load)
    texts = [f"craft item number {i}" for i in range(40)]
    barrier = threading.Barrier(8)
    errors: list[BaseException] = []

    def worker() -> None:
        try:
            barrier.wait()
            embedder.embed(texts)
        except BaseException as err:  # surfaced below: a thread's exception is otherwise lost
            errors.append(err)

    threads = [threading.Thread(target=worker) for _ in range(8)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert not errors
    assert len(loads) == 1
    assert embedder.encoded == len(texts)
    assert embedder.batches == 1


def test_the_model_is_loaded_offline(model: Encoder) -> None:
    # Set before the first load, so the hub library never tries the network.
    assert os.environ["HF_HUB_OFFLINE"] == "1"
    assert os.environ["TRANSFORMERS_OFFLINE"] == "1"


def test_default_embedder_is_a_singleton() -> None:
    assert default_embedder() is default_embedder()
