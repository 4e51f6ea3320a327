"""The normalised gate against the plain decoder (issue 13.2): the unpadded retry takes no
N-best alternative (through that double fallback a whistle came out as a sentence and, as no
non-speech may pass, set the refusal threshold of every held-out-family fold), the bands'
outcome counts a middle-band sentence as the dialogue acts on it, and ``bench asr`` lists
what the gate loses and gains against the plain decoder per held-out family."""

from __future__ import annotations

from pathlib import Path

import pytest

from kille_voice.asr.confidence import outcome
from kille_voice.asr.engine import NOT_IN_GRAMMAR, NOTHING_RECOGNISED
from kille_voice.asr.sphinx_engine import SphinxEngine
from kille_voice.audio.wavio import read_wav
from kille_voice.bench.asr import against_plain
from kille_voice.language.grammar import Grammar

VOICES = Path(__file__).resolve().parent.parent / "audio_fixtures" / "voices"
WHISTLE = VOICES / "nonspeech" / "451-whistle.wav"


@pytest.fixture(scope="module")
def engine():
    with SphinxEngine(Grammar.load()) as e:
        yield e


def test_a_whistle_gives_no_sentence_to_judge(engine):
    # Padded, the whistle decodes to nothing; unpadded, its best path is "do you", and its
    # N-best list held "the middle one", which used to be judged (and scored -15.02).
    utterance = engine.transcribe(read_wav(WHISTLE))
    assert utterance.text == ""
    assert engine.last_candidate == "" and engine.last_scores == {}
    assert engine.last_rejection in (NOTHING_RECOGNISED, NOT_IN_GRAMMAR)


def test_the_retry_judges_its_best_path_only(engine):
    calls = []
    judge = engine._judge

    def spy(hyp, audio, seconds, alternatives=True):
        calls.append(alternatives)
        return judge(hyp, audio, seconds, alternatives)

    engine._judge = spy
    try:
        engine.transcribe(read_wav(WHISTLE))
    finally:
        del engine._judge
    assert calls == [True, False]      # the padded decode, then the retry without N-best


def sample(kind, score, correct=False, asks=True, family="a", file="x"):
    return {"kind": kind, "score": score, "correct": correct, "asks": asks,
            "family": family, "file": file}


def test_the_middle_band_is_counted_as_the_dialogue_acts_on_it():
    samples = [sample("in_grammar", -2.0, True),                 # sure: right at once
               sample("in_grammar", -8.0, True),                 # unsure request: asked
               sample("in_grammar", -8.0, True, asks=False),     # unsure question: answered
               sample("in_grammar", -9.0, False),                # unsure wrong: asked, "no"
               sample("in_grammar", -9.0, False, asks=False),    # unsure wrong question
               sample("in_grammar", -1.0, False),                # sure and wrong
               sample("in_grammar", -20.0, True),                # refused
               sample("off_grammar", -8.0),                      # unsure: asked, "no"
               sample("off_grammar", -8.0, asks=False),          # an unsure question
               sample("off_grammar", -12.0)]                     # refused
    result = outcome(samples, refuse_below=-10.0, sure_above=-5.0)
    assert result["off_grammar_accepted"] == 2 and result["off_grammar_acted"] == 1
    assert result["correct_accepted"] == 3 and result["correct_unsure"] == 2
    assert result["correct_at_once"] == 2 and result["correct_after_confirmation"] == 1
    assert result["wrong_accepted"] == 3 and result["wrong_acted"] == 2


def test_against_plain_lists_what_each_decoder_alone_gets_right():
    samples = [sample("in_grammar", -3.0, True, file="both"),
               sample("in_grammar", -14.0, True, file="refused"),       # under refuse_below
               sample("in_grammar", -3.0, False, file="other-sentence"),
               sample("in_grammar", None, False, file="no-sentence"),
               sample("in_grammar", -4.0, True, file="gate-only"),
               sample("in_grammar", -5.0, False, family="b", file="elsewhere")]
    folds = {"a": {"test": outcome([s for s in samples if s["family"] == "a"], -10.0, -6.0)}}
    plain = {"errors": [{"file": "gate-only", "heard": "this is a cup"}],
             "voices": {"errors": [{"file": "elsewhere", "heard": ""}]},
             "by_family": {"a": {"intent_slot_right": 4, "off_grammar_accepted": 0}}}
    versus = against_plain(samples, folds, plain)["a"]
    assert versus["gate_right"] == 2 and versus["plain_right"] == 4
    assert {x["file"]: x["why"] for x in versus["lost_to_plain"]} == {
        "refused": "refused", "other-sentence": "wrong", "no-sentence": "none"}
    assert versus["gained_over_plain"] == ["gate-only"]
    assert versus["plain_wrong_acted"] == 1 and versus["gate_wrong_acted"] == 1
