"""Recognised text as shown: the article fitted to the next word (issue 18, point 5)."""

from __future__ import annotations

import pytest

from kille_voice.asr.display import as_shown, fit_articles, takes_an
from kille_voice.audio.wavio import read_wav
from kille_voice.messages import Utterance, Word


@pytest.mark.parametrize("raw,shown", [
    ("this is an cup", "this is a cup"),
    ("this is an book", "this is a book"),
    ("this is a apple", "this is an apple"),
    ("this is an apple", "this is an apple"),
    ("i said a box", "i said a box"),
    ("An shoe is behind a car", "A shoe is behind a car"),
    ("it is a hour", "it is an hour"),
    ("call it an unicorn", "call it a unicorn"),
    ("the cap is close to an cup", "the cap is close to a cup"),
    ("a", "a"),
    ("what is this", "what is this"),
    ("", ""),
])
def test_articles_fit_the_next_word(raw, shown):
    assert fit_articles(raw) == shown


def test_every_object_name_of_the_grammar_gets_the_article_it_is_said_with():
    from kille_voice.language.grammar import Grammar

    names = Grammar.load().objects
    vowel_sound = {"apple"}
    for name in names:
        assert takes_an(name) == (name.split()[0] in vowel_sound), name


def test_the_raw_hypothesis_is_kept_and_the_words_are_the_recognisers():
    raw = Utterance("this is an cup", words=(Word("this", 0.9), Word("is", 0.9),
                                             Word("an", 0.5), Word("cup", 0.8)),
                    engine="sphinx", confidence=0.8)
    shown = as_shown(raw)
    assert shown.text == "this is a cup" and shown.raw_text == "this is an cup"
    assert shown.words == raw.words and shown.confidence == raw.confidence
    assert as_shown(Utterance("this is a cup")).raw_text == ""
    assert Utterance.from_dict(shown.to_dict()) == shown


def test_the_engine_shows_the_fitted_text_and_keeps_what_it_decoded():
    """A real PocketSphinx decode with a grammar that only allows "this is an cup": the
    hypothesis is forced to the wrong article, the text shown has the right one."""
    from kille_voice.asr.factory import open_engine
    from kille_voice.language.grammar import Grammar

    grammar = Grammar.from_string(
        "#JSGF V1.0;\ngrammar forced;\npublic <command> = this is an cup {intent=learn};\n")
    with open_engine("sphinx", grammar=grammar) as engine:
        utterance = engine.transcribe(read_wav("audio_fixtures/in-10a-this_is_a_cup.wav"))
    assert utterance.raw_text == "this is an cup", utterance
    assert utterance.text == "this is a cup"
