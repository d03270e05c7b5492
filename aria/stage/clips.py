"""Body animations: keyframed clips on the actor's nodes, and the player that
runs them (the show's :class:`aria.show.BodyAnimator`).

A clip is immutable data: tracks of translation, rotation or scale keys on
rig nodes, interpolated LINEAR (rotations slerp), STEP or CUBICSPLINE, as in
glTF. Clips come from the actor model's glTF animations and, optionally, an
``actors/<name>/clips.toml`` file (same name: the file wins), so an artist
can key a clip by hand without a 3-D package.

How a clip and the face rig share a node: the clip sets the node's local
transform (glTF semantics: absolute translation, rotation and scale), and
the face rig's change from the neutral pose is applied on top of it, in the
node's own frame — local = clip · neutral⁻¹ · rig. A node no clip touches
keeps the rig's transform exactly; a node the rig does not move gets the
clip's. So a bow bends the torso and the head still turns by ``head_y``.

The player is a command queue like the compositor: ``play`` may be called
from any thread and takes effect at the next frame's ``advance(t)``."""

from __future__ import annotations

import math
import threading
import warnings
from dataclasses import dataclass, replace
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from aria.errors import FileError, Problem
from aria.expressions.rig import Rig, RigPose
from aria.expressions.transforms import quaternion_matrix, rotation_x, rotation_y, rotation_z
from aria.limits import MAX_ACTION_SECONDS, MAX_CURVE_NUMBER, TIME_SCALE_RANGE, in_range
from aria.stage.tracks import DEFAULT_FADE, PATHS, Clip, Track, matrix_quaternion, slerp
from aria.tomlfile import TomlDocument, reject_unknown_keys

if TYPE_CHECKING:
    from aria.actor import ActorDefinition
    from aria.stage.gltf import GltfModel

CLIPS_FILE = "clips.toml"


# ---------------------------------------------------------------------------
# loading


def clips_from_gltf(model: GltfModel, rig: Rig | None = None) -> dict[str, Clip]:
    """The model's animations as clips. Tracks on nodes the rig lacks, and
    morph-weight tracks (the face rig owns the morph targets), are left out."""
    out: dict[str, Clip] = {}
    for anim in model.animations:
        tracks = []
        for ch in anim.channels:
            node = model.nodes[ch.node].name
            if ch.path not in PATHS or (rig is not None and node not in rig.node_names):
                continue
            tracks.append(Track(node, ch.path, ch.interpolation, ch.times, ch.values))
        extras = anim.extras if isinstance(anim.extras, dict) else {}
        loop = bool(extras.get("loop", False))
        fade = extras.get("fade", DEFAULT_FADE)
        if isinstance(fade, bool) or not isinstance(fade, (int, float)) or not 0 <= fade <= MAX_ACTION_SECONDS:
            raise FileError.single(model.path, 0, f"animation {anim.name!r}: extras fade must be a number of "
                                                  f"seconds from 0 to {MAX_ACTION_SECONDS:g}, got {fade!r:.40}")
        out[anim.name] = Clip(anim.name, tuple(tracks), loop, float(fade))
    return out


def euler_quaternion(rx: float, ry: float, rz: float) -> np.ndarray:
    """Y · X · Z rotation (the rig's order, thesis 4.3.2.1) as (x, y, z, w)."""
    m = rotation_y(ry) @ rotation_x(rx) @ rotation_z(rz)
    return matrix_quaternion(m)


def _catmull_rom_tangents(times: np.ndarray, values: np.ndarray) -> np.ndarray:
    """Tangents per unit time through every key; flat at the ends (ease in and out)."""
    tangents = np.zeros_like(values)
    for i in range(1, len(times) - 1):
        tangents[i] = (values[i + 1] - values[i - 1]) / (times[i + 1] - times[i - 1])
    return tangents


def load_clips_file(path: str | Path, rig: Rig) -> dict[str, Clip]:
    """Read a ``clips.toml`` (format in docs/stage.md); errors are ``path:line: message``."""
    doc = TomlDocument.load(path)
    problems: list[Problem] = []
    out: dict[str, Clip] = {}
    neutral = {n.name: n for n in rig.nodes}
    for key in doc.data:
        if key != "clip":
            problems.append(Problem(doc.path, doc.line_of(key), f"unknown field {key!r} (expected [[clip]] tables)"))
    for i, entry in enumerate(doc.data.get("clip", [])):
        line = doc.line_of("name", "clip", i)
        try:
            reject_unknown_keys(entry, {"name", "loop", "fade", "interpolation", "track"}, "clip")
            name = entry.get("name")
            if not isinstance(name, str) or not name:
                raise ValueError("a clip needs a name")
            interpolation = str(entry.get("interpolation", "linear")).lower()
            if interpolation not in ("linear", "step", "cubic"):
                raise ValueError(f"interpolation must be linear, step or cubic, not {interpolation!r}")
            fade = entry.get("fade", DEFAULT_FADE)
            if isinstance(fade, bool) or not isinstance(fade, (int, float)) or not 0 <= fade <= MAX_ACTION_SECONDS:
                raise ValueError(f"fade must be a number of seconds from 0 to {MAX_ACTION_SECONDS:g}")
            tracks = []
            for track in entry.get("track", []):
                tracks += _toml_track(track, neutral, interpolation)
            if not tracks:
                raise ValueError(f"clip {name!r} has no tracks")
            out[name] = Clip(name, tuple(tracks), bool(entry.get("loop", False)), float(fade))
        except ValueError as exc:
            problems.append(Problem(doc.path, line, str(exc)))
    if problems:
        raise FileError(problems)
    return out


def _toml_track(track: dict[str, Any], neutral: dict, interpolation: str) -> list[Track]:
    reject_unknown_keys(track, {"node", "rotation", "translation", "scale"}, "track")
    node = track.get("node")
    if node not in neutral:
        raise ValueError(f"track for unknown node {node!r}")
    base = neutral[node]
    out = []
    for path in PATHS:
        keys = track.get(path)
        if keys is None:
            continue
        if (not isinstance(keys, list) or not keys
                or not all(isinstance(k, list) and len(k) == 4 and all(isinstance(v, (int, float)) and
                                                                      not isinstance(v, bool) for v in k)
                           for k in keys)):
            raise ValueError(f"node {node!r}: {path} keys must be [time, x, y, z] lists")
        if not all(in_range(v, -MAX_CURVE_NUMBER, MAX_CURVE_NUMBER) for k in keys for v in k):
            raise ValueError(f"node {node!r}: {path} keys must be finite numbers from "
                             f"-{MAX_CURVE_NUMBER:g} to {MAX_CURVE_NUMBER:g}")
        if not all(0 <= k[0] <= MAX_ACTION_SECONDS for k in keys):
            raise ValueError(f"node {node!r}: {path} key times must be from 0 to {MAX_ACTION_SECONDS:g} s")
        keys = sorted(keys, key=lambda k: k[0])
        times = np.array([k[0] for k in keys], float)
        if np.any(np.diff(times) <= 0):
            raise ValueError(f"node {node!r}: two {path} keys at the same time")
        xyz = np.array([k[1:] for k in keys], float)
        if path == "rotation":      # degrees about X, Y, Z, on top of the neutral rotation
            rest = quaternion_matrix(np.asarray(base.rotation, float))
            values = np.array([matrix_quaternion(rest @ rotation_y(math.radians(y)) @ rotation_x(math.radians(x))
                                                 @ rotation_z(math.radians(z))) for x, y, z in xyz])
            for k in range(1, len(values)):
                if values[k] @ values[k - 1] < 0:
                    values[k] = -values[k]
        elif path == "translation":   # an offset from the neutral position
            values = xyz + np.asarray(base.translation, float)
        else:                         # a factor on the neutral scale
            values = xyz * np.asarray(base.scale, float)
        if interpolation == "cubic":
            tangents = _catmull_rom_tangents(times, values)
            out.append(Track(node, path, "CUBICSPLINE", times, np.stack([tangents, values, tangents], 1)))
        else:
            out.append(Track(node, path, interpolation.upper(), times, values))
    return out


def load_actor_clips(actor: ActorDefinition) -> dict[str, Clip]:
    """Every clip of an :class:`aria.actor.ActorDefinition`: the model's glTF
    animations, then its clips file (``clips = "…"`` in actor.toml, default
    ``clips.toml`` when present), which wins on equal names."""
    from aria.stage.assets import load_model
    clips: dict[str, Clip] = retargeted_clips(actor) if actor.data.get("clips_from") else {}
    if actor.model_path is not None and actor.model_path.exists():
        clips.update(clips_from_gltf(load_model(actor.model_path), actor.rig))
    named = actor.data.get("clips")
    path = actor.folder / (named if isinstance(named, str) else CLIPS_FILE)
    if path.exists():
        clips.update(load_clips_file(path, actor.rig))
    elif isinstance(named, str):
        # Not fatal: an actor folder copied without its clips still performs
        # (faces, actions); the warning names what is missing.
        warnings.warn(f"{actor.folder / 'actor.toml'}: clips file {named!r} does not exist; "
                      f"only the model's clips are available", stacklevel=2)
    return clips


def retargeted_clips(actor: ActorDefinition) -> dict[str, Clip]:
    """``clips_from = "ACTOR"`` with a ``[humanoid]`` table: that actor's clips
    on this one's humanoid bones (aria.stage.retarget)."""
    from aria.actor import load_actor
    from aria.stage.retarget import Retargeter
    from aria.stage.vrm import SHIPPED_BONES
    source = load_actor(str(actor.data["clips_from"]))
    bones = source.data.get("humanoid") or {bone: node for node, bone in SHIPPED_BONES.items()}
    target_bones = actor.data.get("humanoid")
    if not isinstance(target_bones, dict):
        raise FileError.single(actor.folder / "actor.toml", 0, "clips_from needs a [humanoid] table (bone = node)")
    retarget = Retargeter(source.rig, bones, actor.rig, target_bones)
    return {name: retarget.clip(clip) for name, clip in load_actor_clips(source).items()}


# ---------------------------------------------------------------------------
# playing


@dataclass
class _Layer:
    clip: Clip
    start: float
    time_scale: float
    fade: float

    def local_time(self, t: float) -> float:
        age = max(0.0, t - self.start) / self.time_scale
        if self.clip.loop and self.clip.duration > 0:
            return age % self.clip.duration
        return min(age, self.clip.duration)

    def finished(self, t: float) -> bool:
        return not self.clip.loop and (t - self.start) / self.time_scale >= self.clip.duration


class _ActorClips:
    """One actor's clips and what is playing now (runtime state)."""

    def __init__(self, rig: Rig, clips: dict[str, Clip], default: str | None):
        self.rig = rig
        self.clips = clips
        self.default = default if default in clips else None
        self.layers: list[_Layer] = []      # oldest first; the last one is fading in or playing
        index = {n: i for i, n in enumerate(rig.node_names)}
        driven = sorted({index[t.node] for c in clips.values() for t in c.tracks if t.node in index})
        self.driven = np.array(driven, dtype=int)
        self.neutral_t = np.array([rig.nodes[i].translation for i in driven]).reshape(-1, 3)
        self.neutral_r = np.array([rig.nodes[i].rotation for i in driven]).reshape(-1, 4)
        self.neutral_s = np.array([rig.nodes[i].scale for i in driven]).reshape(-1, 3)
        self.slot = {rig.node_names[i]: k for k, i in enumerate(driven)}
        neutral_local = _trs(self.neutral_t, self.neutral_r, self.neutral_s)
        self.neutral_inv = np.linalg.inv(neutral_local) if len(driven) else np.zeros((0, 4, 4))

    def start(self, clip: Clip, t: float, time_scale: float) -> None:
        self.layers.append(_Layer(clip, t, time_scale, clip.fade))

    def sample(self, layer: _Layer, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        tt, rr, ss = self.neutral_t.copy(), self.neutral_r.copy(), self.neutral_s.copy()
        lt = layer.local_time(t)
        for track in layer.clip.tracks:
            k = self.slot.get(track.node)
            if k is None:
                continue
            v = track.sample(lt)
            if track.path == "translation":
                tt[k] = v
            elif track.path == "rotation":
                rr[k] = v
            else:
                ss[k] = v
        return tt, rr, ss

    def advance(self, t: float) -> None:
        # a clip that played once hands over to the default clip
        if self.layers and self.layers[-1].finished(t) and self.default is not None \
                and self.layers[-1].clip.name != self.default:
            last = self.layers[-1]
            end = last.start + last.clip.duration * last.time_scale
            self.start(self.clips[self.default], end, 1.0)
        # layers hidden under a finished crossfade are no longer needed
        for i in range(len(self.layers) - 1, 0, -1):
            layer = self.layers[i]
            if layer.fade <= 0 or t - layer.start >= layer.fade:
                del self.layers[:i]
                break

    def local_transforms(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray] | None:
        if not self.layers or not len(self.driven):
            return None
        tt, rr, ss = self.sample(self.layers[0], t)
        for layer in self.layers[1:]:
            w = 1.0 if layer.fade <= 0 else min(1.0, max(0.0, (t - layer.start) / layer.fade))
            w = w * w * (3 - 2 * w)       # smoothstep: no kink at either end of a crossfade
            t2, r2, s2 = self.sample(layer, t)
            tt = tt + (t2 - tt) * w
            ss = ss + (s2 - ss) * w
            rr = np.array([slerp(a, b, w) for a, b in zip(rr, r2)])
        return tt, rr, ss


def _trs(t: np.ndarray, r: np.ndarray, s: np.ndarray) -> np.ndarray:
    out = np.zeros((len(t), 4, 4))
    if len(t):
        out[:, :3, :3] = quaternion_matrix(r) * s[:, None, :]
        out[:, :3, 3] = t
        out[:, 3, 3] = 1.0
    return out


@dataclass(frozen=True)
class _ReplaceClips:
    clips: dict


# A default clip's time: it starts at the first frame, but before any command
# timed in the past (a chase of the cues before a start bar), which supersede it.
FROM_THE_START = -math.inf


class ClipPlayer:
    """The stage's body animator: plays each actor's clips, crossfading, and
    combines them with the face rig's pose in the show's frame step."""

    def __init__(self) -> None:
        self._actors: dict[str, _ActorClips] = {}
        self._springs: dict = {}       # actor → aria.stage.springs.SpringPass (runtime state)
        self._pending: list[tuple[float | None, str, str, float]] = []
        self._lock = threading.Lock()
        self._time = -math.inf

    def add_actor(self, name: str, rig: Rig, clips: dict[str, Clip], default: str | None = None,
                  springs: tuple = ()) -> None:
        """Register an actor's clips; its ``default`` clip (actor.toml
        ``animation_default``) starts at the next frame and returns after
        every clip that plays once. ``springs``: spring-bone chains
        (aria.stage.springs.Chain) that follow the clips."""
        state = _ActorClips(rig, dict(clips), default)
        if springs:
            from aria.stage.springs import SpringPass
            self._springs[name] = SpringPass(rig, tuple(springs))
        with self._lock:
            self._actors[name] = state
            if state.default is not None:
                self._pending.append((FROM_THE_START, name, state.default, 1.0))

    def set_clips(self, actor: str, clips: dict[str, Clip]) -> None:
        """Replace an actor's clips (an artist re-exported them) at the next
        frame; the default clip starts again."""
        if actor not in self._actors:
            raise KeyError(actor)
        with self._lock:
            self._pending.append((None, actor, _ReplaceClips(dict(clips)), 1.0))

    # -- the BodyAnimator protocol -------------------------------------------
    def animation_names(self, actor: str) -> tuple[str, ...]:
        state = self._actors.get(actor)
        return tuple(state.clips) if state is not None else ()

    def play(self, actor: str, name: str, time_scale: float = 1.0, at: float | None = None) -> None:
        state = self._actors.get(actor)
        if state is None:
            raise KeyError(actor)
        if name not in state.clips:
            raise KeyError(name)
        low, high = TIME_SCALE_RANGE
        if not in_range(time_scale, low, high):
            raise ValueError(f"time scale must be between {low:g} and {high:g}, not {time_scale}")
        with self._lock:
            self._pending.append((at, actor, name, float(time_scale)))

    def playing(self, actor: str) -> str | None:
        """The clip the actor is playing (or fading into), as of the last frame."""
        state = self._actors[actor]
        return state.layers[-1].clip.name if state.layers else None

    def clip(self, actor: str, name: str) -> Clip:
        return self._actors[actor].clips[name]

    # -- the frame -------------------------------------------------------------
    def advance(self, t: float) -> None:
        """Apply the commands due by ``t`` (late ones now; future ones wait)."""
        with self._lock:
            due = [c for c in self._pending if c[0] is None or c[0] <= t]
            self._pending = [c for c in self._pending if not (c[0] is None or c[0] <= t)]
        due.sort(key=lambda c: t if c[0] is None else c[0])
        for at, actor, name, scale in due:
            state = self._actors[actor]
            if isinstance(name, _ReplaceClips):
                fresh = _ActorClips(state.rig, name.clips, state.default or None)
                self._actors[actor] = fresh
                if fresh.default is not None:
                    fresh.start(fresh.clips[fresh.default], t, 1.0)
                continue
            if at is None or at == FROM_THE_START:
                start = t
            else:
                start = max(at, self._time if math.isfinite(self._time) else at)
            state.start(state.clips[name], start, scale)
        for state in self._actors.values():
            state.advance(t)
        self._time = t

    def pose(self, actor: str, t: float, pose: RigPose) -> RigPose:
        """The rig pose with the actor's clips applied (see the module docs),
        then its spring bones."""
        posed = self._clip_pose(actor, t, pose)
        springs = self._springs.get(actor)
        return springs.apply(posed, t) if springs is not None else posed

    def _clip_pose(self, actor: str, t: float, pose: RigPose) -> RigPose:
        state = self._actors.get(actor)
        if state is None:
            return pose
        trs = state.local_transforms(t)
        if trs is None:
            return pose
        clip_local = _trs(*trs)
        local = pose.local.copy()
        idx = state.driven
        local[idx] = clip_local @ state.neutral_inv @ local[idx]
        world = np.empty_like(local)
        for i, parent in enumerate(state.rig.parents):
            world[i] = local[i] if parent < 0 else world[parent] @ local[i]
        return replace(pose, local=local, world=world)
