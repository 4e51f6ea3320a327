"""Real PocketSphinx on real audio: grammar sentences recognised, noise and off-grammar speech
rejected, streaming, free vocabulary, and a taught word the dictionary lacks."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from kille_voice.asr.engine import (LOW_CONFIDENCE, NO_SPEECH, NOT_IN_GRAMMAR,
                                    NOTHING_RECOGNISED, SILENCE)
from kille_voice.asr.factory import open_engine
from kille_voice.language.grammar import Grammar
from kille_voice.asr.sphinx_engine import SphinxEngine, SphinxSettings
from kille_voice.audio.wavio import read_wav
from kille_voice.errors import AudioError
from kille_voice.tts.wav_sink import render_speech

FIXTURES = Path(__file__).resolve().parent.parent / "audio_fixtures"
MANIFEST = {r["file"]: r for r in json.loads((FIXTURES / "manifest.json").read_text())}


def take(text: str, which: int = 0) -> str:
    """The file name of a fixture by its sentence (names are truncated, texts are not)."""
    return [n for n, r in MANIFEST.items() if r["text"] == text][which]


# A sample across intents, voices, noise and formats (kept small: the suite must be quick).
RECOGNISED = [take("what is this"), take("this is a book", 1),
              take("when i said shoe i meant shoebox", 1),
              take("the bottle is to the left of the book", 1), take("what do you know", 1),
              take("i did not say that"), take("forget everything about the gnome")]
NON_SPEECH = ["noise-noise-white.wav", "noise-noise-pink.wav", "noise-cough-1.wav",
              "noise-clicks.wav", "noise-hum-50hz.wav", "noise-tone-beeps.wav",
              "noise-music-melody.wav", "noise-music-chord.wav"]


@pytest.fixture(scope="module")
def grammar():
    return Grammar.load()


@pytest.fixture(scope="module")
def engine(grammar):
    with SphinxEngine(grammar) as e:
        yield e


def test_describes_engine_and_grammar(engine):
    text = engine.describe()
    assert "PocketSphinx" in text and "kille.jsgf" in text and "13 objects" in text


@pytest.mark.parametrize("name", RECOGNISED)
def test_grammar_sentences_give_the_right_intent_and_slots(engine, grammar, name):
    row = MANIFEST[name]
    utterance = engine.transcribe(read_wav(FIXTURES / name))
    intent = grammar.match(utterance.text)
    assert intent is not None, (name, utterance.text, engine.last_rejection)
    assert (intent.name, dict(intent.slots)) == (row["intent"], row["slots"])
    assert utterance.in_grammar and utterance.engine == "sphinx"
    assert 0.5 <= utterance.confidence <= 1.0
    assert [w.text for w in utterance.words] == utterance.text.split()


@pytest.mark.parametrize("name", NON_SPEECH)
def test_non_speech_is_rejected(engine, name):
    utterance = engine.transcribe(read_wav(FIXTURES / name))
    assert utterance.text == "" and not utterance.in_grammar
    assert engine.last_rejection in (NO_SPEECH, NOTHING_RECOGNISED, NOT_IN_GRAMMAR,
                                     LOW_CONFIDENCE)


def test_unvoiced_noise_is_stopped_before_decoding(engine):
    engine.transcribe(read_wav(FIXTURES / "noise-noise-white.wav"))
    assert engine.last_rejection == NO_SPEECH


def test_results_do_not_depend_on_what_was_heard_before(grammar):
    pcm = read_wav(FIXTURES / take("the shoe is behind the car"))
    with SphinxEngine(grammar) as e:
        first = e.transcribe(pcm)
        for name in NON_SPEECH[:3] + [take("where are these", 1)]:
            e.transcribe(read_wav(FIXTURES / name))
        again = e.transcribe(pcm)
    assert again.text == first.text == "the shoe is behind the car"


def test_every_decode_equals_a_fresh_decoders_on_the_same_audio(grammar):
    # PocketSphinx's noise estimate used to carry over between utterances, so a clip's
    # scores (and, on a borderline take, its words) changed with what was heard before it:
    # through a microphone the same clip came out differently from play to play.
    names = [take("this is a book", 1), "noise-noise-pink.wav", take("where are these", 1),
             take("what is this"), take("the bottle is to the left of the book")]
    with SphinxEngine(grammar) as e:
        in_a_row = [e.transcribe(read_wav(FIXTURES / n)) for n in names + names[:1]]
    fresh = []
    for n in names:
        with SphinxEngine(grammar) as e:
            fresh.append(e.transcribe(read_wav(FIXTURES / n)))
    fresh.append(fresh[0])
    assert [(u.text, u.confidence) for u in in_a_row] == [(u.text, u.confidence) for u in fresh]



def test_the_phone_loop_beside_the_grammar_pass_scores_as_the_loop_in_turn(grammar):
    # The gate's phone loop runs on a decoder of its own in a thread while the grammar pass
    # runs (a free core hides it): every band and score must be what the loop run after
    # the grammar pass on the same decoder gives, accepted, unsure, refused or unpadded.
    from dataclasses import replace

    names = RECOGNISED[:4] + [take("this is a book"), "noise-music-chord.wav",
                              take("the bottle is to the left of the book")]
    heard = {}
    for parallel in (True, False):
        settings = replace(SphinxSettings(), parallel_phone_loop=parallel)
        with SphinxEngine(grammar, settings) as e:
            heard[parallel] = []
            for n in names:
                u = e.transcribe(read_wav(FIXTURES / n))
                heard[parallel].append((u.text, u.unsure, u.confidence, e.last_rejection,
                                        e.last_candidate, e.last_scores))
    assert heard[True] == heard[False]
    assert any(scores.get("phone_loop_per_frame") for *_, scores in heard[True])
def test_silence_is_nothing_heard(engine):
    utterance = engine.transcribe(read_wav(FIXTURES / "noise-silence.wav"))
    assert utterance.text == "" and engine.last_rejection == SILENCE
    assert engine.transcribe(np.zeros(0, np.int16)).text == ""


def test_off_grammar_speech_is_mostly_rejected(engine):
    off = [n for n, r in MANIFEST.items() if r["kind"] == "off_grammar"]
    accepted = [n for n in off if engine.transcribe(read_wav(FIXTURES / n)).text]
    assert len(accepted) <= 1, accepted     # the goal: at most 1 in 10


def test_without_the_score_gate_off_grammar_speech_gets_through(grammar):
    # The gate is what rejects these: the same decoder without it forces them onto commands.
    off = [n for n, r in MANIFEST.items() if r["kind"] == "off_grammar"]
    with SphinxEngine(grammar, SphinxSettings(score_gate=False)) as plain:
        accepted = [n for n in off if plain.transcribe(read_wav(FIXTURES / n)).text]
    assert len(accepted) >= 3


def grammar_match(engine, text):
    return engine.grammar.match(text) is not None


def test_off_grammar_speech_scores_below_the_gate_and_grammar_speech_above(engine):
    # The confidence is the grammar path against the phone loop on the same audio: a
    # sentence of the grammar fits its path about as well as the loop, a forced one does not.
    heard = engine.transcribe(read_wav(FIXTURES / "off-07-she_sells_sea_shells_by_the_sea_.wav"))
    forced = engine.last_scores["normalised"]
    assert heard.text == "" and engine.last_rejection in (LOW_CONFIDENCE, NOT_IN_GRAMMAR)
    assert grammar_match(engine, engine.last_candidate)      # the sentence it was forced onto
    assert engine.last_scores["band"] == "low"
    engine.transcribe(read_wav(FIXTURES / take("what is this")))
    fitting = engine.last_scores["normalised"]
    assert forced < engine.settings.refuse_below < fitting, (forced, fitting)
    assert fitting == pytest.approx(engine.last_scores["per_frame"]
                                    - engine.last_scores["phone_loop_per_frame"], abs=0.01)


def test_a_refused_sentence_is_kept_as_the_candidate_and_cleared_by_the_next_file(engine):
    engine.transcribe(read_wav(FIXTURES / "off-07-she_sells_sea_shells_by_the_sea_.wav"))
    assert engine.last_candidate and engine.last_scores["band"] == "low"
    engine.transcribe(read_wav(FIXTURES / "noise-noise-white.wav"))      # gated before decoding
    assert engine.last_candidate == "" and engine.last_scores == {}


def test_the_absolute_gate_is_still_there_for_comparison(grammar):
    with SphinxEngine(grammar, SphinxSettings(normalised_gate=False)) as absolute:
        absolute.transcribe(read_wav(FIXTURES / take("what is this")))
        assert "normalised" not in absolute.last_scores
        assert absolute.last_scores["per_frame"] > absolute.confidence_centre


CARDS = FIXTURES / "human" / "cards"
# PocketSphinx's own test grammar with one intent tag, so it does not depend on how
# tagless grammars are read; real human recordings with their transcriptions.
CARDS_TRANSCRIPTS = {"001.wav": "ten of clubs", "002.wav": "four queen of clubs",
                     "003.wav": "seven of clubs"}


def cards_grammar():
    text = (CARDS / "cards.gram").read_text().replace("#JSGF v1.0;", "#JSGF V1.0;")
    text = text.replace("public <cards> = <cards_3> | <cards_2> | <card> | <cards_same_suit> "
                        "| <cards_no_suit>;",
                        "public <cards> = (<cards_3> | <cards_2> | <card> | <cards_same_suit> "
                        "| <cards_no_suit>) {intent=knowledge};")
    return Grammar.from_string(text, path="cards.gram")


def test_padding_adds_no_word_to_a_recording_that_starts_with_speech():
    # "ten of clubs" starts at its first sample; padded, it came out "five ten of clubs".
    with SphinxEngine(cards_grammar()) as e:
        heard = {name: e.transcribe(read_wav(CARDS / name)).text for name in CARDS_TRANSCRIPTS}
    assert heard == CARDS_TRANSCRIPTS


def test_streaming_gives_partials_and_the_same_final_result(engine):
    pcm = read_wav(FIXTURES / take("the bottle is to the left of the book", 1))
    engine.start()
    partials = [engine.feed(pcm[i:i + 1600]) for i in range(0, len(pcm), 1600)]
    final = engine.finish()
    assert final.text == engine.transcribe(pcm).text == "the bottle is to the left of the book"
    assert any(p for p in partials) and partials[-1].split()[:2] == ["the", "bottle"]


def test_streaming_misuse_and_bad_audio(engine):
    with pytest.raises(AudioError, match="before start"):
        engine.feed(np.zeros(160, np.int16))
    with pytest.raises(AudioError, match="int16"):
        engine.transcribe(np.zeros(160, np.float32))


def test_a_taught_word_missing_from_the_dictionary_becomes_speakable(grammar, tmp_path):
    with SphinxEngine(grammar) as e:
        assert e._decoder.lookup_word("blicket") is None
        wav = render_speech("where is the blicket", tmp_path / "b.wav", words_per_minute=150)
        pcm = read_wav(wav)
        assert "blicket" not in e.transcribe(pcm).text
        assert e.set_grammar(grammar.with_vocabulary(objects=["blicket"])) == []
        assert e._decoder.lookup_word("blicket") is not None
        heard = e.transcribe(pcm)
    assert heard.text == "where is the blicket", (heard, e.last_rejection)
    assert e.grammar.match(heard.text).slots == {"object": "blicket"}


def test_free_vocabulary_mode_hears_sentences_outside_the_grammar(tmp_path):
    with open_engine("sphinx", grammar=None) as e:
        assert e.grammar_name == "free" and "free vocabulary" in e.describe()
        wav = render_speech("please open the door", tmp_path / "d.wav", words_per_minute=140)
        utterance = e.transcribe(read_wav(wav))
    assert "door" in utterance.text.split() and not utterance.in_grammar


def test_settings_are_validated():
    with pytest.raises(ValueError):
        SphinxSettings(min_confidence=2.0)
    with pytest.raises(ValueError):
        SphinxSettings(topn=0)
    with pytest.raises(ValueError):
        SphinxSettings(language_weight=0)


def _sample(kind, score, correct=False, fold=0):
    return {"file": "x", "kind": kind, "score": score, "correct": correct, "fold": fold}


def test_gate_calibration_keeps_the_most_correct_sentences_within_the_off_grammar_rate():
    from kille_voice.bench.asr import calibrate_gate, gate_outcome

    samples = ([_sample("in_grammar", s, True) for s in (-20, -22, -25, -30)]
               + [_sample("in_grammar", -21, False)]
               + [_sample("off_grammar", s) for s in (-28, -33, -35, -40, -41, -42, -43, -44,
                                                      -45, -46)])
    threshold = calibrate_gate(samples)          # 1 of 10 may pass: -28 does, -33 must not
    assert -33 < threshold <= -30
    outcome = gate_outcome(samples, threshold)
    assert outcome["correct_kept"] == 4 and outcome["off_grammar_accepted"] == 1
    strict = calibrate_gate(samples[:5] + samples[5:10])   # 5 off-grammar: none may pass
    assert -28 < strict <= -25 and gate_outcome(samples[:10], strict)["off_grammar_accepted"] == 0
