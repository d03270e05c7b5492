"""Requests a hostile but fair client may send (issue 15): each is answered,
and the show keeps stepping afterwards, on the stage's real clip player."""

from __future__ import annotations

import pytest

from aria.actor import load_actor
from aria.intelligence.ifp import Client
from aria.limits import TIME_SCALE_RANGE
from aria.show import Show
from aria.stage.clips import Track

from conftest import Stepper, start_server


@pytest.fixture
def clip_stage():
    """A show with the actors' own clips (the ClipPlayer ``aria serve`` uses),
    stepping at 100 fps, and an IFP server on it."""
    show = Show([load_actor("giggio")], seed=3)
    stepper = Stepper(show).start()
    server = start_server(show)
    yield stepper, server
    server.stop()
    stepper.stop()


@pytest.mark.parametrize("animation", ["dance", "idle"])
@pytest.mark.parametrize("scale", ["1e-308", "0.0000001", "1e308", "1000"])
def test_extreme_time_scale_is_refused_and_the_show_goes_on(clip_stage, animation, scale):
    stepper, server = clip_stage
    with Client("127.0.0.1", server.port, timeout=5.0) as client:
        reply = client.request(f"ACTOR Giggio ExecuteAnimation {animation} TimeScale {scale}")
        low, high = TIME_SCALE_RANGE
        assert reply.code == 400 and f"between {low:g} and {high:g}" in reply.error
        # the extremes that are allowed play, and frames keep coming
        for edge in (low, high):
            assert client.request(f"ACTOR Giggio ExecuteAnimation {animation} TimeScale {edge:g}").code == 200
    stepper.wait_frames(20)
    assert stepper.show.body.playing("Giggio") == animation


def test_a_track_sampled_at_nan_holds_its_first_key():
    track = Track("n", "translation", "LINEAR", [0.0, 1.0], [[0, 0, 0], [2, 0, 0]])
    assert track.sample(float("nan")).tolist() == [0.0, 0.0, 0.0]
    assert track.sample(float("inf")).tolist() == [2.0, 0.0, 0.0]
