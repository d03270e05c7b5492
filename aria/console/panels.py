"""The operator console (thesis 4.6.1, 5.3.2): the user as the actors' intelligence.

A main window with one button per actor, the tempo, the devices and the
performance readouts (frames and compositions per second, a frame-time
graph); each actor button opens that actor's panel: its groups in
composition order (drag a group's name onto another, or use ▲▼), each with
its action menu (pick to start), Random, Stop, a transparency slider, the
blend mode and a live bar per running action; then body animations with a
time-scale field.

The thesis' users found its animation window hard to follow (5.3.2), so
every group says what it is doing (its active action, its bars) and the
order reads top to bottom as "lowest priority first, later groups on top".

Only ImGui calls live here; what each control does is in :mod:`.logic`."""

from __future__ import annotations

import math
from collections.abc import Callable, Iterable
from typing import Any

import moderngl
import numpy as np
from imgui_bundle import imgui

from aria.actions.compositing import BLEND_MODES
from aria.console import logic
from aria.console.camera_preview import camera_previews, draw_preview
from aria.console.overlay import ImGuiLayer
from aria.intelligence.conductor.meter import BeatGrid
from aria.show import ClipCatalogue

DRAG_TYPE = "ARIA_GROUP"
_FALLING = imgui.ImVec4(0.55, 0.55, 0.6, 1.0)
_ACTIVE = imgui.ImVec4(0.35, 0.75, 0.45, 1.0)
_WARN = imgui.ImVec4(0.95, 0.65, 0.25, 1.0)
PANEL_WIDTH = 400      # the content width of an actor's panel, in pixels
DOCK_WIDTH = PANEL_WIDTH + 40    # the column the console's windows dock in, right of the stage
DOCK_GAP = 8


class OperatorConsole:
    """The console's ImGui content for a :class:`aria.show.Show`.

    ``clock`` is an optional musical clock (``bpm_at``/``beat_at``, e.g. the
    conductor's :class:`MusicalClock`); ``devices`` an optional device hub or
    list of device runners / objects with ``name`` and ``state``."""

    def __init__(self, show: Any, clock: logic.Clock | None = None, devices: Iterable[Any] | None = None,
                 beats_per_bar: int | None = None, position: Callable[[float], tuple[int, int]] | None = None,
                 grid: Callable[[], BeatGrid] | None = None):
        """``position``: beat → the score's (bar, beat of the bar), so the
        console counts bars as the score and the conductor's HUD do;
        ``grid``: the follower's conducted beats now (its grid changes when a
        machine's clock conducts), so the tempo is in the beats the HUD shows."""
        self.show = show
        self.compositor = show.compositor
        self.clock = clock
        self.devices = devices
        self.beats_per_bar = beats_per_bar
        self.position = position
        self.grid = grid
        self.tempo: logic.Tempo | None = None      # the tempo readout last shown
        self.meter = logic.PerformanceMeter()
        self.open_panels: dict[str, bool] = {}
        self.time_scales: dict[str, float] = {}
        self.message = ""           # the last error a control caused, shown in its panel
        self._dragged: tuple[str, str] | None = None
        self._readout: tuple[float, str, np.ndarray] | None = None
        self._dock_y = float(DOCK_GAP)      # where the next docked window goes
        # where each actor button was last drawn (ImGui coordinates): synthetic-input tests aim there
        self.actor_button_rects: dict[str, tuple[float, float, float, float]] = {}

    def frame_time(self) -> float:
        t = self.compositor.time
        return t if math.isfinite(t) else 0.0

    # -- the whole console --------------------------------------------------
    def build(self, now: float | None = None) -> None:
        """All of the console's windows for one ImGui frame. ``now`` (wall
        seconds) feeds the frame-rate readouts; None skips them this frame."""
        if now is not None:
            self.meter.tick(now, self.compositor.compositions)
        self.build_main()
        opened = [name for name in self.compositor.actor_names if self.open_panels.get(name)]
        for i, name in enumerate(opened):
            self.build_actor(name, share=len(opened) - i)

    def _dock_next(self, share: int = 1) -> None:
        """Put the next window in the dock column, below the ones above it
        (the main window, then the open actors' panels in the actors' order),
        at most its ``share`` of the height left (it scrolls beyond): the
        window draws the stage beside the column, so no panel covers an actor."""
        display = imgui.get_io().display_size
        y = self._dock_y
        left = display.y - y - DOCK_GAP * share
        imgui.set_next_window_pos(imgui.ImVec2(display.x - DOCK_WIDTH + DOCK_GAP, y), imgui.Cond_.always)
        imgui.set_next_window_size_constraints(imgui.ImVec2(DOCK_WIDTH - 2 * DOCK_GAP, 0),
                                               imgui.ImVec2(DOCK_WIDTH - 2 * DOCK_GAP, max(80.0, left / share)))

    def _end_docked(self) -> None:
        """End a docked window; the next one goes below it."""
        self._dock_y = imgui.get_window_pos().y + imgui.get_window_height() + DOCK_GAP
        imgui.end()

    def build_main(self) -> None:
        self._dock_y = float(DOCK_GAP)
        self._dock_next()
        imgui.begin("Aria console", None, imgui.WindowFlags_.always_auto_resize)
        imgui.text("Actors")
        for name in self.compositor.actor_names:
            is_open = self.open_panels.get(name, False)
            if is_open:
                imgui.push_style_color(imgui.Col_.button, imgui.get_style_color_vec4(imgui.Col_.button_active))
            if imgui.button(name):
                self.open_panels[name] = not is_open
            lo, hi = imgui.get_item_rect_min(), imgui.get_item_rect_max()
            self.actor_button_rects[name] = (lo.x, lo.y, hi.x, hi.y)
            if is_open:
                imgui.pop_style_color()
            imgui.same_line()
        imgui.new_line()
        imgui.separator()
        self._build_tempo()
        self._build_devices()
        imgui.separator()
        # readouts refresh four times a second, as the stage's HUD does: legible,
        # and the panels' pixels can be reused between refreshes (see ImGuiRenderer.render_cached)
        now = self.meter.last
        if now is not None and (self._readout is None or now >= self._readout[0] + 0.25):
            m = self.meter
            self._readout = (now, f"{m.fps:5.1f} frames/s   {m.compositions_per_second:5.1f} compositions/s",
                             m.graph().copy())
        text, graph = (self._readout[1], self._readout[2]) if self._readout else ("", np.zeros(1, np.float32))
        imgui.text(text)
        top = max(34.0, float(graph.max()) * 1.1)
        imgui.plot_lines("##frame_ms", graph, overlay_text=f"frame {graph[-1]:.1f} ms",
                         scale_min=0.0, scale_max=top, graph_size=imgui.ImVec2(300, 48))
        imgui.text_disabled("` hides the console")
        self._end_docked()

    def _build_tempo(self) -> None:
        if self.clock is None:
            imgui.text_disabled("no musical clock")
            return
        tempo = logic.tempo_readout(self.clock, self.frame_time(), self.beats_per_bar, self.position,
                                    self.grid() if self.grid is not None else None)
        self.tempo = tempo
        imgui.text(tempo.text())
        # a pulse that empties over each beat, in quarter steps: the beat is
        # felt, not read, and the panel's pixels change only four times a beat
        imgui.progress_bar(1.0 - math.floor(tempo.phase * 4) / 4, imgui.ImVec2(300, 6), "")

    def _build_devices(self) -> None:
        rows = logic.device_statuses(self.devices)
        if not rows:
            imgui.text_disabled("no devices")
            return
        if imgui.begin_table("devices", 3, imgui.TableFlags_.sizing_fixed_fit):
            for row in rows:
                imgui.table_next_row()
                imgui.table_next_column()
                imgui.text(row.name)
                imgui.table_next_column()
                imgui.text_colored(_ACTIVE if row.ok else _WARN, row.state)
                imgui.table_next_column()
                imgui.text_disabled(row.detail)
            imgui.end_table()
        for name, preview in camera_previews(self.devices):   # what a camera baton sees, and the point it tracks
            imgui.text_disabled(f"{name}: {'tracking' if preview.point is not None else 'no point'}")
            draw_preview(preview)

    # -- one actor ----------------------------------------------------------
    def build_actor(self, actor: str, share: int = 1) -> None:
        self._dock_next(share)
        # sized to its content: on a CPU rasteriser every covered pixel costs
        expanded, still_open = imgui.begin(actor, True, imgui.WindowFlags_.always_auto_resize)
        if not still_open:
            self.open_panels[actor] = False
        if expanded:
            c = self.compositor
            if imgui.button("Stop all"):
                logic.stop_all(c, actor)
            imgui.same_line()
            imgui.text_disabled("lowest priority first; later groups on top")
            if self.message:
                imgui.text_colored(_WARN, self.message)
            groups = c.groups(actor)
            for i, group in enumerate(groups):
                self._build_group(actor, group, i, len(groups))
            self._build_body(actor)
        self._end_docked()

    def _build_group(self, actor: str, group, index: int, count: int) -> None:
        c = self.compositor
        imgui.push_id(group.name)
        imgui.separator()
        # the name is the drag handle and the drop target for reordering
        imgui.selectable(f"{index + 1}. {group.name}", False, 0, imgui.ImVec2(PANEL_WIDTH - 250, 0))
        if imgui.begin_drag_drop_source():
            imgui.set_drag_drop_payload_py_id(DRAG_TYPE, index)
            self._dragged = (actor, group.name)
            imgui.text(f"move {group.name}")
            imgui.end_drag_drop_source()
        if imgui.begin_drag_drop_target():
            payload = imgui.accept_drag_drop_payload_py_id(DRAG_TYPE)
            if payload is not None and self._dragged is not None and self._dragged[0] == actor:
                logic.drop_group(c, actor, self._dragged[1], group.name)
                self._dragged = None
            imgui.end_drag_drop_target()
        imgui.same_line()
        imgui.begin_disabled(index == 0)
        if imgui.arrow_button("##up", imgui.Dir.up):
            logic.move_group(c, actor, group.name, -1)
        imgui.end_disabled()
        imgui.same_line()
        imgui.begin_disabled(index == count - 1)
        if imgui.arrow_button("##down", imgui.Dir.down):
            logic.move_group(c, actor, group.name, +1)
        imgui.end_disabled()
        imgui.same_line()
        imgui.set_next_item_width(62)
        if imgui.begin_combo("##mode", group.mode):
            for mode in BLEND_MODES:
                if imgui.selectable(mode, mode == group.mode)[0] and mode != group.mode:
                    logic.set_mode(c, actor, group.name, mode)
            imgui.end_combo()
        imgui.same_line()
        imgui.set_next_item_width(118)
        changed, value = imgui.slider_float("##transparency", group.transparency, 0.0, 1.0, "transp. %.2f")
        if changed:
            logic.set_transparency(c, actor, group.name, value)

        names = logic.group_actions(c, actor, group.name)
        imgui.set_next_item_width(170)
        if imgui.begin_combo("##actions", group.active or "start an action..."):
            for name in names:
                if imgui.selectable(name, name == group.active)[0]:
                    logic.start_action(c, actor, group.name, name)
            imgui.end_combo()
        imgui.same_line()
        imgui.begin_disabled(not names)
        if imgui.button("Random"):
            logic.start_random(c, actor, group.name)
        imgui.end_disabled()
        imgui.same_line()
        imgui.begin_disabled(not group.running)
        if imgui.button("Stop"):
            logic.stop_group(c, actor, group.name)
        imgui.end_disabled()
        if group.default:
            imgui.same_line()
            imgui.text_disabled(f"default {group.default}")
        for bar in logic.live_bars(group):
            # x stops this one instance (in the All group several run at once)
            imgui.begin_disabled(not bar.active)
            if imgui.small_button(f"x##{bar.instance}"):
                logic.stop_instance(c, bar.instance)
            imgui.end_disabled()
            imgui.same_line()
            if not bar.active:
                imgui.push_style_color(imgui.Col_.plot_histogram, _FALLING)
            imgui.progress_bar(bar.level, imgui.ImVec2(PANEL_WIDTH - 24, 12),
                               f"{bar.label} {bar.level:.2f}" + ("" if bar.active else " (falling)"))
            if not bar.active:
                imgui.pop_style_color()
        imgui.pop_id()

    def _build_body(self, actor: str) -> None:
        body = getattr(self.show, "body", None)
        names = body.animation_names(actor) if body is not None else ()
        imgui.separator()
        if not names:
            imgui.text_disabled("no body animations")
            return
        imgui.text("Body animations")
        if isinstance(body, ClipCatalogue):
            imgui.same_line()
            imgui.text_disabled(f"playing: {body.playing(actor) or '-'}")
        imgui.push_id("body")
        imgui.set_next_item_width(120)
        scale = self.time_scales.get(actor, 1.0)
        changed, scale = imgui.input_float("time scale", scale, 0.1, 0.5, "%.2f")
        if changed:
            self.time_scales[actor] = max(0.01, scale)
        for i, clip in enumerate(names):
            if i:
                imgui.same_line()
            if imgui.button(clip):
                try:
                    logic.play_animation(body, actor, clip, self.time_scales.get(actor, 1.0))
                    self.message = ""
                except (KeyError, ValueError) as exc:
                    self.message = f"{clip}: {exc}"
        imgui.pop_id()


class ConsoleOverlay(ImGuiLayer):
    """The operator console drawn over the stage (window or offscreen)."""

    def __init__(self, ctx: moderngl.Context, show: Any, clock: logic.Clock | None = None,
                 devices: Iterable[Any] | None = None, visible: bool = True, open_actors: Iterable[str] = (),
                 position: Callable[[float], tuple[int, int]] | None = None,
                 grid: Callable[[], BeatGrid] | None = None):
        super().__init__(ctx, visible)
        self.console = OperatorConsole(show, clock, devices, position=position, grid=grid)
        for name in open_actors:
            self.console.open_panels[name] = True

    @property
    def reserved_right(self) -> int:
        """The dock column the window keeps free of stage (framebuffer pixels)."""
        return int(DOCK_WIDTH * self.display_scale[0]) if self.visible else 0

    def build(self) -> None:
        self.console.build(self.clock())
