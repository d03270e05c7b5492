"""Fixtures for the console tests: the shipped actors, one EGL context."""

from __future__ import annotations

import pytest

from aria.actor import load_actor


@pytest.fixture(scope="session")
def giggio():
    return load_actor("giggio")


@pytest.fixture(scope="session")
def valquiria():
    return load_actor("valquiria")


@pytest.fixture(scope="session")
def gl():
    from aria.stage.context import headless_context
    context = headless_context()
    yield context
    context.release()
