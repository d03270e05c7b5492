"""Fixtures of the end-to-end tests: a score cache of the session's own,
shared with the child processes through ARIA_CACHE_DIR."""

from __future__ import annotations


import pytest


@pytest.fixture(scope="session")
def e2e_cache(aria_cache):
    return aria_cache
