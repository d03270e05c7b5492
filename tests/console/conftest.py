"""Fixtures for the console tests (the actors come from tests/conftest.py)."""

from __future__ import annotations

import pytest


@pytest.fixture(scope="session")
def gl(ctx):
    """The session's EGL context, by the name the console tests use."""
    return ctx
