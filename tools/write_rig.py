"""Writes actors/<name>/actor.toml for the two shipped singers.

The rig files are plain TOML meant to be edited by hand; this script only
exists so both singers share one node tree, mirrored left/right, with their
own proportions. Run it again after changing a proportion here."""

from __future__ import annotations

import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent

# Cartoon proportions (about four and a half heads tall, big heads and eyes)
# so faces read from the back of a hall and on a kiosk screen; the stage's
# geometry (tools/make_actors.py) is built around these numbers.
SINGERS = {
    "giggio": dict(title="Giggio", voice="tenor", range=("C3", "C5"), vibrato=(5.6, 50, 0.3), breathiness=0.05, hips=0.78, torso=0.46, head=0.19, shoulder=0.2,
                   upper_arm=0.25, lower_arm=0.22, leg=0.38, eye_x=0.068),
    "valquiria": dict(title="Valquiria", voice="soprano", range=("C4", "C6"), vibrato=(5.8, 55, 0.28),
                      breathiness=0.08, hips=0.76, torso=0.44, head=0.18, shoulder=0.175,
                      upper_arm=0.23, lower_arm=0.21, leg=0.37, eye_x=0.064),
}


def node(name, parent, t=(0.0, 0.0, 0.0)):
    lines = ["[[node]]", f'name = "{name}"']
    if parent:
        lines.append(f'parent = "{parent}"')
    lines.append(f"translation = [{t[0]:.4g}, {t[1]:.4g}, {t[2]:.4g}]")
    return "\n".join(lines) + "\n"


def micro(expression, obj, **fields):
    lines = ["[[micro]]", f'expression = "{expression}"', f'object = "{obj}"']
    for key, value in fields.items():
        if isinstance(value, str):
            lines.append(f'{key} = "{value}"')
        elif isinstance(value, (list, tuple)):
            lines.append(f"{key} = [{', '.join(f'{v:g}' for v in value)}]")
        else:
            lines.append(f"{key} = {value:g}")
    return "\n".join(lines) + "\n"


def actor_toml(key: str, p: dict) -> str:
    h, ex = p["head"], p["eye_x"]
    out = [f'''# {p["title"]}, the {p["voice"]}: rig data (thesis Appendix I, SPEC §1).
# Units: metres and radians; Y up, the actor faces +Z, its left is +X.
# Node rotations are glTF quaternions [x, y, z, w] (identity when omitted).
# The head turns through three nested nodes, Y outermost, then X, then Z
# (thesis 4.3.2.1), so it always turns about a vertical axis.

name = "{p["title"]}"
voice = "{p["voice"]}"
expressions = "expressions.toml"
actions = "actions.txt"
model = "{key}.glb"
clips = "clips.toml"
animation_default = "idle"
extra_channels = []

[singing]                      # the singing voice over the {p["voice"]} preset (docs/actors.md, docs/voice.md)
range = ["{p["range"][0]}", "{p["range"][1]}"]
vibrato_rate = {p["vibrato"][0]:g}              # Hz
vibrato_cents = {p["vibrato"][1]:g}              # ± cents at full depth
vibrato_delay = {p["vibrato"][2]:g}            # s into a long note before it starts
breathiness = {p["breathiness"]:g}

''']
    tree = [
        (key, None, (0, 0, 0)),
        ("hips", key, (0, p["hips"], 0)),
        ("torso", "hips", (0, 0.05, 0)),
        ("neck", "torso", (0, p["torso"], 0)),
        ("head_rot_y", "neck", (0, 0.07, 0)),
        ("head_rot_x", "head_rot_y", (0, 0, 0)),
        ("head_rot_z", "head_rot_x", (0, 0, 0)),
        ("head", "head_rot_z", (0, h, 0)),
        ("hair", "head", (0, 0, 0)),
        ("nose", "head", (0, -0.005, h * 0.95)),
        ("mouth", "head", (0, -0.45 * h, 0.83 * h)),
        ("jaw", "head", (0, -0.35 * h, 0.2 * h)),
    ]
    for side, sx in (("left", 1), ("right", -1)):
        tree += [
            (f"eye_{side}", "head", (sx * ex, 0.2 * h, 0.8 * h)),
            (f"pupil_{side}", f"eye_{side}", (0, 0, 0.19 * h)),
            (f"lid_upper_{side}", "head", (sx * ex, 0.2 * h, 0.8 * h)),
            (f"lid_lower_{side}", "head", (sx * ex, 0.2 * h, 0.8 * h)),
            (f"brow_{side}", "head", (sx * ex, 0.52 * h, 0.83 * h)),
            (f"shoulder_{side}", "torso", (sx * p["shoulder"], p["torso"] - 0.06, 0)),
            (f"elbow_{side}", f"shoulder_{side}", (0, -p["upper_arm"], 0)),
            (f"hand_{side}", f"elbow_{side}", (0, -p["lower_arm"], 0)),
            (f"leg_{side}", "hips", (sx * 0.09, 0, 0)),
            (f"knee_{side}", f"leg_{side}", (0, -p["leg"], 0)),
            (f"foot_{side}", f"knee_{side}", (0, -p["leg"] + 0.04, 0)),
        ]
    out.append("# ---- node tree (neutral pose) ----\n")
    out += [node(*n) + "\n" for n in tree]
    out.append("# ---- micro-expressions: what each basic expression does at intensity 1 ----\n")
    m = []
    m.append(micro("ahh", "mouth", morph_target="ahh"))
    m.append(micro("ahh", "jaw", rotation_x=0.16))
    m.append(micro("ohh", "mouth", morph_target="ohh"))
    for side, sx in (("left", 1), ("right", -1)):
        m.append(micro(f"doubt_{side}", "mouth", morph_target=f"doubt_{side}"))
        m.append(micro(f"smile_{side}", "mouth", morph_target=f"smile_{side}"))
        m.append(micro(f"smile_{side}", f"lid_lower_{side}", rotation_x=-0.12))
        m.append(micro(f"blink_{side}", f"lid_upper_{side}", rotation_x=1.25))
        m.append(micro(f"brow_{side}", f"brow_{side}", rotation_z=sx * 0.3, translation=[0, 0.012, 0]))
        m.append(micro(f"lid_{side}", f"lid_lower_{side}", rotation_x=-0.45))
    for side in ("left", "right"):
        m.append(micro("eyes_vertical", f"eye_{side}", rotation_x=-0.35))
    for side in ("left", "right"):    # the lids follow the gaze up and down, so the pupil stays in view
        m.append(micro("eyes_vertical", f"lid_upper_{side}", rotation_x=-0.2))
        m.append(micro("eyes_vertical", f"lid_lower_{side}", rotation_x=-0.15))
    for side in ("left", "right"):
        m.append(micro("eyes_horizontal", f"eye_{side}", rotation_y=0.5))
    m.append(micro("head_x", "head_rot_x", rotation_x=-0.5236))
    m.append(micro("head_y", "head_rot_y", rotation_y=0.7853))
    m.append(micro("head_z", "head_rot_z", rotation_z=0.35))
    out += [x + "\n" for x in m]
    out += limits_toml()
    return "".join(out).rstrip() + "\n"


# (node, field or morph target, low, high)
LIMITS = [("mouth", "ahh", 0.0, 1.3), ("mouth", "ohh", 0.0, 1.4),
          ("mouth", "smile_left", -1.2, 1.2), ("mouth", "smile_right", -1.2, 1.2),
          ("mouth", "doubt_left", -0.6, 1.0), ("mouth", "doubt_right", -0.6, 1.0),
          ("jaw", "rotation_x", 0.0, 0.21)] + [
    entry for side in ("left", "right") for entry in (
        (f"eye_{side}", "rotation_x", -0.45, 0.3), (f"eye_{side}", "rotation_y", -0.55, 0.55),
        (f"lid_upper_{side}", "rotation_x", -0.3, 1.25), (f"lid_lower_{side}", "rotation_x", -0.5, 0.4))]


def limits_toml() -> list[str]:
    return ["# ---- limits: the ranges the face's geometry is built for (docs/actors.md) ----\n"
            "# Summed angles and morph weights are clamped to them, so any intensity\n"
            "# (extrapolation: -1.5, +1.5) keeps the pupils in the eyes, the lids on\n"
            "# the eyes and the mouth a closed surface inside the face.\n"] + [limit(*e) + "\n" for e in LIMITS]


def limit(obj, field, low, high):
    lines = ["[[limit]]", f'object = "{obj}"']
    if field.startswith("rotation_"):
        lines.append(f"{field} = [{low:g}, {high:g}]")
    else:
        lines += [f'morph_target = "{field}"', f"weight = [{low:g}, {high:g}]"]
    return "\n".join(lines) + "\n"


def main() -> int:
    for key, proportions in SINGERS.items():
        path = ROOT / "actors" / key / "actor.toml"
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(actor_toml(key, proportions), encoding="utf-8")
        print(f"wrote {path.relative_to(ROOT)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
