"""Fixtures for the core tests (helpers live in core_fixtures.py, a name no
sub-folder's conftest can shadow)."""

from __future__ import annotations

import pytest

from aria.actions.actionfile import load_action_file
from aria.expressions import ExpressionTable

from core_fixtures import DATA, plain_expressions


@pytest.fixture
def expressions() -> ExpressionTable:
    return plain_expressions()


@pytest.fixture
def tabela_i3(expressions):
    return load_action_file(DATA / "tabela_I3.txt", lambda e: expressions.resolve(e) is not None)
