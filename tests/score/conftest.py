"""Fixtures of the score tests: each real score parsed once per session,
through a cache folder of the session's own (the user's cache untouched)."""

from __future__ import annotations

import pytest

from score_fixtures import shared


@pytest.fixture(scope="session")
def score_cache(aria_cache):
    return aria_cache


@pytest.fixture(scope="session")
def loaded(score_cache):
    """name → (Score, tracks) for the five shared scores, loaded on demand."""
    from aria.intelligence.score.cache import load_score
    cache: dict = {}

    def get(name: str):
        if name not in cache:
            cache[name] = load_score(shared(name))
        return cache[name]
    return get


@pytest.fixture(scope="session")
def actors(giggio, valquiria):
    return {"giggio": giggio, "valquiria": valquiria}


