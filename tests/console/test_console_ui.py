"""The console and the editor driven through their real ImGui widgets by
the ImGui Test Engine (null backend: no display, no GL)."""

from __future__ import annotations

import pytest

from aria.actions.compositor import Overrides
from aria.expressions.created import ExpressionTable
from aria.console.editor import EditorPanel, ExpressionEditor
from aria.console.panels import OperatorConsole
from aria.show import Show

from console_fixtures import actor_copy, drive


def pick(ctx, combo: str, item: str) -> None:
    """Open a combo and click one of its items (in the popup that has focus)."""
    ctx.item_click(combo)
    ctx.item_click(f"//$FOCUSED/{item}")


class Stage:
    """A show stepped once per UI frame on a virtual clock, with the console on it."""

    def __init__(self, actors):
        self.show = Show(actors, seed=7)
        self.console = OperatorConsole(self.show)
        self.t = 0.0

    def gui(self) -> None:
        self.show.step(self.t)
        self.t += 1 / 30
        self.console.build(self.t)

    def group(self, actor: str, name: str):
        return next(g for g in self.show.compositor.groups(actor) if g.name == name)

    def order(self, actor: str) -> list[str]:
        return [g.name for g in self.show.compositor.groups(actor)]


@pytest.fixture
def stage(giggio, valquiria):
    return Stage([giggio, valquiria])


def test_actor_button_opens_panel_and_an_action_click_starts_it(stage):
    seen = {}

    def test(ctx):
        ctx.item_click("//Aria console/Giggio")
        ctx.yield_(2)
        seen["open"] = stage.console.open_panels.get("Giggio")
        seen["window"] = ctx.window_info("//Giggio").window is not None
        pick(ctx, "//Giggio/Emocoes/##actions", "feliz")
        ctx.yield_(3)
        seen["emocoes"] = stage.group("Giggio", "Emocoes")

    drive(stage.gui, test)
    assert seen["open"] is True and seen["window"]
    group = seen["emocoes"]
    assert group.active == "feliz"
    assert [r.action for r in group.running] == ["feliz"]
    assert 0 < group.running[0].level < 1          # rising over its tin of 1 s
    assert stage.group("Valquiria", "Emocoes").running == ()


def test_random_and_stop_buttons(stage):
    seen = {}

    def test(ctx):
        ctx.item_click("//Aria console/Valquiria")
        ctx.yield_(2)
        ctx.item_click("//Valquiria/Olhos/Random")
        ctx.yield_(3)
        seen["started"] = stage.group("Valquiria", "Olhos").active
        ctx.item_click("//Valquiria/Olhos/Stop")
        ctx.yield_(2)
        seen["after stop"] = stage.group("Valquiria", "Olhos")
        # breathing's live bar: a click stops that one instance
        breathing = stage.group("Valquiria", "NaoIntencionais").running[0]
        seen["breathing"] = breathing.instance
        ctx.item_click(f"//Valquiria/NaoIntencionais/x##{breathing.instance}")
        ctx.yield_(2)
        seen["breathing after"] = stage.group("Valquiria", "NaoIntencionais").running

    drive(stage.gui, test)
    assert seen["started"] is not None
    after = seen["after stop"]
    assert after.active is None and all(not r.active for r in after.running)
    # respirar never ends by itself (0 0 0) and has no fall (tout 0): the x ended it at once
    assert seen["breathing"] not in {r.instance for r in seen["breathing after"]}


def test_transparency_slider_and_blend_mode(stage):
    seen = {}

    def test(ctx):
        ctx.item_click("//Aria console/Giggio")
        ctx.yield_(2)
        ctx.item_input_value("//Giggio/Olhos/##transparency", 0.4)
        ctx.yield_(2)
        pick(ctx, "//Giggio/Labial/##mode", "add")
        ctx.yield_(2)
        seen["olhos"] = stage.group("Giggio", "Olhos")
        seen["labial"] = stage.group("Giggio", "Labial")

    drive(stage.gui, test)
    assert seen["olhos"].transparency == pytest.approx(0.4, abs=1e-6)
    assert seen["labial"].mode == "add"
    assert stage.group("Giggio", "Emocoes").transparency == 0.0


def test_reorder_by_buttons_and_by_drag(stage):
    seen = {}
    before = stage.order("Giggio")

    def test(ctx):
        ctx.item_click("//Aria console/Giggio")
        ctx.yield_(2)
        ctx.item_click("//Giggio/Olhos/##up")
        ctx.yield_(2)
        seen["up"] = stage.order("Giggio")
        ctx.item_drag_and_drop("//Giggio/NaoIntencionais/1. NaoIntencionais", "//Giggio/Cabeca/5. Cabeca")
        ctx.yield_(2)
        seen["drag"] = stage.order("Giggio")

    drive(stage.gui, test)
    assert before == ["NaoIntencionais", "Emocoes", "Labial", "Olhos", "Cabeca", "All"]
    assert seen["up"] == ["NaoIntencionais", "Emocoes", "Olhos", "Labial", "Cabeca", "All"]
    assert seen["drag"] == ["Emocoes", "Olhos", "Labial", "Cabeca", "NaoIntencionais", "All"]


def test_reordering_changes_the_composition(stage):
    """One shape in two groups at two intensities: the later group (on top,
    opaque "over") sets the channel; move the other group above it and its value wins."""
    c = stage.show.compositor
    long = Overrides(time_dur=100.0)
    c.execute("Giggio", "Labial", "E", long)                                 # smile_left 0.6
    c.execute("Giggio", "All", "E", Overrides(intensity=0.5, time_dur=100.0))  # smile_left 0.3
    smile = stage.show.actors[0].channels.index("smile_left")
    results = {}

    def test(ctx):
        ctx.item_click("//Aria console/Giggio")
        ctx.yield_(10)
        results["before"] = float(stage.show.step(stage.t).vector("Giggio")[smile])
        for _ in range(3):
            ctx.item_click("//Giggio/Labial/##down")
        ctx.yield_(2)
        results["order"] = stage.order("Giggio")
        results["after"] = float(stage.show.step(stage.t).vector("Giggio")[smile])

    drive(stage.gui, test)
    assert results["before"] == pytest.approx(0.3)
    assert results["order"] == ["NaoIntencionais", "Emocoes", "Olhos", "Cabeca", "All", "Labial"]
    assert results["after"] == pytest.approx(0.6)


def test_editor_load_neutral_save_undo(tmp_path):
    actor = actor_copy("giggio", tmp_path)
    original = actor.expressions_path.read_text(encoding="utf-8")
    editor = ExpressionEditor(actor)
    panel = EditorPanel(editor)
    seen = {}
    window = f"//Expressions of {actor.name}"

    def test(ctx):
        pick(ctx, f"{window}/##expressions", "triste##triste")
        ctx.yield_()
        seen["loaded"] = editor.as_dict()
        ctx.item_click(f"{window}/Neutral")
        ctx.yield_()
        seen["neutral"] = editor.weights
        ctx.item_input_value(f"{window}/**/ahh/##slider", 1.5)
        ctx.item_click(f"{window}/**/ohh/##typed")
        ctx.key_chars_replace_enter("-7.25")          # typed beyond the slider's ±5
        ctx.yield_()
        seen["edited"] = editor.as_dict()
        ctx.item_click(f"{window}/##name")
        ctx.key_chars_replace("espanto")
        ctx.item_click(f"{window}/Save as name")
        ctx.yield_()
        ctx.item_click(f"{window}/Undo")
        ctx.yield_()
        seen["undone"] = editor.as_dict()

    drive(panel.build, test)
    assert seen["loaded"] == dict(actor.expressions["triste"].weights) != {}
    assert seen["neutral"] == (0.0,) * len(actor.channels)
    assert seen["edited"] == {"ahh": 1.5, "ohh": -7.25}
    table = ExpressionTable.load(actor.expressions_path, actor.channels)
    assert dict(table["espanto"].weights) == {"ahh": 1.5, "ohh": -7.25}
    assert dict(table["triste"].weights) == dict(actor.expressions["triste"].weights)
    assert seen["undone"] == {"ahh": 1.5}
    # the rest of the file is as the artist left it: comments, aliases, entries
    saved = actor.expressions_path.read_text(encoding="utf-8")
    assert saved.startswith(original.rstrip("\n"))
    assert saved[len(original.rstrip("\n")):].strip() == "[espanto]\nahh = 1.5\nohh = -7.25"


def test_after_the_test_engine_a_closed_pipe_is_an_error_not_a_crash(stage, tmp_path):
    # The engine leaves its crash handler on SIGPIPE; a later thread writing
    # to a player that died then crashed the whole run with SIGSEGV.
    import subprocess
    import sys

    drive(stage.gui, lambda ctx: ctx.yield_(2))
    ignored = int(next(line for line in open("/proc/self/status") if line.startswith("SigIgn:")).split()[1], 16)
    assert ignored & (1 << (13 - 1))                      # SIGPIPE (13) ignored again
    child = subprocess.Popen([sys.executable, "-c", "pass"], stdin=subprocess.PIPE)
    child.wait()
    with pytest.raises(BrokenPipeError):
        for _ in range(64):
            child.stdin.write(b"\0" * 65536)
            child.stdin.flush()


def test_the_tempo_panel_counts_the_conducted_beats(giggio, valquiria):
    """Given the follower's grid (Mattinata's 6/8 in 2), the console's tempo
    is in dotted quarters a minute and its bar:beat in those beats, as the
    conductor's HUD shows them; without one, quarter notes as before."""
    from aria.clock import MusicalClock
    from aria.intelligence.conductor.meter import meter_grid
    clock = MusicalClock()
    clock.start(0.0, 0.75)                       # 80 quarters a minute
    grid = meter_grid(6, 8, 80.0)
    stage = Stage([giggio, valquiria])
    stage.t = 7.5 * 0.75 - 1 / 30                # the frame at quarter 7.5: conducted beat 5, bar 3 beat 2
    stage.console = OperatorConsole(stage.show, clock, grid=lambda: grid)
    plain = OperatorConsole(Show([giggio], seed=7), clock)
    seen = {}

    def gui() -> None:
        stage.gui()
        plain.build(stage.t)

    def test(ctx):
        ctx.yield_(1)
        seen["tempo"], seen["plain"] = stage.console.tempo, plain.tempo

    drive(gui, test)
    assert seen["tempo"].text().startswith("dotted quarter = 53.3   bar "), seen["tempo"]
    assert seen["tempo"].beat_in_bar in (1, 2) and seen["tempo"].unit == 1.5
    assert seen["plain"].text().startswith("quarter = 80.0   bar "), seen["plain"]
