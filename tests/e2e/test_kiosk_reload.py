"""R in a kiosk: the actors' files edited on disk and reloaded reach the
productions to come (the next attract loop, the next visitor), not only the
one on stage, though the kiosk built those ahead from the actors it loaded
at start."""

from __future__ import annotations

import shutil
from pathlib import Path

from aria.paths import PROJECT_ROOT
from aria.performing.soak import HeadlessKiosk


def _actors_here(tmp_path: Path, monkeypatch) -> Path:
    """Copies of the cast under ./actors (found before the project's), models linked."""
    for name in ("giggio", "valquiria"):
        source, folder = PROJECT_ROOT / "actors" / name, tmp_path / "actors" / name
        folder.mkdir(parents=True)
        for item in source.iterdir():
            if item.suffix == ".glb":
                (folder / item.name).symlink_to(item)
            else:
                shutil.copy(item, folder / item.name)
    monkeypatch.chdir(tmp_path)
    return tmp_path / "actors" / "giggio"


def _giggio(production):
    return next(a for a in production.actors if a.name == "Giggio")


def _wave(production) -> float:
    return production.show.body._actors["Giggio"].clips["wave"].duration


def test_a_reload_reaches_the_next_attract_loop_and_visitor(tmp_path, monkeypatch):
    giggio = _actors_here(tmp_path, monkeypatch)
    kiosk = HeadlessKiosk(PROJECT_ROOT / "scores" / "mattinata", idle=2.0)
    try:
        kiosk.run_for(0.5, 10.0)             # the gaps between frames build the next productions
        assert set(kiosk.kiosk._spares) == {"visitor", "attract"}
        on_stage = kiosk.live.production
        assert str(_giggio(on_stage).folder).startswith(str(tmp_path))
        assert _giggio(on_stage).actions.find_action("triste").tdur == 5.0
        assert _wave(on_stage) == 2.8
        # the artist lengthens an action and a clip, then presses R
        actions = giggio / "actions.txt"
        actions.write_text(actions.read_text().replace("Action triste 1 5 1", "Action triste 1 7 1"))
        clips = giggio / "clips.toml"
        clips.write_text(clips.read_text().replace("[2.8, 0, 0, -8]]", "[3.6, 0, 0, -8]]")
                         .replace("[2.8, -14, 0, 0]]", "[3.6, -14, 0, 0]]")
                         .replace("[2.8, 0, 0, 0]]", "[3.6, 0, 0, 0]]"))
        assert kiosk.live.reload_actors() == []
        kiosk.run_for(0.2, 10.0)
        # the show on stage runs the new actions from the next frame
        assert kiosk.live.production.show.compositor.actor_actions("Giggio").find_action("triste").tdur == 7.0
        kiosk.run_until(lambda: kiosk.kiosk.state == "attract", 10.0, 10.0)
        attract = kiosk.live.production
        assert attract is not on_stage
        assert _giggio(attract).actions.find_action("triste").tdur == 7.0
        assert attract.show.compositor.actor_actions("Giggio").find_action("triste").tdur == 7.0
        assert _wave(attract) == 3.6
        kiosk.kiosk.back_to_start(kiosk.clock.t, "test")           # the next visitor's production
        assert _giggio(kiosk.live.production).actions.find_action("triste").tdur == 7.0
        assert _wave(kiosk.live.production) == 3.6
    finally:
        kiosk.close()


def test_a_broken_file_keeps_the_old_actor_and_says_so(tmp_path, monkeypatch):
    giggio = _actors_here(tmp_path, monkeypatch)
    kiosk = HeadlessKiosk(PROJECT_ROOT / "scores" / "mattinata", idle=2.0)
    try:
        kiosk.run_for(0.5, 10.0)
        actions = giggio / "actions.txt"
        actions.write_text(actions.read_text().replace("Action triste 1 5 1", "Action triste 1 x 1"))
        problems = kiosk.live.reload_actors()
        assert len(problems) == 1 and "actions.txt" in problems[0]
        kiosk.run_until(lambda: kiosk.kiosk.state == "attract", 10.0, 10.0)
        assert _giggio(kiosk.live.production).actions.find_action("triste").tdur == 5.0
    finally:
        kiosk.close()


def test_r_in_the_window_does_what_the_live_show_asks():
    """The key reaches ``on_reload`` (LiveShow.open_window sets it to its
    reload_actors), not only the window's own reload; no display needed."""
    import glfw

    from aria.stage.window import StageWindow
    window = StageWindow.__new__(StageWindow)       # the key handler alone: no glfw window here
    calls = []
    window.on_reload = lambda: calls.append("live")
    window._on_key(None, glfw.KEY_R, 0, glfw.PRESS, 0)
    window._on_key(None, glfw.KEY_R, 0, glfw.RELEASE, 0)
    assert calls == ["live"]
