"""The kiosk's loop turns the collector's automatic runs off (it runs them
between frames): whatever ends the loop, a frame that raises included, the
collector is on again afterwards, and a show that is no kiosk never turns
it off."""

from __future__ import annotations

import gc
import io

import pytest

from aria.performing.baton import Baton
from aria.performing.kiosk_profile import KioskProfile
from aria.performing.live import LiveShow
from aria.performing.options import LiveOptions


class FailingWindow:
    """A window whose third frame raises (a driver error, a bug in a hook)."""

    def __init__(self, live: LiveShow, states: list):
        self.live, self.states, self.frames = live, states, 0
        self.should_close = False

    def draw_frame(self) -> None:
        self.frames += 1
        self.states.append(gc.isenabled())
        self.live.step(self.frames / 30.0)
        if self.frames == 3:
            raise RuntimeError("the frame broke")

    def close(self) -> None:
        pass


@pytest.mark.parametrize("kiosk", [True, False])
def test_the_collector_is_on_after_the_loop_ends_in_an_exception(tmp_path, kiosk):
    assert gc.isenabled()
    options = LiveOptions(audio=False, kiosk=kiosk, idle=4.0, kiosk_profile=KioskProfile(state_dir=tmp_path))
    live = LiveShow(None, Baton("test", "window"), options, stream=io.StringIO())
    states: list[bool] = []
    live.window = FailingWindow(live, states)
    with pytest.raises(RuntimeError, match="the frame broke"):
        live.run()
    assert states == [not kiosk] * 3       # off in the kiosk's frames only
    assert gc.isenabled()
    if kiosk:
        assert "RuntimeError: the frame broke" in (tmp_path / "kiosk-state.json").read_text()
