"""``kille-voice bench turn`` runs the real pipeline and reports figures (never asserted)."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

from kille_voice.bench.turn import TurnBenchSettings, object_names, run_turn_bench
from kille_voice.tts.wav_sink import render_speech


def test_object_names_are_distinct_and_enough_for_the_benchmark():
    names = object_names(100)
    assert len(names) == 100 == len(set(names))
    assert names[:3] == ["apple", "banana", "bear"]


def test_settings_are_validated():
    with pytest.raises(ValueError):
        TurnBenchSettings(objects=0)
    with pytest.raises(ValueError):
        TurnBenchSettings(turns=0)


def test_bench_turn_times_spoken_turns_against_learned_objects(tmp_path):
    wav = render_speech("what do you know", tmp_path / "turn.wav", words_per_minute=150)
    report = run_turn_bench(TurnBenchSettings(objects=4, turns=3, warmup=1, engine="sphinx",
                                              wav=str(wav)))
    assert report["objects"] == 4 and report["turns"] == 3
    assert report["heard"] == "what do you know"            # the audio really went through ASR
    assert report["reply"].startswith("I know apple")
    assert 0 < report["median_ms"] <= report["p95_ms"] <= report["max_ms"]
    assert report["vad_end_silence_ms"] > 0


def test_bench_turn_command_prints_json(tmp_path):
    wav = render_speech("what do you know", tmp_path / "turn.wav", words_per_minute=150)
    done = subprocess.run([sys.executable, "-m", "kille_voice", "bench", "turn", "--json",
                           "--objects", "2", "--turns", "2", "--engine", "sphinx",
                           "--wav", str(wav)], capture_output=True, text=True, timeout=180)
    assert done.returncode == 0, done.stderr
    report = json.loads(done.stdout)
    assert {"median_ms", "p95_ms", "objects", "engine", "turns"} <= set(report)
    assert report["engine"] == "sphinx"
