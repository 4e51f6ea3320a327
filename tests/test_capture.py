"""Microphone capture, voice-activity endpointing and push-to-talk, on real audio.

There is no microphone on the build machines: the "no input device" path runs for real
through sounddevice/PortAudio, and the endpointer is tested on speech that espeak-ng
synthesises, embedded in noise at known places.
"""

from __future__ import annotations

import dataclasses
import shutil
import subprocess

import numpy as np
import pytest

from kille_voice.audio import capture
from kille_voice.audio.capture import (EndpointerSettings, Microphone, PushToTalk,
                                       PushToTalkRecorder, PushToTalkSettings, WavPlayback,
                                       VoiceActivityEndpointer, endpoint, utterances)
from kille_voice.audio.wavio import read_wav_native, resample
from kille_voice.errors import AudioError

RNG = np.random.default_rng(7)


def _has_input_device() -> bool:
    try:
        capture.find_input_device()
    except AudioError:
        return False
    return True


@pytest.fixture(scope="module")
def speech(tmp_path_factory):
    """Two real spoken sentences (espeak-ng), trimmed to their voiced part, and their rate."""
    if shutil.which("espeak-ng") is None:
        pytest.fail("espeak-ng is a system dependency of kille-voice (see .ci/run)")
    out = []
    for i, text in enumerate(["this is a book", "what do you know"]):
        path = tmp_path_factory.mktemp("speech") / f"s{i}.wav"
        subprocess.run(["espeak-ng", "-w", str(path), text], check=True)
        samples, rate = read_wav_native(path)
        x = samples[:, 0]
        loud = np.flatnonzero(np.abs(x) > 0.02)
        out.append(x[loud[0]:loud[-1] + 1])
    return out, rate


def _noise(seconds: float, rate: int, dbfs: float) -> np.ndarray:
    return (RNG.standard_normal(int(seconds * rate)) * 10 ** (dbfs / 20)).astype(np.float32)


def _embed(parts, rate, noise_dbfs=-60.0):
    """Noise, speech, noise, speech, noise; returns the stream and the true speech spans."""
    stream, spans, t = [], [], 0.0
    for gap, utterance in zip((1.0, 1.3), parts):
        stream.append(_noise(gap, rate, noise_dbfs))
        t += gap
        stream.append(utterance + _noise(len(utterance) / rate, rate, noise_dbfs))
        spans.append((t, t + len(utterance) / rate))
        t += len(utterance) / rate
    stream.append(_noise(1.2, rate, noise_dbfs))
    return np.concatenate(stream).astype(np.float32), spans


@pytest.mark.skipif(_has_input_device(), reason="this machine has a microphone")
def test_no_input_device_is_one_clear_sentence_from_portaudio():
    with pytest.raises(AudioError) as info:
        with Microphone():
            pass
    message = str(info.value)
    assert message.startswith("No microphone found")
    assert message.endswith("type your sentences instead.")
    assert "\n" not in message


def test_microphone_settings_are_validated_before_any_device_is_touched():
    with pytest.raises(ValueError):
        Microphone(block_ms=1)


def test_endpointer_finds_both_sentences_where_they_are(speech):
    parts, rate = speech
    stream, spans = _embed(parts, rate)
    found = endpoint(stream, rate)
    assert len(found) == 2
    for segment, (start, end) in zip(found, spans):
        assert abs(segment.start_s - start) < 0.35, (segment.start_s, start)
        assert abs(segment.end_s - end) < 0.35, (segment.end_s, end)
        pcm = segment.pcm16k()
        assert pcm.dtype == np.int16
        assert abs(len(pcm) / 16000 - len(segment.samples) / rate) < 0.01


def test_endpointer_in_louder_steady_noise_still_finds_speech(speech):
    parts, rate = speech
    stream, spans = _embed([p * 1.0 for p in parts], rate, noise_dbfs=-45.0)
    found = endpoint(stream, rate)
    assert len(found) == 2
    assert abs(found[0].start_s - spans[0][0]) < 0.4


def test_noise_hum_and_clicks_are_not_utterances():
    rate = 16000
    t = np.arange(3 * rate) / rate
    hum = (0.05 * np.sin(2 * np.pi * 50 * t)).astype(np.float32)     # a mains hum starting
    quiet = _noise(1.0, rate, -65.0)
    click = np.zeros(rate, np.float32)
    click[8000:8400] = 0.8                                            # 25 ms click
    stream = np.concatenate([quiet, hum, click + _noise(1.0, rate, -65), _noise(2.0, rate, -30)])
    # The hum and the later noise step are steady: the floor adapts; the click is too short.
    assert endpoint(stream, rate) == []


def test_device_rate_audio_played_as_a_microphone_is_resampled_to_16k(speech):
    parts, rate = speech
    native = resample(parts[0].astype(np.float64), rate, 44100).astype(np.float32)
    source = WavPlayback(np.concatenate([_noise(0.5, 44100, -60), native]), rate=44100,
                         block_ms=20, trailing_silence_s=1.0)
    found = list(utterances(source))
    assert len(found) == 1
    pcm = found[0].pcm16k()
    assert pcm.dtype == np.int16
    spoken = len(native) / 44100
    assert spoken - 0.1 < len(pcm) / 16000 < spoken + 0.7


def test_endpointer_cuts_a_monologue_at_the_maximum_length(speech):
    parts, rate = speech
    settings = EndpointerSettings(max_utterance_s=0.5)
    found = endpoint(np.concatenate([_noise(0.5, rate, -60), parts[0], parts[1]]), rate, settings)
    assert len(found) >= 2
    assert all(len(s.samples) / rate <= 0.5 + 0.2 for s in found)


def test_endpointer_settings_are_validated():
    with pytest.raises(ValueError):
        EndpointerSettings(frame_ms=5)
    with pytest.raises(ValueError):
        EndpointerSettings(margin_db=0)
    with pytest.raises(ValueError):
        PushToTalkSettings(repeat_window_s=0)


def test_push_to_talk_tap_toggles_and_the_next_tap_stops():
    ptt = PushToTalk()
    ptt.press(0.0)
    ptt.tick(0.5)
    assert ptt.talking
    ptt.tick(2.0)
    assert ptt.state == PushToTalk.TOGGLED and ptt.talking
    ptt.press(3.0)
    assert not ptt.talking
    assert ptt.take_ended() == 1 and ptt.take_ended() == 0


def test_push_to_talk_hold_talks_while_the_key_repeats():
    ptt = PushToTalk()
    ptt.press(0.0)
    for t in np.arange(0.5, 2.0, 0.05):       # auto-repeat after 500 ms, every 50 ms
        ptt.press(float(t))
        ptt.tick(float(t))
    assert ptt.state == PushToTalk.HELD
    last = 1.95
    ptt.tick(last + 0.15)
    assert ptt.talking                        # a few repeats may just be late
    assert ptt.release_after_s() == pytest.approx(0.25)   # five 50 ms repeats
    ptt.tick(last + 0.3)
    assert not ptt.talking and ptt.take_ended() == 1


def test_push_to_talk_hold_before_the_rate_is_known_waits_the_whole_window():
    ptt = PushToTalk()
    ptt.press(0.0)
    ptt.press(0.5)                            # the first repeat: only the delay is known
    ptt.tick(1.0)
    assert ptt.talking and ptt.release_after_s() == PushToTalkSettings().repeat_window_s
    ptt.tick(1.3)
    assert not ptt.talking


def test_push_to_talk_ignores_the_repeats_of_the_press_that_stopped_it():
    ptt = PushToTalk()
    ptt.press(0.0)
    ptt.tick(1.0)
    ptt.press(2.0)                            # stop ...
    for t in (2.5, 2.55, 2.6):                # ... with a key held a little too long
        ptt.press(t)
    assert not ptt.talking
    ptt.press(4.0)                            # a fresh press starts again
    assert ptt.talking


def test_push_to_talk_recorder_delivers_what_was_said_while_talking(speech):
    parts, rate = speech
    audio = np.concatenate([_noise(1.0, rate, -60), parts[0], _noise(1.0, rate, -60)])
    recorder = PushToTalkRecorder(rate)
    block = rate // 50
    segments = []
    for i in range(0, len(audio), block):
        t = i / rate
        if abs(t - 0.9) < 1e-9 or (0.9 <= t < 0.9 + 1 / 50):
            recorder.ptt.press(t)             # tap just before speaking
        if 1.0 + len(parts[0]) / rate + 0.1 <= t < 1.0 + len(parts[0]) / rate + 0.1 + 1 / 50:
            recorder.ptt.press(t)             # tap again after
        segments += recorder.feed(audio[i:i + block], t)
    assert len(segments) == 1
    seconds = len(segments[0].samples) / rate
    tail = PushToTalkSettings().release_tail_ms / 1000
    assert abs(seconds - (len(parts[0]) / rate + 0.2 + tail)) < 0.1
    assert abs(segments[0].start_s - 0.9) < 0.05


def test_push_to_talk_keeps_what_is_still_in_the_device_after_the_release(speech):
    """The last word is on its way through the device buffers when the key goes up."""
    parts, rate = speech
    audio = np.concatenate([_noise(1.0, rate, -60), parts[0], _noise(1.0, rate, -60)])
    spoken_end = 1.0 + len(parts[0]) / rate
    block = rate // 50
    for tail_ms in (0, 150):
        recorder = PushToTalkRecorder(rate, PushToTalk(PushToTalkSettings(release_tail_ms=tail_ms)))
        recorder.ptt.press(0.1)               # a tap (no repeat follows): talking
        segments = []
        for i in range(0, len(audio), block):
            t = i / rate
            if spoken_end - 0.1 <= t < spoken_end - 0.1 + 1 / 50:
                recorder.ptt.press(t)         # the key goes up 100 ms before the voice ends
            segments += recorder.feed(audio[i:i + block], t)
        assert len(segments) == 1
        end = segments[0].start_s + len(segments[0].samples) / rate
        if tail_ms:
            assert end >= spoken_end          # the whole sentence
            assert abs(end - (spoken_end - 0.1 + tail_ms / 1000)) < 0.05
        else:
            assert end < spoken_end - 0.05
    with pytest.raises(ValueError):
        PushToTalkSettings(release_tail_ms=-1)


FIXTURES = capture.__file__.rsplit("/kille_voice/", 1)[0] + "/audio_fixtures"


def _manifest():
    import json
    from pathlib import Path

    return json.loads((Path(FIXTURES) / "manifest.json").read_text())


def test_every_spoken_fixture_is_one_utterance_and_steady_noise_is_none():
    # audio_fixtures/: several voices, rates, formats (8-bit, 22 kHz, stereo...) and noise
    # down to 12 dB SNR, played block by block at each file's own rate like a microphone.
    counts = {}
    for row in _manifest():
        found = list(utterances(WavPlayback(f"{FIXTURES}/{row['file']}", block_ms=20)))
        counts[row["file"]] = len(found)
        if row["kind"] in ("in_grammar", "off_grammar"):
            assert len(found) == 1, (row["file"], row["snr_db"], len(found))
    for steady in ("noise-noise-white.wav", "noise-noise-pink.wav", "noise-hum-50hz.wav",
                   "noise-silence.wav"):
        assert counts[steady] == 0, steady


@pytest.mark.xfail(strict=True, reason=(
    "known defect, not coverage: the normalised gate scores per frame over the whole input, "
    "silence included, so an endpointed take (less silence) scores 2-3 lower than its file "
    "and 'this is an apple' is refused from the microphone but accepted from the file. "
    "Keeping 300 ms of closing silence instead of 150 made 26 instead of 21 of the 30 clean "
    "fixtures come out as their file does; the first three still hold one that does not. "
    "Cutting every input as the endpointer does made both alike but refused more clean takes "
    "(bench asr: 174 instead of 194 of 279 known-name sentences right); so did a score per "
    "frame of speech, which kept 91-136 of 279 (asr/confidence.py), and after the unpadded "
    "retry's change 75 instead of 96 of 152 held-out espeak-ng sentences. Per frame of the "
    "grammar path's speech plus 60 frames (bench asr and bench endpoint: 207 of 279 files and "
    "212 takes right instead of 203 and 188) a third held-out espeak-ng off-grammar sentence "
    "got through, and in-03a's take still differs: it decodes as 'it is an apple'. "
    "strict: this test fails CI the day it passes, so the marker cannot outlive the bug."))
def test_an_endpointed_fixture_is_heard_as_the_whole_file_is():
    from kille_voice.asr.factory import open_engine
    from kille_voice.language.grammar import Grammar
    from kille_voice.audio.wavio import read_wav

    rows = [r for r in _manifest() if r["kind"] == "in_grammar" and r["snr_db"] is None][:3]
    heard = []
    with open_engine("sphinx", grammar=Grammar.load()) as engine:
        for row in rows:
            path = f"{FIXTURES}/{row['file']}"
            (segment,) = utterances(WavPlayback(path, block_ms=20))
            whole = engine.transcribe(read_wav(path)).text
            assert engine.transcribe(segment.pcm16k()).text == whole, row["file"]
            heard.append(whole)
    assert any(heard), "the recogniser heard none of the clean fixtures"


def test_the_settled_audio_is_what_the_endpointer_returns_for_every_spoken_fixture():
    # live.prehear decodes the settled audio while the endpointer waits out its closing
    # silence, and uses that decode only for the same samples: the audio settled last is
    # always the utterance (block sizes the microphone and WavPlayback use).
    compared = 0
    for row in _manifest():
        if row["kind"] not in ("in_grammar", "off_grammar"):
            continue
        for block_ms in (20, 30):
            settled = []
            (segment,) = utterances(WavPlayback(f"{FIXTURES}/{row['file']}", block_ms=block_ms),
                                    on_settled=settled.append)
            assert settled, row["file"]          # more than one: a pause went on
            assert settled[-1].rate == segment.rate and np.array_equal(settled[-1].samples,
                                                                       segment.samples)
            compared += 1
    assert compared > 50


def test_speech_that_resumes_after_a_pause_unsettles_the_utterance(speech):
    (book, know), rate = speech
    s = EndpointerSettings()
    pause = np.zeros(int(rate * (s.settle_silence_ms + s.end_silence_ms) / 2000), np.float32)
    stream = np.concatenate([_noise(1.0, rate, -60), book, pause, know, _noise(1.5, rate, -60)])
    settled = []
    (segment,) = utterances(WavPlayback(stream, rate=rate), on_settled=settled.append)
    # The pause settled the first words, then speech went on: that audio is not the
    # utterance; the audio settled last is.
    assert len(settled) == 2
    assert len(settled[0].samples) < len(segment.samples)
    assert np.array_equal(settled[-1].samples, segment.samples)
    vad = VoiceActivityEndpointer(rate, s)
    vad.feed(stream[:int(rate * 1.0) + len(book) + len(pause)])
    assert vad.take_settled() is not None and vad.take_settled() is None   # taken once


def test_an_utterance_asked_to_end_early_ends_with_its_settled_audio(speech):
    (book, know), rate = speech
    s = EndpointerSettings()
    # A pause longer than the settling silence and shorter than the closing one.
    pause = np.zeros(int(rate * (s.settle_silence_ms + s.end_silence_ms) / 2000), np.float32)
    stream = np.concatenate([_noise(1.0, rate, -60), book, pause, know, _noise(1.5, rate, -60)])
    (whole,) = utterances(WavPlayback(stream, rate=rate), s)
    settled = []
    early = list(utterances(WavPlayback(stream, rate=rate), s, on_settled=settled.append,
                            ends_early=lambda segment: True))
    # Ended at the pause: the first words alone, exactly the audio settled there; the
    # words after the pause are the next utterance.
    assert len(early) == 2
    assert np.array_equal(early[0].samples, settled[0].samples) and early[0].ended_early
    assert len(early[0].samples) < len(whole.samples) / 2 + rate and not whole.ended_early
    assert np.array_equal(early[1].samples, settled[1].samples) and early[1].ended_early
    assert early[1].end_s == pytest.approx(whole.end_s, abs=0.05)
    # Switched off in the settings, the same answer changes nothing.
    off = list(utterances(WavPlayback(stream, rate=rate),
                          dataclasses.replace(s, end_on_final_sentence=False),
                          ends_early=lambda segment: True))
    assert len(off) == 1 and np.array_equal(off[0].samples, whole.samples)


def test_an_utterance_whose_speech_went_on_is_not_ended_with_old_audio(speech):
    (book, know), rate = speech
    s = EndpointerSettings()
    pause = np.zeros(int(rate * (s.settle_silence_ms + s.end_silence_ms) / 2000), np.float32)
    vad = VoiceActivityEndpointer(rate, s)
    vad.feed(np.concatenate([_noise(1.0, rate, -60), book, pause]))
    settled = vad.take_settled()
    assert settled is not None
    vad.feed(know[:rate // 2])                 # the tutor goes on
    assert vad.end_settled(settled) is None and vad.in_speech


def _tap_at(recorder, audio, rate, taps):
    """Feed ``audio`` in 20 ms blocks, tapping the key at the times in ``taps``: the
    segments released, the settled audio offered on the way, and when each was released."""
    block = rate // 50
    segments, settled, times = [], [], []
    pending = sorted(taps)
    for i in range(0, len(audio), block):
        t = i / rate
        while pending and pending[0] <= t:
            recorder.ptt.press(pending.pop(0))
        released = recorder.feed(audio[i:i + block], t)
        segments += released
        times += [t] * len(released)
        offered = recorder.take_settled()
        if offered is not None:
            settled.append(offered)
    return segments, settled, times


def test_push_to_talk_audio_settles_while_the_key_is_still_down(speech):
    (book, _), rate = speech
    audio = np.concatenate([_noise(1.0, rate, -60), book, _noise(2.0, rate, -60)])
    spoken_end = 1.0 + len(book) / rate
    kept = PushToTalkSettings().kept_silence_ms / 1000
    recorder = PushToTalkRecorder(rate)
    segments, settled, released_at = _tap_at(recorder, audio, rate, [0.5, spoken_end + 1.2])
    # Offered once, kept_silence_ms after the voice, and the release (1.2 s after the
    # voice) yields that same audio at once: the silence held down longer is not added,
    # and no release tail is waited for.
    assert len(settled) == 1 and len(segments) == 1 and segments[0] is settled[0]
    assert released_at == [pytest.approx(spoken_end + 1.2, abs=0.03)]
    end = segments[0].start_s + len(segments[0].samples) / rate
    assert end == pytest.approx(spoken_end + kept, abs=0.06)
    assert segments[0].start_s == pytest.approx(0.5, abs=0.03)


def test_push_to_talk_speech_after_the_audio_settled_is_kept(speech):
    (book, know), rate = speech
    audio = np.concatenate([_noise(1.0, rate, -60), book, _noise(0.8, rate, -60), know,
                            _noise(1.5, rate, -60)])
    spoken_end = 1.0 + (len(book) + len(know)) / rate + 0.8
    recorder = PushToTalkRecorder(rate)
    segments, settled, _ = _tap_at(recorder, audio, rate, [0.5, spoken_end + 1.0])
    assert len(settled) == 2 and len(segments) == 1
    assert segments[0] is settled[-1]          # both sentences, settled after the second
    end = segments[0].start_s + len(segments[0].samples) / rate
    assert end > spoken_end
    with pytest.raises(ValueError):
        PushToTalkSettings(kept_silence_ms=-1)
