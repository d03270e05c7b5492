#!/usr/bin/env python3
"""Contact sheets of the shipped actors' faces, drawn offscreen (EGL), for
judging them by eye (docs/actors.md shows them):

    .venv/bin/python tools/contact_sheets.py [--out docs] [--actor Giggio]

For each actor, ``faces-<actor>-channels.png`` (every basic-library face
channel at −1.5, 0 and +1.5, close up), ``faces-<actor>-mouths.png`` (every
Preston Blair mouth shape), ``faces-<actor>-eyes.png`` (full look left,
right, up, down, and asleep) and ``faces-emotions.png`` (every emotion of
the actors' action files, both actors on the stage, from the wide stage
camera, cropped to them at the size they have there)."""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from aria.actor import ActorDefinition, load_actor  # noqa: E402
from aria.expressions.library import BASIC_CHANNELS  # noqa: E402
from aria.intelligence.score.visemes import SHAPES  # noqa: E402
from aria.paths import PROJECT_ROOT  # noqa: E402

ACTORS = ("Giggio", "Valquiria")
FACE_CHANNELS = tuple(c for c in BASIC_CHANNELS if not c.startswith("head_"))
CHANNEL_VALUES = (-1.5, 0.0, 1.5)
LOOKS = {"look left": {"eyes_horizontal": 1.0}, "look right": {"eyes_horizontal": -1.0},
         "look up": {"eyes_vertical": 1.0}, "look down": {"eyes_vertical": -1.0}}
TILE = (160, 160)


def emotions(actor: ActorDefinition) -> tuple[str, ...]:
    """The emotions of the actor's action file: the actions of the group
    Emocoes and the ungrouped ones (Tabela I.3; the sneeze is a sequence, not
    a face), then sleep where the actor has it."""
    names = [a.name for g in actor.actions.groups if g.name in ("Emocoes", "All") for a in g.actions
             if a.name != "Espirro"]
    return tuple(names) + tuple(a.name for a in actor.actions.all_actions() if a.name == "dormir")


def action_vector(actor: ActorDefinition, name: str) -> np.ndarray:
    """An action held at full strength: its micro-actions' expressions at the
    value of a constant curve, or 1 for the moving ones (noise around 1)."""
    v = np.zeros(len(actor.channels))
    action = next((a for a in actor.actions.all_actions() if a.name == name), None)
    for micro in action.micro if action is not None else ():
        level = micro.curve.params[0] if "constante" in micro.curve.names else 1.0
        v += level * actor.expressions.resolve(micro.expression).vector(actor.channels)
    return v


def vector(actor: ActorDefinition, weights: dict[str, float] | None = None, expression: str | None = None,
           strength: float = 1.0) -> np.ndarray:
    """A basic-library vector from channel weights and/or one created expression."""
    v = np.zeros(len(actor.channels))
    for name, w in (weights or {}).items():
        v[actor.channels.index(name)] += w
    if expression is not None:
        v += strength * actor.expressions.resolve(expression).vector(actor.channels)
    return v


def labelled(image: np.ndarray, label: str) -> np.ndarray:
    from PIL import Image, ImageDraw
    picture = Image.fromarray(np.ascontiguousarray(image))
    draw = ImageDraw.Draw(picture)
    draw.rectangle((0, 0, picture.width, 14), fill=(0, 0, 0))
    draw.text((3, 1), label, fill=(255, 255, 255))
    return np.asarray(picture)


def sheet(tiles: Sequence[np.ndarray], columns: int) -> np.ndarray:
    h, w = tiles[0].shape[:2]
    rows = -(-len(tiles) // columns)
    out = np.full((rows * h, columns * w, 3), 40, np.uint8)
    for i, tile in enumerate(tiles):
        r, c = divmod(i, columns)
        out[r * h:(r + 1) * h, c * w:(c + 1) * w] = tile
    return out


def face_stage(actor: ActorDefinition, size: tuple[int, int] = TILE, samples: int = 4):
    """An offscreen stage holding the actor alone, with its close-up camera."""
    from aria.stage.offscreen import OffscreenStage
    return OffscreenStage([actor], size=size, samples=samples, scenery=False)


def render_face(stage, actor: ActorDefinition, v: np.ndarray) -> np.ndarray:
    return stage.render_poses([actor.name], [actor.rig.pose(v)], f"face:{actor.name}")


def face_sheets(actor: ActorDefinition, out: Path) -> list[Path]:
    written = []
    with face_stage(actor) as stage:
        tiles = [labelled(render_face(stage, actor, vector(actor, {c: x})), f"{c} {x:+.1f}")
                 for c in FACE_CHANNELS for x in CHANNEL_VALUES]
        written.append(_save(out / f"faces-{actor.name.lower()}-channels.png", sheet(tiles, 6)))
        tiles = [labelled(render_face(stage, actor, vector(actor, expression=s)), s) for s in SHAPES]
        written.append(_save(out / f"faces-{actor.name.lower()}-mouths.png", sheet(tiles, 5)))
        tiles = [labelled(render_face(stage, actor, vector(actor, w)), name) for name, w in LOOKS.items()]
        tiles.append(labelled(render_face(stage, actor, vector(actor, expression="pisca")), "eyes closed"))
        written.append(_save(out / f"faces-{actor.name.lower()}-eyes.png", sheet(tiles, 5)))
    return written


def emotion_sheet(actors: Sequence[ActorDefinition], out: Path, size: tuple[int, int] = (1280, 720)) -> Path:
    """Every emotion on both actors at once, from the ``stage`` camera (the
    audience's view), cropped to the actors' upper bodies at the size they
    are drawn there: what reads here reads from the stalls."""
    from aria.stage.offscreen import OffscreenStage
    names = [a.name for a in actors]
    shown = ["neutral"] + list(dict.fromkeys(e for a in actors for e in emotions(a)))
    tiles = []
    with OffscreenStage(actors, size=size, samples=4) as stage:
        for emotion in shown:
            poses = [a.rig.pose(action_vector(a, emotion)) for a in actors]
            image = stage.render_poses(names, poses, "stage")
            h, w = image.shape[:2]
            crop = image[int(h * 0.03):int(h * 0.40), int(w * 0.24):int(w * 0.76)]
            who = [a.name for a in actors if emotion != "neutral" and emotion not in emotions(a)]
            tiles.append(labelled(crop, emotion + (f" ({', '.join(who)}: none)" if who else "")))
    return _save(out / "faces-emotions.png", sheet(tiles, 2))


def _save(path: Path, image: np.ndarray) -> Path:
    from aria.stage.offscreen import save_png
    save_png(path, image)
    print(f"wrote {path} ({image.shape[1]}x{image.shape[0]})")
    return path


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--out", type=Path, default=PROJECT_ROOT / "docs")
    parser.add_argument("--actor", choices=ACTORS, action="append", help="only this actor's face sheets")
    args = parser.parse_args(argv)
    args.out.mkdir(parents=True, exist_ok=True)
    actors = [load_actor(PROJECT_ROOT / "actors" / name.lower()) for name in ACTORS]
    for actor in actors:
        if args.actor is None or actor.name in args.actor:
            face_sheets(actor, args.out)
    if args.actor is None:
        emotion_sheet(actors, args.out)
    return 0


if __name__ == "__main__":
    sys.exit(main())
