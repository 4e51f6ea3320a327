"""Fuzzing the intent parser: arbitrary unicode, very long input and odd vocabularies give
an Intent or None, never an exception."""

from __future__ import annotations

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from kille_voice.language.grammar import Grammar
from kille_voice.messages import INTENTS, Intent
from kille_voice.nlu.parse import IntentParser
from kille_voice.language.phonetics import phonetic_distance, sounds_like
from kille_voice.language.pronunciation import pronunciation

FUZZ = settings(max_examples=200, deadline=None,
                suppress_health_check=[HealthCheck.too_slow])
GRAMMAR = Grammar.load()
PARSERS = {"spacy": IntentParser(GRAMMAR, nlp="auto"), "rules": IntentParser(GRAMMAR, nlp="rules")}

# Words of the grammar mixed with noise, so the fuzzer reaches deep into the patterns.
WORDS = sorted(GRAMMAR.vocabulary()) + ["called", "my", "which", "bought", "on", "top", "not",
                                        "when", "said", "meant", "'s", ",", "?", "\u00e9",
                                        "\u2019", "\U0001f600", "\x00", "\u200b", "-"]
sentences = st.lists(st.sampled_from(WORDS), max_size=20).map(" ".join)


def check(result: Intent | None) -> None:
    assert result is None or (isinstance(result, Intent) and result.name in INTENTS)
    if result is not None:
        assert all(isinstance(v, str) and v for v in result.slots.values())


@pytest.mark.parametrize("backend", sorted(PARSERS))
@FUZZ
@given(text=st.one_of(st.text(), sentences),
       objects=st.lists(st.text(max_size=20), max_size=4),
       relations=st.lists(st.text(max_size=20), max_size=2))
def test_parser_answers_or_returns_none_on_any_text(backend, text, objects, relations):
    check(PARSERS[backend].parse(text, known_objects=objects, known_relations=relations))


@pytest.mark.parametrize("backend", sorted(PARSERS))
@settings(max_examples=20, deadline=None)
@given(chunk=st.text(min_size=1, max_size=50))
def test_parser_on_100k_characters(backend, chunk):
    text = (chunk * (100_000 // len(chunk) + 1))[:100_000]
    assert len(text) == 100_000
    check(PARSERS[backend].parse(text))


@pytest.mark.parametrize("backend", sorted(PARSERS))
def test_a_long_command_is_not_a_command(backend):
    assert PARSERS[backend].parse("this is a book " * 7000) is None
    assert PARSERS[backend].parse("the cup " * 12000 + "is near the book") is None


@settings(max_examples=60, deadline=None)
@given(a=st.text(max_size=30), b=st.text(max_size=30),
       others=st.lists(st.text(max_size=15), max_size=4))
def test_phonetics_never_raise(a, b, others):
    distance = phonetic_distance(a, b)
    assert 0.0 <= distance <= 1.0
    assert isinstance(pronunciation(a), tuple)
    found = sounds_like(a, others)
    assert found is None or found in others
