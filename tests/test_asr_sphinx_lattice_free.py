"""PocketSphinx without its lattice (``SphinxSettings.lattice`` off, issue 18's latency): the
Viterbi path's score against its own bands, each word's confidence from its own frames
against the phone loop's, and the N best still searched when the best path is no sentence."""

from __future__ import annotations

import json
import math
from dataclasses import replace
from pathlib import Path

import pytest

from kille_voice.asr.confidence import word_fit
from kille_voice.asr.engine import LOW_CONFIDENCE
from kille_voice.asr.sphinx_engine import SphinxEngine, SphinxSettings
from kille_voice.audio.wavio import read_wav
from kille_voice.language.grammar import Grammar

FIXTURES = Path(__file__).resolve().parent.parent / "audio_fixtures"
MANIFEST = {r["file"]: r for r in json.loads((FIXTURES / "manifest.json").read_text())}
WITHOUT = replace(SphinxSettings(), lattice=False)


def take(text: str, which: int = 0) -> str:
    return [n for n, r in MANIFEST.items() if r["text"] == text][which]


def test_a_words_fit_is_its_score_against_the_loops_on_its_own_frames():
    loop = [(0, 9, -100.0), (10, 19, -300.0), (20, 29, -50.0)]
    # frames 5..14: half of the first phone (-50) and half of the second (-150)
    assert word_fit(-400.0, 5, 14, loop) == pytest.approx((-400.0 + 200.0) / 10)
    assert word_fit(-300.0, 10, 19, loop) == pytest.approx(0.0)
    assert word_fit(-10.0, 25, 40, loop) is None          # the loop stops at frame 29
    assert word_fit(-10.0, 7, 6, loop) is None            # no frames at all


def test_the_lattice_free_settings_are_validated():
    with pytest.raises(ValueError, match="word_score_scale"):
        SphinxSettings(lattice=False, word_score_scale=0.0)
    with pytest.raises(ValueError, match="viterbi_sure_above"):
        SphinxSettings(viterbi_refuse_below=-5.0, viterbi_sure_above=-10.0)
    with pytest.raises(ValueError, match="viterbi_sure_above"):
        SphinxSettings(viterbi_refuse_below=-5.0, viterbi_sure_above_storing=-6.0)
    assert SphinxSettings().bands() == (SphinxSettings().refuse_below,
                                        SphinxSettings().sure_above,
                                        SphinxSettings().sure_above_storing)
    assert WITHOUT.bands() == (WITHOUT.viterbi_refuse_below, WITHOUT.viterbi_sure_above,
                               WITHOUT.viterbi_sure_above_storing)


@pytest.fixture(scope="module")
def grammar():
    return Grammar.load()


def test_without_the_lattice_each_word_has_the_confidence_of_its_own_frames(grammar):
    name = take("what is this")
    with SphinxEngine(grammar, WITHOUT) as e:
        utterance = e.transcribe(read_wav(FIXTURES / name))
        fits = e.last_scores["word_fit"]
    assert utterance.text == "what is this"
    assert [w for w, *_ in fits] == [w.text for w in utterance.words] == ["what", "is", "this"]
    for word, (_, fit, frames) in zip(utterance.words, fits):
        assert frames > 0
        expected = 1 / (1 + math.exp(-(fit - WITHOUT.word_score_centre)
                                     / WITHOUT.word_score_scale))
        assert word.confidence == pytest.approx(expected, abs=1e-3)   # fit rounded
    assert "posterior" not in e.last_scores       # the Viterbi path has none


def test_without_the_lattice_the_gate_uses_the_viterbi_bands(grammar):
    name = take("what is this")
    pcm = read_wav(FIXTURES / name)
    strict = replace(WITHOUT, viterbi_refuse_below=50.0, viterbi_sure_above=50.0,
                     viterbi_sure_above_storing=50.0)
    with SphinxEngine(grammar, strict) as e:
        refused = e.transcribe(pcm)
        assert refused.text == "" and e.last_rejection == LOW_CONFIDENCE
        assert e.last_candidate == "what is this"
    # the lattice's own bands are not the ones moved
    with SphinxEngine(grammar, replace(strict, lattice=True)) as e:
        assert e.transcribe(pcm).text == "what is this"


def test_without_the_lattice_the_n_best_are_still_there_when_asked_for(grammar):
    # The lattice is built only when the best path is no whole sentence and the N best are
    # searched; PocketSphinx builds it on demand from the decode's history.
    with SphinxEngine(grammar, WITHOUT) as e:
        utterance = e.transcribe(read_wav(FIXTURES / take("what is this")))
        alternative = e._complete_alternative()
    assert utterance.text == "what is this"
    assert alternative is not None and grammar.match(alternative.hypstr) is not None


def test_without_the_lattice_a_beep_is_no_sentence(grammar):
    # The Viterbi path put "bye" on 6 frames of these beeps, through every band; the
    # lattice gave no path. A best path with under 0.15 s of words is nothing heard.
    with SphinxEngine(grammar, WITHOUT) as e:
        assert e.transcribe(read_wav(FIXTURES / "noise-tone-beeps.wav")).text == ""
        assert e.last_candidate == ""


def test_a_name_forced_onto_the_audio_fits_worse_than_the_name_said():
    # "this is a book" decoded with a grammar that has the book and with one that does not:
    # the name forced in its place is given the lower word confidence.
    text = ("#JSGF V1.0;\ngrammar names;\n<object> = <VOID>;\n"
            "public <command> = this is a <object> {slot=object} {intent=learn};\n")
    pcm = read_wav(FIXTURES / take("this is a book"))
    heard = {}
    for objects in (["book", "gnome", "banana"], ["gnome", "banana"]):
        with SphinxEngine(Grammar.from_string(text, objects=objects), WITHOUT) as e:
            utterance = e.transcribe(pcm)
            heard[len(objects)] = (e.last_candidate, utterance.words[-1].confidence)
    assert heard[3][0] == "this is a book" and heard[2][0] != "this is a book"
    assert heard[2][1] < heard[3][1]


def test_the_word_logistic_is_fitted_to_right_and_wrong_names():
    import numpy as np

    from kille_voice.asr.confidence import cross_validate_names, fit_word_logistic

    rng = np.random.default_rng(1)
    fits = rng.uniform(-40.0, 10.0, 4000)
    # names right with probability logistic((fit + 10) / 4)
    right = rng.random(4000) < 1 / (1 + np.exp(-(fits + 10.0) / 4.0))
    centre, scale = fit_word_logistic(fits, right)
    assert centre == pytest.approx(-10.0, abs=1.0) and scale == pytest.approx(4.0, abs=0.6)
    with pytest.raises(ValueError):
        fit_word_logistic([1.0, 2.0], [True, True])
    # held out: a family whose wrong names fit as badly as the others' is asked about
    samples = [{"family": fam, "name_fit": f, "correct": c}
               for fam in ("a", "b") for f, c in ((-30.0, False), (-25.0, False),
                                                   (-12.0, True), (-20.0, False),
                                                   (-5.0, True), (0.0, True))]
    samples.append({"family": "c", "name_fit": -28.0, "correct": False})
    samples.append({"family": "c", "name_fit": -2.0, "correct": True})
    fold = cross_validate_names(samples, confirm_below=0.6)["c"]
    assert (fold["right"], fold["wrong"], fold["right_asked"], fold["wrong_not_asked"]) == \
        (1, 1, 0, 0)


def test_the_bench_counts_what_the_name_check_does_per_family():
    from kille_voice.bench.asr import name_check_by_family

    sure = {"accepted": True, "unsure": False}
    samples = [
        {"family": "a", "name": "book", "correct": True, "name_confidence": 0.9, **sure},
        {"family": "a", "name": "box", "correct": True, "name_confidence": 0.3, **sure},
        {"family": "a", "name": "cup", "correct": False, "name_confidence": 0.95,
         **sure},                                         # stored with no question at all
        {"family": "a", "name": "cap", "correct": False, "name_confidence": 0.1, **sure},
        # not asked about the name, but the sentence is ("Did you say 'this is a cop'?")
        {"family": "a", "name": "cop", "correct": False, "name_confidence": 0.8,
         "accepted": True, "unsure": True},
        # refused: nothing stored
        {"family": "a", "name": "cat", "correct": False, "name_confidence": 0.9,
         "accepted": False, "unsure": False},
        {"family": "a", "kind": "off_grammar", "correct": False},                 # no name
    ]
    report = name_check_by_family(samples)
    assert report["as_run"]["a"] == {"right": 2, "wrong": 4, "right_asked": 1,
                                     "wrong_not_asked": 3, "wrong_stored_unasked": 1}
    assert "held_out_family" not in report            # no word fits: the lattice's engine


def test_the_word_fits_are_the_same_with_the_phone_loop_in_turn(grammar):
    # Push-to-talk runs the loop after the grammar pass on the same decoder: the words'
    # frames must still be read from the grammar decode, the loop's from the loop.
    names = [take("what is this"), take("this is a book"),
             take("forget everything about the gnome")]
    heard = {}
    for parallel in (True, False):
        with SphinxEngine(grammar, replace(WITHOUT, parallel_phone_loop=parallel)) as e:
            heard[parallel] = []
            for n in names:
                u = e.transcribe(read_wav(FIXTURES / n))
                heard[parallel].append((u.text, u.words, e.last_scores))
    assert heard[True] == heard[False]
    fits = [scores.get("word_fit") for _, _, scores in heard[True] if scores]
    assert len(fits) >= 2 and all(fits)
