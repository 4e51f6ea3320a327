"""``bench endpoint`` counts how a take cut by the endpointer is heard against its file
(issue 18: the gate was fitted on files, whose silence differs from a take's)."""

from __future__ import annotations

import pytest

from kille_voice.bench.endpoint import _FILE_AGAINST_TAKE, count_file_against_take
from kille_voice.language.grammar import Grammar

BOOK = {"file": "in-02a.wav", "kind": "in_grammar", "text": "this is a book",
        "intent": "learn", "slots": {"object": "book"}, "snr_db": None, "noise": "none"}
NOISY_BOOK = {**BOOK, "snr_db": 12, "noise": "white"}
OFF = {"file": "off-01.wav", "kind": "off_grammar", "text": "i like pizza", "intent": None,
       "slots": {}, "snr_db": None, "noise": "none"}


@pytest.fixture(scope="module")
def grammar():
    return Grammar.load()


def _tally(grammar, *clips):
    tally = dict.fromkeys(_FILE_AGAINST_TAKE, 0)
    for row, from_file, from_take in clips:
        count_file_against_take(tally, grammar, row, from_file, from_take)
    return tally


def test_a_take_heard_as_its_file_agrees_and_is_right_both_ways(grammar):
    tally = _tally(grammar, (BOOK, "this is a book", ["this is a book"]))
    assert tally["agrees_with_file"] == tally["clean_agrees_with_file"] == 1
    assert tally["clean_clips"] == 1
    assert tally["right_from_file"] == tally["right_from_take"] == 1


def test_a_take_refused_or_cut_in_two_is_right_only_from_its_file(grammar):
    tally = _tally(grammar, (BOOK, "this is a book", [""]),
                   (NOISY_BOOK, "this is a book", ["this is a", "book"]))
    assert tally["agrees_with_file"] == 0
    assert tally["clean_clips"] == 1 and tally["clean_agrees_with_file"] == 0
    assert tally["right_from_file"] == 2 and tally["right_from_take"] == 0


def test_a_take_heard_as_another_sentence_is_not_right(grammar):
    tally = _tally(grammar, (BOOK, "", ["this is a cup"]))
    assert tally["agrees_with_file"] == 0
    assert tally["right_from_file"] == tally["right_from_take"] == 0


def test_off_grammar_clips_count_as_accepted_when_any_sentence_comes_out(grammar):
    tally = _tally(grammar, (OFF, "", ["", "what is this"]), (OFF, "what is this", [""]))
    assert tally["off_grammar_from_file"] == 1 and tally["off_grammar_from_take"] == 1
    assert tally["right_from_file"] == tally["right_from_take"] == 0
    assert tally["agrees_with_file"] == 0 and tally["clean_clips"] == 0
