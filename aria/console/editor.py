"""The Expression Creation module (thesis 3.2.2, 5.2.2): one slider per
basic-library channel, −5..+5 with typed values beyond (Shift+drag for fine
steps, − / + buttons by the typed field), a menu of the actor's created
expressions, save under a name an action file can use (checked as it is
typed), back to neutral, undo/redo.

:class:`ExpressionEditor` is the editor's state and what its buttons do,
plain Python; :class:`EditorPanel` draws it with ImGui; :class:`PreviewShow`
is a show whose actor's face follows the sliders."""

from __future__ import annotations

import math
from dataclasses import replace
from pathlib import Path

import moderngl
import numpy as np
from imgui_bundle import imgui

from aria.actions.actionfile import expression_name_problem
from aria.actor import ActorDefinition
from aria.expressions.created import CreatedExpression, ExpressionTable
from aria.console.overlay import ImGuiLayer
from aria.console.tomledit import save_expression
from aria.console.undo import UndoStack
from aria.show import Frame, PosingBody, Show
from aria.stage.scene import Camera, StageLayout, default_layout

SLIDER_RANGE = 5.0      # thesis 5.2.2: sliders from −5 to +5; typed values may go beyond
DECIMALS = 3            # slider values are kept at 1/1000: saved files stay readable
FINE = 0.1              # with Shift held a drag moves the value a tenth as far
STEP, STEP_FAST = 0.01, 0.1   # the typed field's − / + buttons (Ctrl: the larger step)
_WARN = imgui.ImVec4(0.95, 0.65, 0.25, 1.0)


def slider_travel(width: float) -> float:
    """The pixels an ImGui slider's grab travels over its whole range: the
    frame less 2 px of padding each side and the grab itself."""
    return width - 4.0 - imgui.get_style().grab_min_size


def fine_value(anchor_value: float, anchor_x: float, mouse_x: float, width: float,
               scale: float = FINE) -> float:
    """A slider's value in a fine drag: from where the drag (or the Shift key)
    began, the mouse's travel over the slider's ``width`` (its grab's travel)
    covers ``scale`` of the slider's range (−5..+5), as a plain drag covers all of it."""
    if width <= 0:
        return anchor_value
    return anchor_value + (mouse_x - anchor_x) / width * 2 * SLIDER_RANGE * scale


class ExpressionEditor:
    """The weights being edited, over the actor's channels (17 canonical + extras)."""

    def __init__(self, actor: ActorDefinition):
        self.actor = actor
        self.channels = actor.channels
        self.table: ExpressionTable = actor.expressions
        self.path: Path = actor.expressions_path
        self.weights: tuple[float, ...] = (0.0,) * len(self.channels)
        self.name = ""                 # the name Save writes under (the loaded one, or typed)
        self.history: UndoStack[tuple[float, ...]] = UndoStack()
        self.status = ""               # the last thing that happened, for the panel

    # -- reading -----------------------------------------------------------
    def vector(self) -> np.ndarray:
        return np.array(self.weights, dtype=float)

    def weight(self, channel: str) -> float:
        return self.weights[self.channels.index(channel)]

    def as_dict(self) -> dict[str, float]:
        """Non-zero weights, in channel order (what Save writes)."""
        return {c: w for c, w in zip(self.channels, self.weights) if w != 0}

    def expression_names(self) -> list[str]:
        return list(self.table)

    @property
    def is_neutral(self) -> bool:
        return not any(self.weights)

    # -- edits (each one undoable) ------------------------------------------
    def _apply(self, weights: tuple[float, ...], key: object | None = None) -> bool:
        if weights == self.weights:
            return False
        self.history.record(self.weights, key)
        self.weights = weights
        return True

    def set_weight(self, channel: str, value: float, key: object | None = None) -> bool:
        """One slider or typed value. ``key`` coalesces a drag into one undo step."""
        if not math.isfinite(value):
            self.status = f"{channel}: not a number"
            return False
        i = self.channels.index(channel)
        weights = list(self.weights)
        weights[i] = round(float(value), DECIMALS) + 0.0     # + 0.0: no "-0.0" in files
        return self._apply(tuple(weights), key)

    def end_drag(self) -> None:
        self.history.seal()

    def neutral(self) -> None:
        """Back to the neutral face: every slider at 0."""
        self._apply((0.0,) * len(self.channels))
        self.status = "neutral"

    def load(self, name: str) -> None:
        """Put a created expression's weights (or an alias's) into the sliders."""
        expression = self.table[name]
        weights = [0.0] * len(self.channels)
        for channel, w in expression.weights.items():
            weights[self.channels.index(channel)] = round(float(w), 6)
        self._apply(tuple(weights))
        self.name = name
        target = self.table.aliases.get(name)
        self.status = f"loaded {name}" + (f" (another name for {target})" if target else "")

    def undo(self) -> bool:
        state = self.history.undo(self.weights)
        if state is None:
            return False
        self.weights = state
        self.status = "undone"
        return True

    def redo(self) -> bool:
        state = self.history.redo(self.weights)
        if state is None:
            return False
        self.weights = state
        self.status = "redone"
        return True

    # -- saving --------------------------------------------------------------
    def name_problem(self, name: str) -> str | None:
        """Why ``name`` cannot be saved (an action file could not name it, or
        it is a channel's), or None: checked as the name is typed."""
        name = name.strip()
        problem = expression_name_problem(name)
        if problem is None and name in self.channels:
            problem = f"{name!r} is a basic-library channel; choose another name"
        return problem

    def save(self, name: str | None = None) -> Path:
        """Write the sliders as expression ``name`` into the actor's file
        (surgically, atomically) and into the editor's table."""
        name = (name if name is not None else self.name).strip()
        problem = self.name_problem(name)
        if problem is not None:
            raise ValueError(problem)
        weights = self.as_dict()
        replaced = name in self.table
        save_expression(self.path, name, weights)
        self.table = self.table.with_expression(CreatedExpression(name, weights))
        self.name = name
        self.status = f"saved {name} in {self.path.name}" + (" (replaced the old one)" if replaced else "")
        return self.path


class EditorPanel:
    """The editor's ImGui window. Everything sits in one window, as the
    thesis' users liked (5.2.2); the face is left clear on the right."""

    def __init__(self, editor: ExpressionEditor, width: float = 440):
        self.editor = editor
        self.width = width
        self._name_buffer = ""
        self._filter = ""
        self._fine: tuple[str, float, float] | None = None   # (channel, mouse x, value) where Shift began
        self.row_y: dict[str, float] = {}    # where each channel's row was drawn (tests: nothing moves)

    def build(self) -> None:
        e = self.editor
        io = imgui.get_io()
        imgui.set_next_window_pos(imgui.ImVec2(10, 10), imgui.Cond_.first_use_ever)
        imgui.set_next_window_size(imgui.ImVec2(self.width, io.display_size.y - 20), imgui.Cond_.first_use_ever)
        imgui.begin(f"Expressions of {e.actor.name}")
        self._shortcuts()
        self._menu()
        imgui.same_line()
        if imgui.button("Neutral"):
            e.neutral()
        imgui.same_line()
        imgui.begin_disabled(not e.history.can_undo)
        if imgui.button("Undo"):
            e.undo()
        imgui.end_disabled()
        imgui.same_line()
        imgui.begin_disabled(not e.history.can_redo)
        if imgui.button("Redo"):
            e.redo()
        imgui.end_disabled()

        if self._name_buffer == "" and e.name:
            self._name_buffer = e.name
        imgui.set_next_item_width(self.width - 140)
        _, self._name_buffer = imgui.input_text("##name", self._name_buffer)
        problem = e.name_problem(self._name_buffer) if self._name_buffer.strip() else None
        imgui.same_line()
        imgui.begin_disabled(problem is not None)
        if imgui.button("Save as name"):
            try:
                e.save(self._name_buffer)
            except (ValueError, OSError) as exc:
                e.status = str(exc)
        imgui.end_disabled()
        # the status has a place of its own, two lines high whatever it says:
        # a message never pushes the sliders down
        imgui.begin_child("##status", imgui.ImVec2(0, imgui.get_text_line_height_with_spacing() * 2),
                          imgui.ChildFlags_.none, imgui.WindowFlags_.no_scrollbar)
        if problem is not None:
            imgui.push_style_color(imgui.Col_.text, _WARN)
            imgui.text_wrapped(problem)
            imgui.pop_style_color()
        elif e.status:
            imgui.text_wrapped(e.status)
        imgui.end_child()
        imgui.separator()
        imgui.text_disabled("drag: -5..+5   shift+drag: fine   ctrl+click: type")
        if imgui.begin_table("channels", 3, imgui.TableFlags_.sizing_stretch_prop):
            imgui.table_setup_column("channel", imgui.TableColumnFlags_.width_fixed, 120)
            imgui.table_setup_column("slider", imgui.TableColumnFlags_.width_stretch)
            imgui.table_setup_column("value", imgui.TableColumnFlags_.width_fixed, 130)
            for channel in e.channels:
                self._channel_row(channel)
            imgui.end_table()
        imgui.end()

    def _channel_row(self, channel: str) -> None:
        e = self.editor
        value = e.weight(channel)
        imgui.push_id(channel)
        imgui.table_next_row()
        imgui.table_next_column()
        self.row_y[channel] = imgui.get_cursor_screen_pos().y
        imgui.align_text_to_frame_padding()
        imgui.text(channel)
        imgui.table_next_column()
        imgui.set_next_item_width(-1)
        # no AlwaysClamp: a value typed beyond ±5 (ctrl+click) is kept, extrapolation (5.2.2)
        changed, new = imgui.slider_float("##slider", value, -SLIDER_RANGE, SLIDER_RANGE, "%.3f")
        io = imgui.get_io()
        if imgui.is_item_active() and io.key_shift:
            # fine: the mouse's travel from where Shift began, a tenth as far
            if self._fine is None or self._fine[0] != channel:
                self._fine = (channel, io.mouse_pos.x, value)
            travel = slider_travel(imgui.get_item_rect_size().x)
            new = fine_value(self._fine[2], self._fine[1], io.mouse_pos.x, travel)
            changed = round(new, DECIMALS) != value
        elif self._fine is not None and self._fine[0] == channel:
            self._fine = None
        if changed:
            e.set_weight(channel, new, key=channel)      # one drag, one undo step
        if imgui.is_item_deactivated():
            e.end_drag()
        imgui.table_next_column()
        imgui.set_next_item_width(-1)
        changed, typed = imgui.input_float("##typed", value, STEP, STEP_FAST, "%.3f",
                                           imgui.InputTextFlags_.enter_returns_true)
        if changed:
            e.set_weight(channel, typed)
        imgui.pop_id()

    def _menu(self) -> None:
        e = self.editor
        imgui.set_next_item_width(180)
        if imgui.begin_combo("##expressions", "load an expression..."):
            for name in e.expression_names():
                target = e.table.aliases.get(name)
                label = f"{name} -> {target}" if target else name
                if imgui.selectable(f"{label}##{name}", name == e.name)[0]:
                    e.load(name)
                    self._name_buffer = name
            imgui.end_combo()

    def _shortcuts(self) -> None:
        e = self.editor
        io = imgui.get_io()
        if io.want_text_input:
            return
        if io.key_ctrl and imgui.is_key_pressed(imgui.Key.z, False):
            (e.redo if io.key_shift else e.undo)()
        elif io.key_ctrl and imgui.is_key_pressed(imgui.Key.y, False):
            e.redo()


class EditorOverlay(ImGuiLayer):
    """The editor's panel drawn over the stage (window or offscreen)."""

    toggle_key = None     # the editor is the whole program: it never hides

    def __init__(self, ctx: moderngl.Context, editor: ExpressionEditor):
        super().__init__(ctx)
        self.panel = EditorPanel(editor)

    def build(self) -> None:
        self.panel.build()


class PreviewShow(Show):
    """A show of one actor whose face is the editor's sliders.

    The slider vector goes straight to the rig (``rig.pose``), not through a
    queued created expression: an action would fade in over its tin and
    crossfade on every change, so the face would lag the slider; the thesis'
    editor showed each change at once (5.2.2). No group defaults run
    (breathing and blinks would hide what is being edited) and no body clip
    starts; the compositor still runs, so the HUD counts compositions."""

    def __init__(self, actor: ActorDefinition, editor: ExpressionEditor):
        super().__init__([actor], start_defaults=False)
        self.editor = editor

    def step(self, t: float) -> Frame:
        frame = super().step(t)
        vector = self.editor.vector()
        actor = self.actors[0]
        pose = actor.rig.pose(vector)
        if isinstance(self.body, PosingBody):
            pose = self.body.pose(actor.name, t, pose)
        return replace(frame, vectors=(vector,), poses=(pose,))


def editor_layout(actor: str, panel_fraction: float = 0.34) -> tuple[StageLayout, str]:
    """The default layout plus a close-up that puts the face right of the
    panel: the camera slides left by the part of the view the panel covers."""
    layout = default_layout([actor])
    face = layout.camera(f"face:{actor}")
    target = np.array(face.target)
    eye = target + (np.array(face.eye) - target) * 1.35     # the whole head and a little neck
    distance = float(np.linalg.norm(target - eye))
    half_width = distance * math.tan(math.radians(face.fov_y) / 2) * 16 / 9
    shift = np.array([-half_width * panel_fraction, 0.0, 0.0])
    name = f"edit:{actor}"
    camera = Camera(name, tuple(eye + shift), tuple(target + shift), face.fov_y, face.near, face.far)
    return replace(layout, cameras=layout.cameras + (camera,)), name

