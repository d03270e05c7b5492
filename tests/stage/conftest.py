"""Shared fixtures: one EGL context for the whole folder (creating contexts
is slow on llvmpipe) and the two shipped actors."""

from __future__ import annotations

import pytest

from aria.actor import load_actor


@pytest.fixture(scope="session")
def ctx():
    from aria.stage.context import headless_context
    context = headless_context()
    yield context
    context.release()


@pytest.fixture(scope="session")
def giggio():
    return load_actor("giggio")


@pytest.fixture(scope="session")
def valquiria():
    return load_actor("valquiria")
