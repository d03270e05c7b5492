"""The shipped faces hold together under every intensity (issue 17): real
offscreen EGL renders of each actor's close-up in an ID pass, where every
vertex is painted flat (emission 1) in the colour of what it is: skin, lips,
the inside of the mouth, the moustache, the eyeball, iris, pupil, the rest.
Pixels are then counted by class: no skin or background shows inside the
mouth's outline, the lips never thin to a line, the mouth stays inside the
face and the lip corners do not come through the moustache; the pupils stay
whole inside the eyes at full look left, right, up and down."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from scipy import ndimage

from aria.expressions.library import BASIC_CHANNELS
from aria.intelligence.score.visemes import SHAPES
from aria.stage.offscreen import OffscreenStage, load_actor_asset
from aria.stage.scene import default_layout
from stage_helpers import vector

SIZE = (160, 160)
# ID colours: each class one corner of the RGB cube (robust to any lighting curve)
BACKGROUND, SKIN, LIPS, INSIDE, MOUSTACHE, WHITE, IRIS, PUPIL = range(8)
CODES = {SKIN: (1, 0, 0), LIPS: (0, 1, 0), INSIDE: (0, 0, 1), MOUSTACHE: (1, 1, 0), WHITE: (0, 1, 0),
         IRIS: (0, 1, 1), PUPIL: (1, 0, 1)}
OTHER = (1, 1, 1)
SKIN_NODES = ("head", "jaw", "nose")
FACE_CHANNELS = tuple(c for c in BASIC_CHANNELS if not c.startswith("head_"))


def id_asset(actor, classes: dict[int, tuple[int, int, int]]):
    """The actor's model painted by class (``classes``: class -> colour; the
    rest white), unlit."""
    asset = load_actor_asset(actor)
    colors = np.tile(np.array(OTHER, np.float32), (len(asset.positions), 1))
    node_of = np.empty(len(asset.positions), object)
    for start, end, entry in asset.runs:
        node_of[start:end] = asset.model.nodes[entry].name
    kinds = np.full(len(asset.positions), -1)
    kinds[np.isin(node_of, SKIN_NODES)] = SKIN
    kinds[np.char.startswith(node_of.astype(str), "eye_")] = WHITE
    pupil = np.char.startswith(node_of.astype(str), "pupil_")
    dark = asset.colors.max(axis=1) < 0.02
    kinds[pupil] = np.where(dark[pupil], PUPIL, IRIS)
    mouth_blocks = [b for b in asset.morphs if b.node == "mouth"]
    disc = mouth_blocks[0]
    span = slice(disc.start, disc.start + len(disc.base_positions))
    lip_color = asset.colors[span.stop - 1]                     # the outer ring is all lips
    is_lip = np.abs(asset.colors[span] - lip_color).max(axis=1) < 1e-3
    kinds[span] = np.where(is_lip, LIPS, INSIDE)
    for block in mouth_blocks[1:]:                              # what moves with the mouth: the moustache
        kinds[block.start:block.start + len(block.base_positions)] = MOUSTACHE
    for kind, color in classes.items():
        colors[kinds == kind] = color
    material = asset.material.copy()
    material[:, 1] = 1.0
    return dataclasses.replace(asset, colors=colors, material=material)


def classify(image: np.ndarray, classes: dict[int, tuple[int, int, int]]) -> np.ndarray:
    bits = image > 0.5 * image.max()
    out = np.full(image.shape[:2], -1)
    out[~bits.any(axis=2)] = BACKGROUND
    for kind, color in classes.items():
        out[np.all(bits == np.array(color, bool), axis=2)] = kind
    return out


class Faces:
    """One ID-pass stage per actor on a shared context."""

    def __init__(self, ctx, actor, classes):
        self.actor, self.classes = actor, classes
        self.stage = OffscreenStage([], size=SIZE, layout=default_layout([actor.name]), samples=0, ctx=ctx,
                                    scenery=False, antialias=False)     # flat class colours, no blended outlines
        self.stage.renderer.add_actor(id_asset(actor, classes))

    def render(self, v: np.ndarray) -> np.ndarray:
        image = self.stage.render_poses([self.actor.name], [self.actor.rig.pose(v)], f"face:{self.actor.name}")
        return classify(image, self.classes)


def mouth_cases(actor):
    cases = [(f"{c} {x:+.1f}", vector(actor, **{c: x})) for c in FACE_CHANNELS for x in (-1.5, 1.5)]
    cases += [(s, actor.expressions[s].vector(actor.channels)) for s in SHAPES]
    cases += [(e, actor.expressions[e].vector(actor.channels)) for e in ("feliz", "triste", "medo", "surpresa")]
    return cases


def mouth_faults(ids: np.ndarray, neutral_lips: int) -> dict[str, int]:
    """Counts of what must not be: skin/background inside the mouth outline,
    the inside of the mouth outside the lips (inverted lips, seams), mouth
    pixels touching the background, lips shrunk, lips through the moustache."""
    mouth = (ids == LIPS) | (ids == INSIDE)
    shape = mouth | (ids == MOUSTACHE)
    holes = ndimage.binary_fill_holes(shape) & ~shape
    lipped = ndimage.binary_fill_holes((ids == LIPS) | (ids == MOUSTACHE))
    faults = {"holes": int(np.count_nonzero(holes & ((ids == SKIN) | (ids == BACKGROUND)))),
              "inside_out": int(np.count_nonzero((ids == INSIDE) & ~lipped)),
              "outside_face": int(np.count_nonzero(ndimage.binary_dilation(mouth) & (ids == BACKGROUND))),
              "thin_lips": int(np.count_nonzero(ids == LIPS) < 0.55 * neutral_lips)}
    moustache = ids == MOUSTACHE
    above = np.maximum.accumulate(moustache, axis=0)
    below = np.maximum.accumulate(moustache[::-1], axis=0)[::-1]
    faults["through_moustache"] = int(np.count_nonzero((ids == LIPS) & above & below))
    return faults


def _faces(request, ctx, kinds):
    """Each actor's ID-pass stage with ``kinds`` coloured, released after the module."""
    faces = Faces(ctx, request.getfixturevalue(request.param), {k: CODES[k] for k in kinds})
    yield faces
    faces.stage.release()


@pytest.fixture(scope="module", params=["giggio", "valquiria"])
def mouth_faces(request, ctx):
    yield from _faces(request, ctx, (SKIN, LIPS, INSIDE, MOUSTACHE))


def test_the_mouth_stays_whole_under_every_channel_extreme_and_shape(mouth_faces):
    actor = mouth_faces.actor
    rest = mouth_faces.render(vector(actor))
    neutral_lips = int(np.count_nonzero(rest == LIPS))
    assert neutral_lips > 150, "the lips are seen at rest"
    assert not any(mouth_faults(rest, neutral_lips).values())
    broken = {}
    for name, v in mouth_cases(actor):
        faults = {k: n for k, n in mouth_faults(mouth_faces.render(v), neutral_lips).items() if n > 2}
        if faults:
            broken[name] = faults
    assert not broken, f"{actor.name}: {broken}"


def test_the_id_pass_sees_a_gap_in_the_lips(mouth_faces):
    """The check itself: with the rig's limits off, an extrapolated ``ohh`` at
    −1.5 inverts the lips (what the issue saw), and the counts say so."""
    actor = mouth_faces.actor
    neutral_lips = int(np.count_nonzero(mouth_faces.render(vector(actor)) == LIPS))
    unlimited = dataclasses.replace(actor, rig=type(actor.rig)(actor.channels, actor.rig.nodes, actor.rig.micro))
    mouth_faces.actor = unlimited
    try:
        faults = [mouth_faults(mouth_faces.render(vector(actor, **{c: -1.5})), neutral_lips) for c in ("ohh", "ahh")]
    finally:
        mouth_faces.actor = actor
    assert any(f["thin_lips"] or f["holes"] > 2 or f["inside_out"] > 2 for f in faults), faults


@pytest.fixture(scope="module", params=["giggio", "valquiria"])
def eye_faces(request, ctx):
    yield from _faces(request, ctx, (SKIN, WHITE, IRIS, PUPIL))


def pupils(ids: np.ndarray) -> list[tuple[int, int]]:
    """Per pupil (left to right in the image): (pixels, pixels of its rim on skin or background)."""
    labels, n = ndimage.label(ids == PUPIL)
    out = []
    for k in range(1, n + 1):
        blob = labels == k
        if np.count_nonzero(blob) < 3:
            continue
        rim = ndimage.binary_dilation(blob, iterations=2) & ~blob
        out.append((int(np.count_nonzero(blob)), int(np.count_nonzero(rim & ((ids == SKIN) | (ids == BACKGROUND)))),
                    float(np.argwhere(blob)[:, 1].mean())))
    return [(size, rim) for size, rim, _ in sorted(out, key=lambda p: p[2])]


@pytest.mark.parametrize("look", [{"eyes_horizontal": 1.5}, {"eyes_horizontal": -1.5}, {"eyes_vertical": 1.5},
                                  {"eyes_vertical": -1.5}, {"eyes_horizontal": 1.5, "eyes_vertical": 1.5}])
def test_the_pupils_stay_in_the_eyes_at_full_look(eye_faces, look):
    actor = eye_faces.actor
    rest = pupils(eye_faces.render(vector(actor)))
    assert len(rest) == 2 and min(size for size, _ in rest) > 12, rest
    looked = pupils(eye_faces.render(vector(actor, **look)))
    assert len(looked) == 2, f"{actor.name} {look}: both pupils seen ({looked})"
    for (size, rim), (size0, _) in zip(looked, rest):
        assert size > 0.6 * size0, f"{actor.name} {look}: a pupil half hidden ({size} of {size0} px)"
        assert rim == 0, f"{actor.name} {look}: a pupil touches the skin ({rim} px)"


def corner_lift(ids: np.ndarray) -> float:
    """How far (pixels) the mouth's corners sit above its middle: a smile is
    positive, a frown negative."""
    mouth = (ids == LIPS) | (ids == INSIDE)
    cols = np.where(mouth.any(axis=0))[0]
    left, right = cols.min(), cols.max()
    middle = (left + right) // 2

    def row(a: int, b: int) -> float:
        return float(np.argwhere(mouth[:, a:b + 1])[:, 0].mean())
    return row(middle - 2, middle + 2) - (row(left, left + 2) + row(right - 2, right)) / 2


def test_the_emotions_read_by_mouth_and_eyes(mouth_faces, ctx):
    """feliz smiles with the eyes open (it read as a sleepy squint), medo
    opens the eyes wide over a mouth whose corners fall (it read as a grin),
    triste turns the corners down under heavy lids."""
    actor = mouth_faces.actor
    eyes = Faces(ctx, actor, {k: CODES[k] for k in (SKIN, WHITE, IRIS, PUPIL)})
    try:
        def read(v):
            return corner_lift(mouth_faces.render(v)), np.count_nonzero(np.isin(eyes.render(v), (WHITE, IRIS, PUPIL)))
        lift0, eye0 = read(vector(actor))
        emotion = {name: read(actor.expressions[name].vector(actor.channels)) for name in ("feliz", "medo", "triste")}
    finally:
        eyes.stage.release()
    assert emotion["feliz"][0] > lift0 + 5 and emotion["feliz"][1] > 0.8 * eye0, (lift0, eye0, emotion)
    assert emotion["medo"][0] < min(0.0, lift0 - 5) and emotion["medo"][1] > 1.25 * eye0, (lift0, eye0, emotion)
    assert emotion["triste"][0] < lift0 - 5 and emotion["triste"][1] < 0.85 * eye0, (lift0, eye0, emotion)
