"""Fixtures of the end-to-end tests: a score cache of the session's own,
shared with the child processes through ARIA_CACHE_DIR."""

from __future__ import annotations

import os

import pytest


@pytest.fixture(scope="session")
def e2e_cache(tmp_path_factory):
    folder = tmp_path_factory.mktemp("aria-e2e-cache")
    old = os.environ.get("ARIA_CACHE_DIR")
    os.environ["ARIA_CACHE_DIR"] = str(folder)
    yield folder
    if old is None:
        os.environ.pop("ARIA_CACHE_DIR", None)
    else:
        os.environ["ARIA_CACHE_DIR"] = old
