import itertools
import os

import numpy as np
import pytest

from aria.errors import FileError
from aria.expressions import BASIC_CHANNELS, ChannelSet, CreatedExpression, ExpressionTable
from aria.expressions.created import combine


def test_basic_library_is_the_seed_order():
    assert len(BASIC_CHANNELS) == 17
    assert BASIC_CHANNELS[0] == "ahh" and BASIC_CHANNELS[6] == "blink_left" and BASIC_CHANNELS[16] == "head_z"
    channels = ChannelSet(["tongue", "cheek_left", "tongue"])
    assert channels.names[:17] == BASIC_CHANNELS and channels.extras == ("tongue", "cheek_left")
    assert channels.index("tongue") == 17


def test_weighted_sum_in_any_order_with_extrapolation():
    channels = ChannelSet()
    parts = [(CreatedExpression("a", {"ahh": 1.0, "ohh": 0.6}), 1.5),
             (CreatedExpression("b", {"smile_left": -1, "smile_right": -1}), 2.0),
             (CreatedExpression("c", {"ahh": -0.25, "brow_left": 3.0}), -1.0)]
    results = [combine(p, channels) for p in itertools.permutations(parts)]
    for r in results[1:]:
        np.testing.assert_array_equal(r, results[0])
    v = results[0]
    assert v[channels.index("ahh")] == pytest.approx(1.75)
    assert v[channels.index("smile_left")] == -2.0 and v[channels.index("brow_left")] == -3.0


def test_load_save_round_trip_is_atomic_and_keeps_aliases(tmp_path):
    path = tmp_path / "expressions.toml"
    path.write_text('happy = "feliz"\n\n[feliz]\nsmile_left = 1.0\nsmile_right = 1\n\n[rest]\n', encoding="utf-8")
    table = ExpressionTable.load(path, ChannelSet())
    assert table["happy"].weights == {"smile_left": 1.0, "smile_right": 1.0}
    assert set(table) == {"feliz", "rest", "happy"}
    assert table.resolve("head_y").weights == {"head_y": 1.0}      # channels are expressions too
    assert table.resolve("nothing") is None
    bigger = table.with_expression(CreatedExpression("medo", {"brow_left": 2.5}))
    bigger.save(path)
    assert not [p for p in os.listdir(tmp_path) if p.endswith(".tmp")]
    again = ExpressionTable.load(path, ChannelSet())
    assert again["medo"].weights == {"brow_left": 2.5} and again["happy"].weights == table["feliz"].weights


def test_a_failed_save_leaves_the_old_file(tmp_path, monkeypatch):
    path = tmp_path / "expressions.toml"
    path.write_text("[a]\nahh = 1.0\n", encoding="utf-8")
    table = ExpressionTable.load(path, ChannelSet()).with_expression(CreatedExpression("b", {"ohh": 1}))

    def broken(*args, **kwargs):
        raise OSError("disk full")
    monkeypatch.setattr(os, "replace", broken)
    with pytest.raises(OSError):
        table.save(path)
    assert path.read_text(encoding="utf-8") == "[a]\nahh = 1.0\n"
    assert os.listdir(tmp_path) == ["expressions.toml"]


@pytest.mark.parametrize("text, line, message", [
    ("[a]\nahh = 1.0\nsmile = 2\n", 3, "unknown channel 'smile'"),
    ("[a]\nahh = 'x'\n", 2, "must be a number"),
    ("[a]\nahh = 1.0\n[a]\nohh = 1\n", 3, "TOML syntax"),
    ("x = 'missing'\n[a]\nahh = 1\n", 1, "unknown expression 'missing'"),
    ("a = 3\n", 1, "must be a table"),
])
def test_bad_expression_files(tmp_path, text, line, message):
    path = tmp_path / "e.toml"
    path.write_text(text, encoding="utf-8")
    with pytest.raises(FileError) as caught:
        ExpressionTable.load(path, ChannelSet())
    assert any(p.line == line and message in p.message and p.path == str(path) for p in caught.value.problems), \
        caught.value.problems
