"""Decoding in advance (live.prehear): used only for the same samples on the same grammar,
one decode at a time, and a live session's spoken turn is heard the same with it."""

from __future__ import annotations

import io
import json
import threading

import numpy as np
import pytest

from kille_voice.audio.capture import EndpointerSettings, SpeechSegment, WavPlayback
from kille_voice.live.prehear import Prehearing
from kille_voice.live.session import LiveSession, RunSettings
from kille_voice.messages import Utterance
from kille_voice.settings import AgentSettings
from kille_voice.tts.speaker import SilentSpeaker
from kille_voice.tts.wav_sink import render_speech
from kille_voice.web.hub import LiveHub


class CountingEngine:
    """Hears each distinct audio as its own text; fails if two decodes ever overlap."""

    name = "counting"

    def __init__(self):
        self.grammar = object()
        self.decoded: list[int] = []
        self.last_rejection = None
        self._inside = threading.Lock()
        self.release = threading.Event()
        self.release.set()

    def transcribe(self, pcm):
        if not self._inside.acquire(blocking=False):
            raise AssertionError("two decodes at once")
        try:
            self.release.wait()
            self.decoded.append(len(pcm))
            return Utterance(text=f"heard {len(pcm)}", confidence=0.9, engine=self.name)
        finally:
            self._inside.release()


def _segment(n: int) -> SpeechSegment:
    samples = np.sin(np.arange(n) / 7.0).astype(np.float32) * 0.3
    return SpeechSegment(samples=samples, rate=16000, start_s=0.0, end_s=n / 16000)


@pytest.fixture
def hearing():
    engine = CountingEngine()
    events: list = []
    with Prehearing(lambda: engine, events.append) as prehearing:
        yield prehearing, engine, events


def test_a_decode_made_in_advance_is_used_for_the_same_samples(hearing):
    prehearing, engine, events = hearing
    segment = _segment(8000)
    prehearing.start(segment)
    utterance, rejection = prehearing.hear(segment.pcm16k())
    assert utterance.text == "heard 8000" and rejection is None
    assert engine.decoded == [8000] and prehearing.used == 1       # decoded once
    ends = [e for e in events if e.type == "end"]
    assert ends[-1].payload["in_advance"] is True and ends[-1].payload["text"] == "heard 8000"


def test_other_samples_or_a_new_grammar_are_decoded_again(hearing):
    prehearing, engine, _ = hearing
    prehearing.start(_segment(8000))            # the tutor went on after a pause
    utterance, _ = prehearing.hear(_segment(12000).pcm16k())
    assert utterance.text == "heard 12000" and prehearing.used == 0
    segment = _segment(9000)
    prehearing.start(segment)
    prehearing.hear(_segment(1).pcm16k())       # (waits for nothing: other samples)
    for _ in range(1000):                       # the decode in advance has been made
        if 9000 in engine.decoded:
            break
        threading.Event().wait(0.01)
    engine.grammar = object()                  # then a name was taught
    utterance, _ = prehearing.hear(segment.pcm16k())
    assert utterance.text == "heard 9000" and prehearing.used == 0
    assert engine.decoded.count(9000) == 2


def test_the_turn_waits_for_a_decode_in_progress_and_never_decodes_beside_it(hearing):
    prehearing, engine, _ = hearing
    engine.release.clear()                      # the decode in advance is slow
    segment = _segment(8000)
    prehearing.start(segment)
    heard = []
    turn = threading.Thread(target=lambda: heard.append(prehearing.hear(segment.pcm16k())))
    turn.start()
    other = threading.Thread(target=lambda: prehearing.hear(_segment(5).pcm16k()))
    other.start()
    engine.release.set()
    turn.join(timeout=10)
    other.join(timeout=10)
    assert heard and heard[0][0].text == "heard 8000"
    assert sorted(engine.decoded) == [5, 8000]  # CountingEngine raises on any overlap


def test_settling_is_validated():
    with pytest.raises(ValueError, match="settle_silence_ms must be at least kept_silence_ms"):
        EndpointerSettings(kept_silence_ms=300, settle_silence_ms=150)


def test_a_spoken_turn_is_decoded_in_advance_and_heard_as_before(tmp_path, monkeypatch):
    monkeypatch.setenv("KILLE_MODELS", str(tmp_path / "models"))   # no adapted model here
    wav = render_speech("what do you know", tmp_path / "q.wav", words_per_minute=150)
    out = io.StringIO()
    hub = LiveHub()
    session = LiveSession(RunSettings(camera="synthetic", db=tmp_path / "k.sqlite3", web=False,
                                      demo="never", listen="vad"),
                          # At the audio's own pace, as a microphone, with a closing silence
                          # long enough for the decode in advance on a loaded machine.
                          audio_input=WavPlayback(wav, realtime=True, trailing_silence_s=7.0),
                          speaker=SilentSpeaker(), stdin=io.StringIO(""), out=out, hub=hub,
                          stages=AgentSettings(endpointer=EndpointerSettings(
                              end_silence_ms=6000)))
    assert session.run() == 0
    assert "you (microphone): what do you know" in out.getvalue().splitlines()
    events = [json.loads(data) for _, data in hub.events_since(0)]
    asr = [e for e in events if e["stage"] == "asr" and e["type"] == "end"
           and "text" in e["payload"]]
    assert [e["payload"]["text"] for e in asr] == ["what do you know"]
    assert asr[0]["payload"].get("in_advance") is True
    # A sure sentence that cannot go on: the turn did not wait out the closing silence.
    (heard,) = [e for e in events if e["stage"] == "asr" and e["type"] == "utterance"]
    assert heard["payload"]["ended_early"] is True
    # Stamped with the turn it opens, as the agent stamps that turn's other events.
    reply = [e for e in events if e["stage"] == "dialogue" and e["type"] == "reply"]
    assert asr[0]["turn"] == reply[-1]["turn"] == 1


class SentenceEngine:
    """Hears every audio as one fixed sentence of the project's grammar."""

    name = "sentence"

    def __init__(self, text: str, unsure: bool = False):
        from kille_voice.language.grammar import Grammar

        self.grammar = Grammar.load()
        self.text, self.unsure = text, unsure
        self.last_rejection = None

    def transcribe(self, pcm):
        return Utterance(text=self.text, confidence=0.9, engine=self.name, in_grammar=True,
                         unsure=self.unsure)


def _completed(engine, acts_without_asking=lambda intent: False) -> tuple[bool, bool]:
    """(complete for its own settled audio once decoded, complete for other audio)."""
    with Prehearing(lambda: engine, lambda event: None, acts_without_asking) as prehearing:
        segment = _segment(8000)
        prehearing.start(segment)
        prehearing.hear(segment.pcm16k())      # waits for the decode in advance
        return prehearing.complete(segment), prehearing.complete(_segment(8000))


def test_an_utterance_can_end_early_on_a_sure_sentence_that_cannot_go_on():
    assert _completed(SentenceEngine("what is this")) == (True, False)
    assert _completed(SentenceEngine("this is a book")) == (True, False)


def test_an_unsure_sentence_ends_early_only_when_the_dialogue_acts_on_it_without_asking():
    from kille_voice.dialogue.confirm import asks_when_unsure

    def answers_at_once(intent):
        return not asks_when_unsure(intent, False)

    # A question is answered at once; a learn sentence is asked about first.
    assert _completed(SentenceEngine("what is this", unsure=True), answers_at_once)[0]
    assert not _completed(SentenceEngine("this is a book", unsure=True), answers_at_once)[0]


@pytest.mark.parametrize("text, unsure", [
    ("yes", False),                    # goes on: "yes it is"
    ("what is this", True),            # the dialogue will ask "Did you say ...?"
    ("", False),                       # nothing heard
])
def test_an_utterance_waits_out_its_silence_when_its_sentence_may_go_on_or_is_unsure(
        text, unsure):
    assert _completed(SentenceEngine(text, unsure)) == (False, False)
