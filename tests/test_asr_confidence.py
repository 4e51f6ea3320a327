"""The normalised confidence (asr/confidence.py): bands, their calibration and the
cross-validation by voice family, and the real engine's bands on voices from synthesizers
the bands were not fitted on (audio_fixtures/voices/)."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from kille_voice.asr.confidence import (HIGH, LOW, MIDDLE, band, calibrate_bands,
                                        cross_validate, normalised_score, outcome)
from kille_voice.language.grammar import Grammar
from kille_voice.asr.sphinx_engine import SphinxEngine, SphinxSettings
from kille_voice.audio.wavio import read_wav

VOICES = Path(__file__).resolve().parent.parent / "audio_fixtures" / "voices"


def sample(kind, score, correct=False, family="a"):
    return {"kind": kind, "score": score, "correct": correct, "family": family}


def test_bands_split_at_the_two_thresholds():
    assert band(-30.0, -20.0, -10.0) == LOW
    assert band(-20.0, -20.0, -10.0) == MIDDLE
    assert band(-10.0, -20.0, -10.0) == HIGH
    assert normalised_score(-25.0, -11.0) == -14.0


def test_calibration_keeps_the_right_sentences_and_lets_one_in_ten_off_grammar_through():
    right = [sample("in_grammar", s, True) for s in (-5, -6, -8, -12, -15)]
    wrong = [sample("in_grammar", -9, False)]
    off = [sample("off_grammar", s) for s in (-14, -22, -23, -24, -25, -26, -27, -28, -29, -30)]
    noise = [sample("non_speech", -13, family=None)]
    refuse_below, sure_above = calibrate_bands(right + wrong + off + noise)
    # -13 is non-speech and must not pass; -14 is the one off-grammar sentence allowed.
    assert -12 >= refuse_below > -13
    # over sure_above nothing wrong passes: the wrong decode at -9 is under it
    assert -9 < sure_above <= -8
    result = outcome(right + wrong + off + noise, refuse_below, sure_above)
    assert result["correct_accepted"] == 4 and result["off_grammar_accepted"] == 0
    assert result["non_speech_accepted"] == 0 and result["correct_unsure"] == 1


def test_cross_validation_holds_each_family_out_of_its_own_fit():
    samples = ([sample("in_grammar", s, True, "a") for s in (-5, -6, -7)]
               + [sample("off_grammar", s, False, "a") for s in (-20, -21)]
               + [sample("in_grammar", s, True, "b") for s in (-10, -11)]
               + [sample("off_grammar", -30, False, "b")])
    folds = cross_validate(samples)
    assert set(folds) == {"a", "b"}
    assert folds["b"]["fitted_on"] == ["a"]
    # Fitted on "a" alone the cut lies midway between -20 and -7, so "b"'s -10 and -11 pass.
    assert folds["b"]["test"]["correct_accepted"] == 2
    assert folds["b"]["test"]["in_grammar_files"] == 2


def test_settings_refuse_bands_the_wrong_way_round():
    with pytest.raises(ValueError):
        SphinxSettings(refuse_below=-5.0, sure_above=-10.0)
    with pytest.raises(ValueError):
        SphinxSettings(normalised_scale=0.0)


MANIFEST = json.loads((VOICES / "manifest.json").read_text())


def pick(family, kind, n):
    rows = [r for r in MANIFEST if r.get("family") == family and r["kind"] == kind
            and r.get("set") != "new_names" and r.get("format") == "16k_mono_s16"
            and r.get("noise") == "none"]
    return rows[:n]


@pytest.fixture(scope="module")
def engine():
    with SphinxEngine(Grammar.load()) as e:
        yield e


@pytest.mark.parametrize("row", pick("festival", "in_grammar", 2) + pick("flite", "in_grammar", 2),
                         ids=lambda r: r["file"].split("/")[-1])
def test_other_synthesizers_clean_sentences_are_not_refused(engine, row):
    utterance = engine.transcribe(read_wav(VOICES / row["file"]))
    assert engine.last_scores["band"] in (HIGH, MIDDLE), (row["file"], engine.last_scores)
    assert utterance.text and utterance.unsure == (engine.last_scores["band"] == MIDDLE)
    assert 0.5 <= utterance.confidence <= 1.0


def test_other_synthesizers_off_grammar_sentences_are_refused_and_kept_as_candidates(engine):
    rows = pick("festival", "off_grammar", 3) + pick("flite", "off_grammar", 3)
    accepted = []
    for row in rows:
        utterance = engine.transcribe(read_wav(VOICES / row["file"]))
        if utterance.text:
            accepted.append(row["file"])
        elif engine.last_candidate:      # a sentence was forced onto the grammar and refused
            assert engine.last_scores["band"] == LOW
            assert engine.last_scores["normalised"] < engine.settings.refuse_below
    assert len(accepted) <= 1, accepted  # the goal: at most 1 in 10


def test_bench_asr_reports_families_held_out_bands_and_new_names(tmp_path):
    import shutil

    from kille_voice.bench.asr import format_report, run_asr_bench

    fixtures = Path(__file__).resolve().parent.parent / "audio_fixtures"
    fixture_rows = [r for r in json.loads((fixtures / "manifest.json").read_text())
                    if r["file"] in ("in-00a-what_is_this.wav", "off-11-this_soup_is_too_hot.wav",
                                     "noise-cough-1.wav")]
    voice_rows = (pick("flite", "in_grammar", 2) + pick("flite", "off_grammar", 1)
                  + [r for r in MANIFEST if r.get("set") == "new_names"
                     and r.get("family") == "festival"][:2])
    (tmp_path / "voices").mkdir()
    for row in fixture_rows:
        shutil.copy(fixtures / row["file"], tmp_path / row["file"])
    for row in voice_rows:
        (tmp_path / "voices" / row["file"]).parent.mkdir(parents=True, exist_ok=True)
        shutil.copy(VOICES / row["file"], tmp_path / "voices" / row["file"])
    (tmp_path / "manifest.json").write_text(json.dumps(fixture_rows))
    (tmp_path / "voices" / "manifest.json").write_text(json.dumps(voice_rows))

    report = run_asr_bench(("sphinx", "sphinx-plain"), tmp_path)
    sphinx = report["engines"]["sphinx"]
    assert sphinx["in_grammar_files"] == 1          # the existing keys stay the fixtures' own
    assert sphinx["voices"]["in_grammar_files"] == 2
    assert set(sphinx["by_family"]) == {"espeak", "flite", "non-speech"}
    assert sphinx["by_family"]["flite"]["in_grammar_files"] == 2
    assert sphinx["by_family"]["non-speech"]["non_speech_accepted"] == 0
    assert set(sphinx["gate_by_family"]["held_out_family"]) == {"espeak", "flite"}
    versus = sphinx["gate_by_family"]["against_plain"]["flite"]
    assert versus["plain_right"] == report["engines"]["sphinx-plain"]["by_family"]["flite"][
        "intent_slot_right"]
    assert versus["gate_right"] == (versus["gate_right_at_once"]
                                    + versus["gate_right_after_confirmation"])
    new = sphinx["new_names"]
    assert new["files"] == 2
    assert sum(new[k] for k in ("detected_new", "asked_first", "refused",
                                "confident_known")) == 2
    assert "band_samples" not in sphinx
    assert "gate_by_family" not in report["engines"]["sphinx-plain"]
    text = format_report(report)
    assert "per voice family" in text and "new names (2 clips)" in text
    assert "plain decoder" in text and "after one \"Did you say\"" in text


NEW_NAME_CLIPS = ["new_names/164-festival-kal_diphone-none-this_one_is_a_pear.wav",
                  "new_names/175-flite-slt-none-here_is_a_paint_brush.wav",
                  "new_names/000-flite-kal16-none-this_is_a_kettle.wav"]


@pytest.mark.parametrize("clip", NEW_NAME_CLIPS, ids=lambda c: c.split("-")[-1])
def test_a_new_name_never_comes_out_as_a_sure_learn_of_a_known_name(engine, clip):
    # "this one is a pear" decodes as "this one is a bear" between the two sure thresholds:
    # sure for a question, not for writing a name into the store.
    utterance = engine.transcribe(read_wav(VOICES / clip))
    assert not utterance.text or utterance.unsure, (clip, utterance.text, engine.last_scores)


def test_storing_sentences_need_the_stricter_threshold_to_be_sure():
    clip = VOICES / NEW_NAME_CLIPS[0]
    lenient = SphinxSettings(sure_above_storing=SphinxSettings().sure_above)
    with SphinxEngine(Grammar.load(), lenient) as e:
        heard = e.transcribe(read_wav(clip))
        score = e.last_scores["normalised"]
    strict = SphinxSettings()
    assert strict.sure_above <= score < strict.sure_above_storing
    assert heard.text == "this one is a bear" and not heard.unsure


def test_the_new_name_samples_say_whether_the_sentence_itself_was_asked_about(engine):
    # name_check_by_family's wrong_stored_unasked counts only what passed as sure: each
    # sample must say whether the decode was accepted and whether it was unsure, as the
    # clip's outcome does.
    from kille_voice.bench.asr import bench_new_names, name_check_by_family

    rows = [r for r in MANIFEST if r["file"] in NEW_NAME_CLIPS]
    result = bench_new_names(engine, Grammar.load(), rows, VOICES)
    assert len(result["samples"]) == len(NEW_NAME_CLIPS)
    for s in result["samples"]:
        assert s["unsure"] == (s["outcome"] == "asked_first") or s["outcome"] == "detected_new"
        assert s["accepted"] == (s["outcome"] != "refused") or s["outcome"] == "detected_new"
    # a new name is never right: none of them was stored under a known name unasked
    checked = name_check_by_family(result["samples"])["as_run"]
    assert all(t["right"] == 0 and t["wrong_stored_unasked"] == 0 for t in checked.values())
    assert result["wrong_known_stored"] == 0
