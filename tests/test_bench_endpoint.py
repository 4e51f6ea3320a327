"""``kille-voice bench endpoint``: an early end is counted, and so is a sentence it changes."""

from __future__ import annotations

import json

import numpy as np

from kille_voice.audio.capture import endpoint
from kille_voice.audio.wavio import read_wav, write_wav
from kille_voice.bench.endpoint import run_endpoint_bench
from kille_voice.cli import main

FIXTURES = __file__.rsplit("/tests/", 1)[0] + "/audio_fixtures"


def _folder(tmp_path, clips: dict[str, np.ndarray]):
    for name, pcm in clips.items():
        write_wav(tmp_path / name, pcm)
    rows = [{"file": name, "kind": "in_grammar"} for name in clips]
    (tmp_path / "manifest.json").write_text(json.dumps(rows))
    return tmp_path


def test_a_question_then_a_pause_then_more_speech_is_counted_as_changed(tmp_path):
    question = read_wav(f"{FIXTURES}/in-00b-what_is_this.wav")
    learn = read_wav(f"{FIXTURES}/in-02a-this_is_a_book.wav")
    (asked,) = endpoint(question.astype(np.float32) / 32768, 16000)
    (said,) = endpoint(learn.astype(np.float32) / 32768, 16000)
    # The voices 450 ms apart: past the settling silence (300 ms), inside the closing one
    # (600 ms), so the endpointer alone hears one utterance.
    question = question[:int(asked.end_s * 16000)]
    learn = learn[int(said.start_s * 16000) + 4800:]      # from its pre-roll's end
    quiet = (np.random.default_rng(0).standard_normal(7200) * 15).astype(np.int16)
    folder = _folder(tmp_path, {"alone.wav": question,
                                "paused.wav": np.concatenate([question, quiet, learn])})
    report = run_endpoint_bench(folder)
    (row,) = [r for r in report["sets"] if r["set"] == "fixtures"]
    assert row["clips"] == 2 and row["ended_early"] == 2
    (change,) = row["changes"]
    assert change["file"] == "paused.wav" and len(change["early"]) == 2
    assert change["early"][0] == "what is this" and len(change["heard"]) == 1


def test_a_folder_without_a_manifest_is_one_sentence(tmp_path, capsys):
    assert main(["bench", "endpoint", "--fixtures", str(tmp_path)]) != 0
    err = capsys.readouterr().err.strip().splitlines()
    assert err == [f"kille-voice: {tmp_path} has no manifest.json."]


def test_a_tutor_pausing_after_words_that_are_a_sentence_that_goes_on_is_heard_whole():
    """audio_fixtures/paused, written without the code: "yes ... it is", "no ... i said a
    box", "the one on the right ... is a shoe": the words before the pause are a sentence,
    a longer one starts with them, so the endpointer waits, and early ends change nothing."""
    from dataclasses import replace

    from kille_voice.asr.factory import open_engine
    from kille_voice.audio.capture import EndpointerSettings
    from kille_voice.bench.endpoint import heard
    from kille_voice.language.grammar import Grammar

    rows = json.loads(open(f"{FIXTURES}/paused/manifest.json").read())
    clips = [r for r in rows if r["prefix_is_sentence"] and r["noise"] == "none"
             and r["pause_ms"] >= 350]
    assert len(clips) >= 6
    on = EndpointerSettings()
    off = replace(on, end_on_final_sentence=False)
    with open_engine("sphinx", grammar=Grammar.load()) as engine:
        for row in clips:
            path = f"{FIXTURES}/paused/{row['file']}"
            assert heard(engine, path, on)[0] == heard(engine, path, off)[0], row["file"]


def test_a_manifest_that_is_not_json_is_one_sentence(tmp_path, capsys):
    (tmp_path / "manifest.json").write_text("[{not json")
    assert main(["bench", "endpoint", "--fixtures", str(tmp_path)]) != 0
    err = capsys.readouterr().err.strip().splitlines()
    assert err == [f"kille-voice: {tmp_path / 'manifest.json'} is not valid JSON."]
