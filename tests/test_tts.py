"""Spoken replies: the WAV sink writes real speech, printing is the no-device fallback,
and the pyttsx3 speaker queues replies on its own thread."""

from __future__ import annotations

import io
import subprocess
import sys

import pytest

from kille_voice.audio.wavio import read_wav, rms_dbfs, voiced_seconds
from kille_voice.errors import AudioError
from kille_voice.tts import PrintSpeaker, SilentSpeaker, Speaker, open_speaker
from kille_voice.tts.pyttsx3_speaker import Pyttsx3Speaker, check_audio_output
from kille_voice.tts.wav_sink import WavFileSink, render_speech


def test_wav_sink_writes_each_reply_as_real_speech(tmp_path):
    with WavFileSink(tmp_path / "replies") as sink:
        sink.say("Okay, I learned book.")
        sink.say("I think this is a shoebox, but I am not sure.")
    assert [p.name for p in sink.files] == ["0001-okay-i-learned-book.wav",
                                            "0002-i-think-this-is-a.wav"]
    short, long = (read_wav(p) for p in sink.files)
    for pcm in (short, long):
        assert rms_dbfs(pcm) > -35               # audible, not a silent file
        assert voiced_seconds(pcm) > 0.4
    assert len(long) > 1.5 * len(short)          # more words, more speech
    assert sink.spoken == ["Okay, I learned book.", "I think this is a shoebox, but I am not sure."]


def test_wav_sink_continues_numbering_in_an_existing_directory(tmp_path):
    with WavFileSink(tmp_path) as sink:
        sink.say("one")
    with WavFileSink(tmp_path) as sink:
        sink.say("two")
    assert sink.files[0].name.startswith("0002-")


def test_render_refuses_empty_text(tmp_path):
    with pytest.raises(AudioError, match="no text"):
        render_speech("   ", tmp_path / "x.wav")
    assert not list(tmp_path.iterdir())


def test_wav_sink_on_an_unwritable_place(tmp_path):
    blocker = tmp_path / "file"
    blocker.write_text("x")
    with pytest.raises(AudioError, match="cannot be created"):
        WavFileSink(blocker / "sub")


def test_print_speaker():
    out = io.StringIO()
    with PrintSpeaker(out) as speaker:
        speaker.say("Hello.")
    assert out.getvalue() == "kille: Hello.\n" and isinstance(speaker, Speaker)


def test_open_speaker_specs(tmp_path):
    assert isinstance(open_speaker("print"), PrintSpeaker)
    assert isinstance(open_speaker("none"), SilentSpeaker)
    assert isinstance(open_speaker(f"wav:{tmp_path}"), WavFileSink)
    with pytest.raises(AudioError, match="Unknown speaker"):
        open_speaker("loudspeaker")


def test_auto_speaker_without_an_output_device_prints_and_says_why():
    try:
        check_audio_output()
        has_output = True
    except AudioError:
        has_output = False
    notices = []
    speaker = open_speaker("auto", notice=notices.append)
    with speaker:
        if has_output:
            assert isinstance(speaker, Pyttsx3Speaker) and notices == []
        else:
            assert isinstance(speaker, PrintSpeaker)
            assert len(notices) == 1 and "printed instead" in notices[0]
            with pytest.raises(AudioError):
                open_speaker("pyttsx3")      # asked for explicitly: no silent fallback


def test_pyttsx3_speaker_queues_and_speaks_on_its_own_thread():
    # check_output=False: drive real pyttsx3/espeak-ng even without a device (playback
    # itself then fails inside pyttsx3's driver, which only prints).
    with Pyttsx3Speaker(check_output=False) as speaker:
        speaker.say("one")
        speaker.say("two")
        speaker.wait()
        assert speaker.spoken == ["one", "two"] and speaker.errors == []
    with pytest.raises(AudioError, match="stopped"):
        speaker.say("three")


def test_speakers_means_the_loudspeakers_or_an_error_never_printing(monkeypatch):
    import kille_voice.tts.pyttsx3_speaker as pyttsx3_speaker
    from kille_voice.tts import open_speaker

    def no_output():
        raise AudioError("No audio output device was found.")

    monkeypatch.setattr(pyttsx3_speaker, "check_audio_output", no_output)
    with pytest.raises(AudioError, match="No audio output device"):
        open_speaker("speakers")
    heard = []
    assert open_speaker("auto", notice=heard.append).name == "print"
    assert heard == ["No audio output device was found. Replies are printed instead."]


def test_opening_the_package_loads_no_speech_library():
    # tts/__init__ imports every speaker module at the top; pyttsx3 and PortAudio must
    # still wait until a spoken reply is asked for (a machine without them can run).
    code = ("import sys, kille_voice.tts as t; "
            "assert t.open_speaker('print').name == 'print'; "
            "print(sorted(m for m in ('pyttsx3', 'sounddevice') if m in sys.modules))")
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          timeout=60)
    assert done.returncode == 0, done.stderr
    assert done.stdout.strip() == "[]"
