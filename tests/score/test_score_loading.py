"""Loading a performance: each cast actor is loaded once, however many
loaders ask (the performance file, its cast, the production on stage), and a
second production of the same score reuses everything the first loaded."""

from __future__ import annotations

import pytest

import aria.actor
from aria.actor import ActorCache
from aria.intelligence.score.performance import find_performance, load_performance


@pytest.fixture
def loads(monkeypatch):
    """The names load_actor was called with, in order."""
    calls: list[str] = []
    real = aria.actor.load_actor

    def counting(name, *args, **kwargs):
        calls.append(str(name))
        return real(name, *args, **kwargs)
    monkeypatch.setattr(aria.actor, "load_actor", counting)
    return calls


def test_a_performance_fills_the_actor_cache_it_is_given(loads, score_cache):
    cache = ActorCache()
    first = load_performance(find_performance("mattinata"), cache)
    assert sorted(loads) == ["giggio", "valquiria"] and set(cache) == {"giggio", "valquiria"}
    again = load_performance(find_performance("mattinata"), cache)
    assert len(loads) == 2 and again.cues == first.cues       # loaded once for both


def test_a_production_loads_each_actor_once_and_the_next_reuses_them(loads, score_cache):
    from aria.performing.production import Prepared, Production
    first = Production("mattinata")
    assert sorted(loads) == ["giggio", "valquiria"]
    assert isinstance(first.prepared, Prepared) and first.prepared.performance is first.performance
    second = Production(prepared=first.prepared)
    assert len(loads) == 2                                     # nothing loaded again
    assert [a.name for a in second.actors] == [a.name for a in first.actors] == ["Giggio", "Valquiria"]
    assert second.show is not first.show and second.score is first.score
