"""Lyrics → phonemes: Italian by rules, other languages through espeak-ng
(a separate program), a letter-based fallback with one warning."""

from __future__ import annotations

import logging

import pytest

from aria.intelligence.score import phonemes as ph
from aria.intelligence.score.phonemes import (Phonemizer, italian_syllables, italian_word, split_at_vowels)
from aria.intelligence.score.visemes import diphthong_tail, shape_of

needs_espeak = pytest.mark.skipif(ph.espeak_program() is None, reason="espeak-ng is not installed")


@pytest.mark.parametrize("word, ipa", [
    ("gli", "ʎ i"),                 # gl before i
    ("gnocchi", "ɲ o k k i"),       # gn; cch is a double hard c
    ("scena", "ʃ e n a"),           # sc before e
    ("chiaro", "k j a r o"),        # ch hard; i before a vowel is a glide
    ("ghiaccio", "ɡ j a t tʃ o"),   # gh hard; cci: a geminate affricate, the i only softens
    ("cielo", "tʃ e l o"),          # ci + vowel: the i is silent
    ("giorno", "dʒ o r n o"),
    ("amore", "a m o r e"),
    ("città", "tʃ i t t a"),        # double consonant, accent
    ("ch'io", "k j o"),             # the apostrophe goes, the context stays
    ("figlio", "f i ʎ o"),
    ("acqua", "a k k w a"),
    ("lasciare", "l a ʃ a r e"),
    ("schiena", "s k j e n a"),     # sch is hard
    ("perché", "p e r k e"),
    ("uomo", "w o m o"),
    ("zio", "ts j o"),
    ("hanno", "a n n o"),           # h is silent
    ("schiude", "s k j u d e"),     # i before u glides too
    ("più", "p j u"),
    ("qui", "k w i"),               # u after q and g glides even before i
    ("guida", "ɡ w i d a"),
    ("lui", "l u i"),               # elsewhere u before i stays a vowel
])
def test_italian_rules(word, ipa):
    assert " ".join(italian_word(word)) == ipa


def test_italian_keeps_phonemes_with_their_syllables():
    # the rules read across syllables, the phonemes stay where their letters are
    assert italian_syllables(["gnoc", "chi"]) == [("ɲ", "o", "k"), ("k", "i")]
    assert italian_syllables(["cit", "tà"]) == [("tʃ", "i", "t"), ("t", "a")]
    assert italian_syllables(["la", "scia"]) == [("l", "a"), ("ʃ", "a")]
    assert italian_syllables(["L'au", "ro", "ra"]) == [("l", "a", "u"), ("r", "o"), ("r", "a")]
    # an elision: two words on one note
    assert italian_syllables(["de al"]) == [("d", "e", "a", "l")]


def test_split_at_vowels():
    assert split_at_vowels(("s", "ɛ", "ʁ", "m", "ɑ̃"), 2) == [("s", "ɛ"), ("ʁ", "m", "ɑ̃")]
    assert split_at_vowels(("w", "iə", "ɹ", "i"), 2) == [("w", "iə"), ("ɹ", "i")]
    assert split_at_vowels(("t", "u", "t"), 2) is None                  # French mute e: redo by syllable
    assert split_at_vowels(("a", "b", "e", "c", "i"), 2) == [("a",), ("b", "e", "c", "i")]


@needs_espeak
def test_espeak_whole_words_then_split():
    words = Phonemizer("fr").words([["Viens"], ["é", "cou", "ter"], ["ser", "ment"], ["tou", "te"],
                                    ["t'ai", "me", "rai"]])
    assert words[1] == [("e",), ("k", "u"), ("t", "e")]
    assert [shape_of(p) for p in words[2][1]] == ["etc", "MBP", "AI"]       # ʁ m ɑ̃
    # sung French sounds the mute e: each syllable gets a vowel
    for syllables in words[3:]:
        assert all(any(ph.is_vowel(p) for p in s) for s in syllables)
    de = Phonemizer("de").words([["Sehn", "sucht"], ["lei", "de"]])
    assert de[0][0][0] == "z" and "x" in de[0][1]
    assert shape_of(de[1][0][1]) == "AI" and diphthong_tail(de[1][0][1]) == "E"    # aɪ glides to i
    en = Phonemizer("en").words([["wea", "ry"]])
    assert en[0][0][0] == "w" and shape_of(en[0][0][0]) == "WQ"


@needs_espeak
def test_espeak_runs_once_for_all_words(monkeypatch):
    calls = []
    real = ph.subprocess.run

    def counting(*args, **kwargs):
        calls.append(kwargs.get("input", ""))
        return real(*args, **kwargs)
    monkeypatch.setattr(ph.subprocess, "run", counting)
    Phonemizer("en").words([["home"], ["sweet"], ["home"], ["pleas", "ures"], ["roam"]])
    assert len(calls) == 1 and calls[0].count("\n") == 5


def test_without_espeak_letters_and_one_warning(monkeypatch, caplog):
    monkeypatch.setattr(ph, "espeak_program", lambda: None)
    monkeypatch.setattr(ph, "_warned", set())
    with caplog.at_level(logging.WARNING, logger=ph.__name__):
        first = Phonemizer("fr")
        second = Phonemizer("fr")
        words = second.words([["Viens"], ["doux"]])
    assert first.method == second.method == "letters"
    warnings = [r for r in caplog.records if "espeak-ng not found" in r.getMessage()]
    assert len(warnings) == 1 and "'fr'" in warnings[0].getMessage()
    assert words[1] == [("d", "u")]                       # "ou" read as u
    assert words[0][0][0] == "v"
    # Italian needs no program: no warning
    caplog.clear()
    with caplog.at_level(logging.WARNING, logger=ph.__name__):
        assert Phonemizer("it").method == "rules"
    assert not caplog.records


@pytest.mark.parametrize("phoneme, shape", [
    ("a", "AI"), ("ɑ̃", "AI"), ("e", "E"), ("ɛ", "E"), ("i", "E"), ("ə", "E"), ("o", "O"), ("ɔ", "O"),
    ("ø", "O"), ("u", "U"), ("y", "U"), ("ʏ", "U"), ("p", "MBP"), ("b", "MBP"), ("m", "MBP"), ("f", "FV"),
    ("v", "FV"), ("w", "WQ"), ("l", "L"), ("ʎ", "L"), ("θ", "L"), ("t", "etc"), ("tʃ", "etc"), ("ʁ", "etc"),
    ("ɲ", "etc"), ("s", "etc"), ("ˈaɪ", "AI"), ("eː", "E"),
])
def test_shape_table(phoneme, shape):
    assert shape_of(phoneme) == shape
