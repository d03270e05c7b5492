import pytest

from aria.actions.actionfile import ALL_GROUP, load_action_file, parse_action_file
from aria.actions.curves import Impulse, Noise, Sine, Spline
from aria.errors import FileError

from core_fixtures import actions


def test_tabela_i3_loads_as_printed(tabela_i3):
    assert [g.name for g in tabela_i3.groups] == ["NaoIntencionais", "Emocoes"]
    nao, emo = tabela_i3.groups
    assert nao.alpha == 0 and nao.default == "respirar" and nao.action_names == ("pisca", "respirar")
    assert emo.default is None
    assert emo.action_names == ("Espirro", "triste", "feliz", "MedoBarata", "assobio")
    respirar = nao.action("respirar")
    assert (respirar.tin, respirar.tdur, respirar.tout) == (0, 0, 0)
    rotx = respirar.micro[0]
    assert rotx.expression == "rotx" and (rotx.tstart, rotx.tin, rotx.tdur, rotx.tout) == (0, 1, 3, 1)
    assert rotx.curve == Sine(8, 0.1) and rotx.trigger == Impulse(1, 1, 0.15)
    assert respirar.micro[1].curve == Impulse(0.9, 1, 0.15, 0.1) and respirar.micro[1].trigger is None
    espirro = emo.action("Espirro")
    assert (espirro.tin, espirro.tdur, espirro.tout) == (0.1, 9.6, 0.3)
    assert espirro.micro[0].curve == Spline(0, 0, 3.5, 1, 4, -2, 5, -2, 7, 0)
    assert espirro.micro[4].curve == Noise(0.3, 1)      # "ruído" with its accent
    assert [m.line for m in espirro.micro] == [17, 18, 19, 20, 21, 22]


def test_tabela_4_2_micro_action_on_the_action_line():
    parsed = actions("ActionGroup Cabeca\nAction nao 0.5 50 0.5 rotY 0 0 0 0 Sin 1.5\n")
    nao = parsed.group("Cabeca").action("nao")
    assert (nao.tin, nao.tdur, nao.tout) == (0.5, 50, 0.5)
    assert len(nao.micro) == 1 and nao.micro[0].expression == "rotY" and nao.micro[0].curve == Sine(1.5)


def test_keywords_and_curves_case_insensitive_names_case_sensitive():
    parsed = actions("actiongroup G 0.25\n  ACTION a 1 2 3\n    rotx 0 0 0 0 SPLINE 0 0 1 1\n"
                     "    roty 0 0 0 0 constant 2 TRIGGERED_BY Impulse 1 1 0.15\n")
    group = parsed.group("G")
    assert group.alpha == 0.25 and group.action("a") is not None and group.action("A") is None
    with pytest.raises(FileError, match="unknown expression 'ROTX'"):
        actions("ActionGroup G\nAction a 1 1 1\n  ROTX 0 0 0 0 constante\n")


def test_basic_channel_names_are_expressions_too():
    parsed = actions("ActionGroup G\nAction a 1 1 1\n  head_y 0 0 0 0 sin 2 0.5\n  ahh 0 0 1 0 constante 1\n")
    assert parsed.group("G").action("a").expressions == ("head_y", "ahh")


def test_syntax_only_without_an_actor():
    parsed = parse_action_file("ActionGroup G\nAction a 1 1 1\n  anything 0 0 0 0 constante\n", "x.txt")
    assert parsed.group("G").action("a").micro[0].expression == "anything"


@pytest.mark.parametrize("text, line, message", [
    ("ActionGroup G\nAction a 1 1 1\n  rotx 0 0 0 0 wobble 1\n", 3, "unknown curve 'wobble'"),
    ("ActionGroup G\nAction a 1 1\n", 2, "missing tout"),
    ("ActionGroup G\nAction a 1 1 1\n  rotx 0 0 0\n", 3, "missing tout"),
    ("ActionGroup G\nAction a 1 1 1\n  rotx 0 0 0 0\n", 3, "has no curve"),
    ("ActionGroup G\nAction a 1 1 1\n  sorriso 0 0 0 0 constante\n", 3, "unknown expression 'sorriso'"),
    ("Action a 1 1 1\n", 1, "Action before any ActionGroup"),
    ("ActionGroup G\nAction a 1 x 1\n", 2, "tdur must be a number, got 'x'"),
    ("ActionGroup G\nAction a 1 -2 1\n", 2, "tdur must not be negative"),
    ("ActionGroup G\nAction a 1 1 1\n  rotx 0 -1 0 0 constante\n", 3, "tin must not be negative"),
    ("ActionGroup G\nAction a 1 1 1\n  rotx 0 0 0 0 sin 1 one\n", 3, "sin parameter 2 must be a number"),
    ("ActionGroup G\nAction a 1 1 1\n  rotx 0 0 0 0 sin 0\n", 3, "period must be at least 0.01 s"),
    ("ActionGroup G\nAction a 1 1 1\n  rotx 0 0 0 0 spline 0 0 1\n", 3, "pairs"),
    ("ActionGroup G\nAction a 1 1 1\n  rotx 0 0 0 0 constante triggered_by\n", 3, "missing trigger curve"),
    ("ActionGroup G\n  rotx 0 0 0 0 constante\n", 2, "outside an Action"),
    ("rotx 0 0 0 0 constante\n", 1, "before any ActionGroup"),
    ("ActionGroup G 1.5\n", 1, "alpha (transparency) must be in [0, 1]"),
    ("ActionGroup G 0 missing\nAction a 1 1 1\n", 1, "default action 'missing' is not an action"),
    ("ActionGroup G\nAction a 1 1 1\nAction a 1 1 1\n", 3, "defined twice"),
    ("ActionGroup G\nActionGroup G\n", 2, "defined twice"),
    ("ActionGroup All\n", 1, "reserved"),
    ("ActionGroup G\nAction a 1 1 1\n  rotx 0 0 0 0 sin 1 1 0 9\n", 3, "at most 3 parameters"),
    ("ActionGroup G\nAction a 1 1 1\n  rotx 0 0 0 0 constante nan\n", 3, "must be finite"),
    # issue 15: a trigger this fast froze the frame loop; numbers this big drove channels to 1e307
    ("ActionGroup G\nAction a 1 1 1\n  rotx 0 0 1 0 constante 1 triggered_by seno 1e-300 1\n", 3,
     "seno period must be at least 0.01 s"),
    ("ActionGroup G\nAction a 1 1 1\n  rotx 0 0 1 0 ruido 0.001\n", 3, "noise period must be at least"),
    ("ActionGroup G\nAction a 1 1 1\n  rotx 0 0 1 0 impulso 1e-9 1 0 0.1\n", 3, "impulse period must be at least"),
    ("ActionGroup G\nAction a 1 1 1\n  rotx 0 0 1 0 constante 1e308\n", 3, "between -1e+06 and 1e+06"),
    ("ActionGroup G\nAction a 1 1e9 1\n", 2, "tdur must be at most 86400 s"),
])
def test_every_mistake_names_file_and_line(text, line, message):
    with pytest.raises(FileError) as caught:
        actions(text, path="bad.actions")
    problems = caught.value.problems
    assert any(p.path == "bad.actions" and p.line == line and message in p.message for p in problems), problems
    assert str(caught.value).startswith("bad.actions:")


def test_all_mistakes_reported_and_nothing_loaded(tmp_path):
    path = tmp_path / "two.actions"
    path.write_text("ActionGroup G\nAction a 1 1 1\n  rotx 0 0 0 0 wobble\nAction b 1 q 1\n", encoding="utf-8")
    with pytest.raises(FileError) as caught:
        load_action_file(path)
    problems = caught.value.problems
    assert [(p.line, p.message.split(" (")[0]) for p in problems] == [
        (3, "unknown curve 'wobble'"), (4, "tdur must be a number, got 'q'")]
    assert str(problems[0]) == f"{path}:3: {problems[0].message}"


def test_unreadable_file_is_a_file_error(tmp_path):
    with pytest.raises(FileError, match="cannot read"):
        load_action_file(tmp_path / "missing.actions")
    bad = tmp_path / "latin1.actions"
    bad.write_bytes("ActionGroup Emoções\n".encode("latin-1"))
    with pytest.raises(FileError, match="not UTF-8"):
        load_action_file(bad)


def test_all_group_name_is_reserved_constant():
    assert ALL_GROUP == "All"
