"""Fixtures for the core tests and for every folder: the shipped actors and
one EGL context per session (creating contexts is slow on llvmpipe).
Helpers live in core_fixtures.py, a name no sub-folder's conftest can shadow."""

from __future__ import annotations

import os

import pytest

from aria.actions.actionfile import load_action_file
from aria.actor import load_actor
from aria.expressions import ExpressionTable

from core_fixtures import DATA, plain_expressions
from xvfb_server import start_xvfb, stop_xvfb


@pytest.fixture(scope="session")
def giggio():
    return load_actor("giggio")


@pytest.fixture(scope="session")
def valquiria():
    return load_actor("valquiria")


@pytest.fixture(scope="session")
def ctx():
    """A headless (EGL) OpenGL context for the session."""
    from aria.stage.context import headless_context
    context = headless_context()
    yield context
    context.release()


@pytest.fixture
def expressions() -> ExpressionTable:
    return plain_expressions()


@pytest.fixture
def tabela_i3(expressions):
    return load_action_file(DATA / "tabela_I3.txt", lambda e: expressions.resolve(e) is not None)


@pytest.fixture(scope="module")
def display():
    """A fresh Xvfb for one module's window tests, as $DISPLAY while they run
    (children inherit it); the tests are skipped where Xvfb is not installed."""
    started = start_xvfb()
    if started is None:
        pytest.skip("Xvfb is not installed")
    proc, name = started
    old = os.environ.get("DISPLAY")
    os.environ["DISPLAY"] = name
    yield name
    if old is None:
        os.environ.pop("DISPLAY", None)
    else:
        os.environ["DISPLAY"] = old
    stop_xvfb(proc)


@pytest.fixture(scope="session")
def aria_cache(tmp_path_factory):
    """A fresh score cache for the session ($ARIA_CACHE_DIR), so tests never
    read or fill the user's ~/.cache/aria."""
    folder = tmp_path_factory.mktemp("aria-cache")
    old = os.environ.get("ARIA_CACHE_DIR")
    os.environ["ARIA_CACHE_DIR"] = str(folder)
    yield folder
    if old is None:
        os.environ.pop("ARIA_CACHE_DIR", None)
    else:
        os.environ["ARIA_CACHE_DIR"] = old
