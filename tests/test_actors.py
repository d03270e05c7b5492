import numpy as np
import pytest

from aria.actions.compositor import Compositor, Overrides
from aria.actor import load_actor
from aria.errors import FileError
from aria.expressions import BASIC_CHANNELS

from core_fixtures import DATA, PROJECT

THESIS_NAMES = ("pisca", "rotx", "roty", "rotz", "olho_hor", "bocejo", "assobio", "triste", "feliz", "medo")
ENGLISH = ("blink", "look_side", "yawn", "whistle", "sad", "happy", "fear")
BLAIR = ("AI", "E", "O", "U", "etc", "L", "WQ", "MBP", "FV", "rest")
MOUTH = {"ahh", "ohh", "doubt_left", "doubt_right", "smile_left", "smile_right"}


@pytest.fixture(params=["giggio", "valquiria"])
def actor(request):
    return load_actor(request.param)


def test_every_basic_expression_moves_something(actor):
    covered = {m.expression for m in actor.rig.micro}
    assert covered >= set(BASIC_CHANNELS)
    rest = actor.rig.pose(np.zeros(len(actor.channels)))
    for i, name in enumerate(BASIC_CHANNELS):
        v = np.zeros(len(actor.channels))
        v[i] = 1.0
        pose = actor.rig.pose(v)
        moved = (not np.allclose(pose.local, rest.local)) or (not np.allclose(pose.morph_weights, rest.morph_weights))
        assert moved, name


def test_created_expressions_cover_the_thesis_and_blair(actor):
    for name in THESIS_NAMES + ENGLISH + BLAIR + ("rotY",):
        assert name in actor.expressions, name
    for name in BLAIR:
        assert set(actor.expressions[name].weights) <= MOUTH, name      # built from ahh/ohh/smile/doubt
    assert actor.expressions["triste"].weights["smile_left"] == -1.0     # thesis Figura 3.3


def test_action_file_holds_tabela_i3_verbatim(actor):
    text = actor.actions_path.read_text(encoding="utf-8")
    printed = (DATA / "tabela_I3.txt").read_text(encoding="utf-8")
    body = printed[printed.index("ActionGroup NaoIntencionais"):]
    assert body.strip() in text
    groups = [g.name for g in actor.actions.groups]
    assert groups[:2] == ["NaoIntencionais", "Emocoes"] and {"Labial", "Olhos", "Cabeca"} <= set(groups)
    cabeca = actor.actions.group("Cabeca")
    assert {"sim", "nao", "olhar_em_volta"} <= set(cabeca.action_names)


def test_breathing_and_blinking_run_by_default(actor):
    comp = Compositor(seed=7)
    comp.add_actor(actor.name, actor.actions, actor.expressions)
    values = np.array([comp.actor_vector(comp.evaluate(k / 30), actor.name) for k in range(30 * 30)])
    blink = values[:, BASIC_CHANNELS.index("blink_left")]
    closes = np.count_nonzero(np.diff((blink > 0.5).astype(int)) == 1)
    assert 5 <= closes <= 40                          # blinks every few seconds over 30 s
    assert np.ptp(values[:, BASIC_CHANNELS.index("head_x")]) > 0.01     # breathing nods the head a little
    assert {g.name: g.active for g in comp.groups(actor.name)}["NaoIntencionais"] == "respirar"


def test_the_two_singers_differ():
    giggio, valquiria = load_actor("giggio"), load_actor("valquiria")
    assert (giggio.name, valquiria.name) == ("Giggio", "Valquiria")
    assert (giggio.voice, valquiria.voice) == ("tenor", "soprano")
    assert giggio.expressions["triste"].weights != valquiria.expressions["triste"].weights


def test_a_broken_actor_names_the_line(tmp_path):
    folder = tmp_path / "broken"
    folder.mkdir()
    source = (PROJECT / "actors" / "giggio" / "actor.toml").read_text(encoding="utf-8")
    lines = source.splitlines()
    target = next(i for i, line in enumerate(lines) if line.startswith('object = "jaw"'))
    lines[target] = 'object = "chin"'
    (folder / "actor.toml").write_text("\n".join(lines) + "\n", encoding="utf-8")
    with pytest.raises(FileError) as caught:
        load_actor(folder)
    problem = caught.value.problems[0]
    assert problem.path.endswith("actor.toml") and "unknown node 'chin'" in problem.message
    assert lines[problem.line - 1].startswith("expression =")       # the micro-expression's own line
    assert abs(problem.line - 1 - target) <= 2
    with pytest.raises(FileError, match="no such actor"):
        load_actor(tmp_path / "nobody")


def test_reloading_a_changed_action_file_while_running(tmp_path):
    from aria.actor import reload_actions
    import shutil
    folder = tmp_path / "giggio"
    shutil.copytree(PROJECT / "actors" / "giggio", folder, ignore=shutil.ignore_patterns("*.glb"))
    actor = load_actor(folder)
    comp = Compositor(seed=1)
    comp.add_actor(actor.name, actor.actions, actor.expressions, start_defaults=False)
    running = comp.execute(actor.name, "Emocoes", "feliz", at=0.0)
    comp.evaluate(0.5)
    path = folder / "actions.txt"
    original = path.read_text(encoding="utf-8")
    # A broken edit is refused whole; the old definitions stay in force.
    path.write_text(original.replace("Action feliz 1 5 1", "Action feliz 1 five 1"), encoding="utf-8")
    with pytest.raises(FileError) as caught:
        reload_actions(actor)
    assert "tdur must be a number, got 'five'" in str(caught.value)
    # A good edit replaces the definitions; the running instance carries on.
    path.write_text(original + "\nActionGroup Novo\n  Action aceno 0.2 1 0.2\n    rotz 0 0 0 0 constante 0.5\n",
                    encoding="utf-8")
    actor = reload_actions(actor)
    comp.replace_actions(actor.name, actor.actions)
    comp.evaluate(1.0)
    assert running in comp.running()
    comp.execute(actor.name, "Novo", "aceno", at=1.0)
    v = comp.actor_vector(comp.evaluate(1.5), actor.name)
    assert v[BASIC_CHANNELS.index("head_z")] == pytest.approx(0.5)
    assert v[BASIC_CHANNELS.index("smile_left")] != 0


@pytest.mark.parametrize("entry, message", [
    ('object = "eye_left"\nrotation_y = [0.5, -0.5]', "low 0.5 is above high -0.5"),
    ('object = "eyeball"\nrotation_y = [-0.5, 0.5]', "unknown node 'eyeball'"),
    ('object = "mouth"\nmorph_target = "ahh"', "weight (low, high) must be a list of 2 numbers"),
    ('object = "mouth"\nrotation_x = [0, 1]\nmorph_target = "ahh"\nweight = [0, 1]', "names one of"),
    ('object = "mouth"\nmorph_target = "grin"\nweight = [0, 1]', "morph target 'grin'"),
])
def test_a_broken_limit_names_its_line(tmp_path, entry, message):
    folder = tmp_path / "broken"
    folder.mkdir()
    source = (PROJECT / "actors" / "giggio" / "actor.toml").read_text(encoding="utf-8")
    for name in ("expressions.toml", "actions.txt"):
        (folder / name).write_text((PROJECT / "actors" / "giggio" / name).read_text(encoding="utf-8"),
                                   encoding="utf-8")
    source = source.replace('model = "giggio.glb"\n', "")
    lines = source.rstrip("\n").splitlines() + ["", "[[limit]]"] + entry.splitlines()
    (folder / "actor.toml").write_text("\n".join(lines) + "\n", encoding="utf-8")
    with pytest.raises(FileError) as caught:
        load_actor(folder)
    problem = caught.value.problems[0]
    assert problem.path.endswith("actor.toml") and message in problem.message, problem
    if "grin" not in message:                           # the rig's own check reports line 1
        assert lines[problem.line - 1].startswith("object =")


def test_the_shipped_limits_hold_the_eyes_and_mouth(actor):
    rest = actor.rig.pose(np.zeros(len(actor.channels)))
    for channel in ("eyes_horizontal", "eyes_vertical", "ahh", "ohh", "smile_left"):
        for w in (-1.5, 1.5):
            v = np.zeros(len(actor.channels))
            v[actor.channels.index(channel)] = w
            pose = actor.rig.pose(v)
            assert np.all(pose.morph_weights >= -1.2) and np.all(pose.morph_weights <= 1.4), (channel, w)
            for (node, target), weight in zip(pose.morph_targets, pose.morph_weights):
                if target in ("ahh", "ohh"):
                    assert weight >= 0.0, (channel, w, target)
            eye = pose.local[pose.node_index("eye_left")][:3, 2]
            assert np.degrees(np.arccos(np.clip(eye @ rest.local[rest.node_index("eye_left")][:3, 2], -1, 1))) < 33


def test_sadness_shows_through_a_held_sung_vowel(actor):
    """The lip-sync group is composited over the emotions and owns the mouth
    while a vowel is held; triste must still read by brows, lids and head."""
    comp = Compositor(seed=3)
    comp.add_actor(actor.name, actor.actions, actor.expressions, start_defaults=False)
    comp.execute(actor.name, "Emocoes", "triste", at=0.0)
    comp.execute(actor.name, "Labial", "AI", Overrides(time_in=0.1, time_dur=4.0, time_out=0.2), at=0.5)
    names = actor.channels.names
    for t in np.arange(1.5, 4.0, 0.25):
        v = dict(zip(names, comp.actor_vector(comp.evaluate(float(t)), actor.name)))
        assert v["ahh"] > 0.9, "the vowel holds the mouth open"
        assert v["brow_left"] < -0.3 and v["brow_right"] < -0.3, v
        assert v["blink_left"] > 0.1 and v["head_x"] < -0.1, v
