"""audio_fixtures/: the manifest matches the files and the grammar, and the set covers the
voices, rates, noise levels and sample formats issue 3 asks for."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from kille_voice.language.grammar import Grammar
from kille_voice.audio.wavio import is_silent, read_wav_native

FIXTURES = Path(__file__).resolve().parent.parent / "audio_fixtures"
ROWS = json.loads((FIXTURES / "manifest.json").read_text())


@pytest.fixture(scope="module")
def grammar():
    return Grammar.load()


def test_every_file_is_there_in_its_declared_format():
    names = {r["file"] for r in ROWS}
    assert names == {p.name for p in FIXTURES.glob("*.wav")}
    for row in ROWS:
        samples, rate = read_wav_native(FIXTURES / row["file"])
        assert (rate, samples.shape[1]) == (row["rate"], row["channels"]), row["file"]


def test_expected_intents_are_the_grammars(grammar):
    for row in ROWS:
        intent = grammar.match(row["text"]) if row["text"] else None
        if row["kind"] == "in_grammar":
            assert intent is not None and intent.name == row["intent"]
            assert dict(intent.slots) == row["slots"]
        else:
            assert intent is None and row["intent"] is None, row["file"]


def test_the_set_covers_the_variations():
    speech = [r for r in ROWS if r["kind"] in ("in_grammar", "off_grammar")]
    assert len({r["voice"] for r in speech}) >= 4
    assert len({r["wpm"] for r in speech}) >= 3
    assert {None, 20.0, 12.0} <= {r["snr_db"] for r in speech}
    assert {16000, 22050, 44100, 48000} <= {r["rate"] for r in ROWS}
    assert {8, 16, 24, 32} <= {r["bits"] for r in ROWS}
    assert {1, 2} <= {r["channels"] for r in ROWS}
    kinds = [r["kind"] for r in ROWS]
    assert kinds.count("off_grammar") >= 10 and kinds.count("non_speech") >= 5
    intents = {r["intent"] for r in ROWS if r["kind"] == "in_grammar"}
    assert len(intents) >= 12


def test_the_silent_fixture_is_silent_and_the_others_are_not():
    from kille_voice.audio.wavio import read_wav

    for row in ROWS:
        assert is_silent(read_wav(FIXTURES / row["file"])) == (row["kind"] == "silence")
