"""The production listening path on real (virtual) audio devices: issue 18.

Every test here starts a private PulseAudio daemon (``audio_rig.AudioRig``): a null sink
``kille_mic`` whose monitor is the default source (the microphone) and a null sink
``kille_speaker`` that is the default sink (the loudspeaker). ``kille-voice run`` is
started as a subprocess pointed at that daemon only, WAV fixtures are played into the
microphone with ``paplay`` (a person speaking), and what the agent says is recorded from the
speaker's monitor with ``parec``. Nothing here touches a sound server of the user's.

The comparisons are with the file path: ``kille-voice transcribe`` and ``chat --script``'s
``hear`` lines on the same WAVs.
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from audio_rig import MISSING, AudioRig, RigError, missing_tools, rig, sound_spans  # noqa: F401
from kille_voice.audio.capture import PushToTalkSettings
from kille_voice.audio.wavio import read_wav_native
from kille_voice.bench.live import LiveRun, heard_and_replies, kille_command
from kille_voice.live.inputs import DUMP_TAKES_ENV

ROOT = Path(__file__).resolve().parents[1]
FIXTURES = ROOT / "audio_fixtures"
KILLE = kille_command()

if missing_tools():
    pytestmark = pytest.mark.skip(reason=MISSING)

# A short lesson with one camera view (a book): nothing known, a name (the dialogue asks
# "Did you say ...?" before it stores a new one), a typed yes, listed. Clips
# the recogniser accepts well above its refusal and confirmation lines (confidence >= 0.96
# on the file and on the endpointed segment), so a difference between the device and the
# file is a difference, not a coin toss. Known limit (reported in issue 18's notes): an
# endpointed segment scores ~0.015 lower than its whole file (10 held-out voice clips), so a
# clip right at a line (237-flite "that is called a book", 0.99 file / 0.90 segment) can
# be confirmed ("Did you say ...?") on the device where the file path just learns, and
# in-01b "do you know what it is" (0.96) came out once as "... what this is" on the device
# though its 16 kHz device segment is bit-identical to the file's samples: endpointed
# offline at 12 start phases (40 samples apart) it gives "this is" at 3; and "yes" clips
# (in-36b 0.985 as a file) score 0.91-0.94 endpointed and are then confirmed first. The
# "yes" is typed for that reason: what is compared is the device against the file.
FLITE_BOOK = "voices/known/237-flite-rms-none-that_is_called_a_book.wav"
LESSON = ["in-34a-what_do_you_know.wav", "voices/known/233-flite-awb-none-that_is_a_shoebox.wav",
          "say yes", "in-34a-what_do_you_know.wav"]


@pytest.fixture(scope="module")
def book_camera(tmp_path_factory):
    from test_dialogue_scenes import write_scenes

    return write_scenes(tmp_path_factory.mktemp("camera"), ["book"]) / "book"


def knowledge(db: Path) -> dict:
    done = subprocess.run([*KILLE, "knowledge", "list", "--json", "--db", str(db)],
                          capture_output=True, text=True, check=True)
    listed = json.loads(done.stdout)
    for volatile in ("db",):
        listed.pop(volatile, None) if isinstance(listed, dict) else None
    return listed


def chat_script(tmp_path: Path, camera: Path, wavs: list[str]) -> tuple[list[dict], Path]:
    db = tmp_path / "chat.sqlite3"
    script = tmp_path / "spoken.txt"
    script.write_text("".join(f"{w}\n" if w.startswith("say ") else f"hear {FIXTURES / w}\n"
                              for w in wavs))
    done = subprocess.run([*KILLE, "chat", "--db", str(db), "--camera", f"recorded:{camera}",
                           "--engine", "sphinx", "--script", str(script), "--json"],
                          capture_output=True, text=True, check=True)
    return [json.loads(line) for line in done.stdout.splitlines()], db


def speak_lesson(run: LiveRun, rig: AudioRig, wavs: list[str]) -> None:
    """Play each WAV into the microphone and wait for the turn it causes to be answered."""
    run.wait_for(r"^kille: ", timeout=60)      # the greeting: listening has started
    run.settle()
    for wav in wavs:
        after = len(run.lines)
        if wav.startswith("say "):
            run.write(wav[4:] + "\n")                # typed, as chat --script's say
            run.wait_for(r"^kille: ", after)
        else:
            rig.play(FIXTURES / wav)
            heard = run.wait_for(r"you \(microphone\): ", after)
            run.wait_for(r"^kille: ", heard)
        run.settle()


def transcribe(*wavs: Path) -> dict[str, str]:
    """What ``kille-voice transcribe`` hears in each file (one process for all)."""
    done = subprocess.run([*KILLE, "transcribe", "--engine", "sphinx", "--json", *map(str, wavs)],
                          capture_output=True, text=True, check=True)
    rows = [json.loads(line) for line in done.stdout.splitlines() if line.startswith("{")]
    return {row["file"]: row["text"] for row in rows}


def test_the_rig_is_private_and_its_microphone_hears_what_is_played(rig, tmp_path):
    """paplay into kille_mic is heard by capture.Microphone in a child process."""
    assert rig.env["PULSE_SERVER"] == f"unix:{rig.socket}"
    assert str(rig.root) in rig.env["PULSE_COOKIE"]
    sinks = rig.pactl("list", "short", "sinks")
    assert "kille_mic" in sinks and "kille_speaker" in sinks
    assert "kille_mic.monitor" in rig.pactl("get-default-source")
    child = ("import sys, time, numpy as np\n"
             "from kille_voice.audio.capture import Microphone, utterances\n"
             "with Microphone() as mic:\n"
             "    print('open', mic.rate, flush=True)\n"
             "    t0 = time.monotonic()\n"
             "    for seg in utterances(mic, stop=lambda: time.monotonic() - t0 > 6):\n"
             "        print('segment', round(len(seg.samples) / seg.rate, 2), flush=True)\n"
             "        break\n")
    process = subprocess.Popen([sys.executable, "-c", child], stdout=subprocess.PIPE,
                               stderr=subprocess.PIPE, text=True, env=rig.client_env())
    assert process.stdout.readline().startswith("open ")
    rig.play(FIXTURES / "in-02a-this_is_a_book.wav")
    out, err = process.communicate(timeout=15)
    assert process.returncode == 0, err
    spoken = len(read_wav_native(FIXTURES / "in-02a-this_is_a_book.wav")[0]) / 16000
    seconds = float(out.split()[1])
    assert spoken * 0.5 < seconds < spoken + 1.0, (seconds, spoken)


def test_run_with_voice_activity_hears_what_chat_script_hears(rig, tmp_path, book_camera):
    """The same WAVs through the device and through ``hear``: transcript, replies, store."""
    db = tmp_path / "run.sqlite3"
    run = LiveRun(rig, db, book_camera, "--listen", "vad", "--speak", "print")
    try:
        speak_lesson(run, rig, LESSON)
    finally:
        assert run.finish() == 0, "\n".join(run.text())
    live = heard_and_replies(run.text())
    turns, chat_db = chat_script(tmp_path, book_camera, LESSON)
    # run prints what it heard, not what was typed: the typed turn is left out of both.
    scripted = [("you" if t["speaker"] == "user" else "kille", t["text"]) for t in turns
                if not (t["speaker"] == "user" and t.get("engine") == "typed")]
    assert live == scripted
    assert [t for t, _ in live].count("you") == sum(not w.startswith("say ") for w in LESSON)
    assert knowledge(db) == knowledge(chat_db)
    assert [o["name"] for o in knowledge(db)["objects"]] == ["shoebox"], "the lesson taught it"


def test_the_same_clip_is_heard_as_the_file_is_at_the_start_and_later(rig, tmp_path, book_camera):
    """Issue 18's play-to-play difference: every play gives ``transcribe``'s text.

    Clips whose text does not depend on where the endpointer's 30 ms grid falls (checked
    offline at 6 start phases); in-01b is not one of them (see LESSON's note)."""
    flite = FIXTURES / FLITE_BOOK
    espeak = FIXTURES / "voices" / "known" / "233-flite-awb-none-that_is_a_shoebox.wav"
    other = FIXTURES / "in-34a-what_do_you_know.wav"
    expected = transcribe(flite, espeak, other)
    plays = [flite, flite, other, espeak, flite, espeak]
    run = LiveRun(rig, tmp_path / "run.sqlite3", book_camera, "--listen", "vad", "--speak", "print")
    try:
        speak_lesson(run, rig, [str(p.relative_to(FIXTURES)) for p in plays])
    finally:
        run.finish()
    heard = [text for who, text in heard_and_replies(run.text()) if who == "you"]
    assert heard == [expected[str(p)] for p in plays]


def clip_in_take(take: np.ndarray, clip: np.ndarray) -> tuple[int, int]:
    """Where ``clip`` sits in ``take`` (its first sample's index there; negative: the take
    starts inside the clip), by cross-correlation, and how many samples of the clip's sound
    (its frames above -50 dBFS, first to last) the take does not hold exactly as they are
    in the file (the rig's microphone runs at the file's 16 kHz: nothing is resampled)."""
    from scipy.signal import correlate

    lag = int(np.argmax(correlate(take.astype(float), clip.astype(float), mode="full",
                                  method="fft"))) - (len(clip) - 1)
    frame = 160
    loud = [i for i in range(0, len(clip) - frame + 1, frame)
            if 20 * np.log10(np.sqrt(np.mean((clip[i:i + frame] / 32768.0) ** 2)) + 1e-12) > -50]
    first, last = loud[0], loud[-1] + frame
    held = np.zeros(last - first, bool)
    inside = np.arange(first, last)
    within = (inside + lag >= 0) & (inside + lag < len(take))
    held[within] = take[inside[within] + lag].astype(int) == clip[inside[within]].astype(int)
    return lag, int(np.sum(~held))


def test_push_to_talk_through_a_terminal_tap_play_tap(rig, tmp_path, book_camera, monkeypatch):
    """Tap, play, tap, twice in a session: each take holds the clip's sound sample for sample
    and is heard as ``transcribe`` hears the file.

    This was a non-strict xfail (issue 18): "the session's first take is sometimes heard as
    'that is called the book' instead of the file's text". That was a misreading. The file
    itself is heard as that unsure sentence (``transcribe``, at 2b90e8e and since), and the
    failing runs had failed on the test's own timing: the stopping tap, read by the session
    140 ms after it was written while the take's decode in advance ran, started the key's
    repeat window late, so the next tap 0.71 s later was taken for auto-repeat, no second
    take came, and the timeout's printout showed the first take's text (reproduced with the
    test as it was at a9b639c; the next tap now waits for '[done]'). The takes, written with
    KILLE_DUMP_TAKES, hold the clip's sound whole. A take starts at most 30 ms into the clip's
    390 ms of lead-in noise: exactly 30 ms when the first tap comes before the rig's
    microphone has delivered anything (its stream's first 30 ms block is never delivered),
    else 23 ms into it to 26 ms before it, as the rig drops or alters (by up to 35 LSB,
    -60 dBFS) the first samples of each new stream played into the microphone (27 takes of
    15 runs)."""
    wav = FIXTURES / FLITE_BOOK
    takes = tmp_path / "takes"
    takes.mkdir()
    monkeypatch.setenv(DUMP_TAKES_ENV, str(takes))
    run = LiveRun(rig, tmp_path / "run.sqlite3", book_camera, "--listen", "ptt",
                  "--speak", "print", tty=True)
    try:
        run.wait_for(r"kille: ")
        run.settle()
        stopped = 0.0
        for _ in range(2):
            # A press this soon after the one that stopped talking is taken for that key's
            # auto-repeat (PushToTalkSettings.repeat_window_s); a tutor's next tap is later.
            time.sleep(max(0.0, stopped + PushToTalkSettings().repeat_window_s + 0.1
                           - time.monotonic()))
            after = len(run.lines)
            run.write(" ")
            run.wait_for(r"\[listening", after, timeout=5)
            rig.play(wav)
            run.write(" ")
            # The session stamps the stopping tap when it reads it, which can be later than
            # it was written while a decode holds the GIL: the repeat window runs from then.
            run.wait_for(r"\[done\]", after)
            stopped = time.monotonic()
            heard = run.wait_for(r"you \(microphone\): ", after)
            run.wait_for(r"kille: ", heard)
            run.settle()
    finally:
        run.finish()
    heard = [text for who, text in heard_and_replies(run.text()) if who == "you"]
    assert heard == [transcribe(wav)[str(wav)]] * 2
    clip = np.round(read_wav_native(wav)[0].mean(axis=1) * 32768).astype(np.int16)
    placed = [clip_in_take(read_wav_native(take)[0].mean(axis=1) * 32768, clip)
              for take in sorted(takes.glob("take-*.wav"))]
    assert len(placed) == 2 and all(missing == 0 for _, missing in placed), placed


@pytest.fixture
def late_speech_output(tmp_path, monkeypatch):
    """Replies that start playing late, as on a loaded machine: an ``aplay`` first on PATH
    that waits before it plays. pyttsx3's first reply of a session is then still to come
    when pyttsx3 has already returned; the mute used to end by the text's length then, and
    the greeting's tail was heard as the tutor (issue 18's flaky "(nothing understood)")."""
    real = shutil.which("aplay")
    if real is None:
        pytest.skip("aplay (alsa-utils) is not installed")
    folder = tmp_path / "late-bin"
    folder.mkdir()
    wrapper = folder / "aplay"
    wrapper.write_text(f"#!/bin/sh\nsleep 1.2\nexec {real} \"$@\"\n")
    wrapper.chmod(0o755)
    monkeypatch.setenv("PATH", f"{folder}{os.pathsep}{os.environ.get('PATH', '')}")


@pytest.mark.parametrize("start", ["at once", "late"])
def test_replies_are_heard_on_the_speaker_and_the_agent_does_not_hear_itself(rig, tmp_path,
                                                                           book_camera,
                                                                           request, start):
    """``--speak speakers`` with the speaker's monitor routed into the microphone (a room):
    every turn's reply sounds on kille_speaker, about as long as its words, after the tutor
    finished; and the agent hears only the tutor, never its own replies, also when the
    speech output starts late."""
    from kille_voice.bench.live import _first_sound_after, wait_until_quiet

    if start == "late":
        request.getfixturevalue("late_speech_output")
    lesson = [w for w in LESSON if not w.startswith("say ")][:2]
    speaker = rig.record()
    played_ends, sounds = [], []
    with rig.room():
        run = LiveRun(rig, tmp_path / "run.sqlite3", book_camera, "--listen", "vad",
                      "--speak", "speakers")
        try:
            run.wait_for(r"^kille: ", timeout=60)
            greeting = _first_sound_after(speaker, 0.0)
            wait_until_quiet(speaker, since=greeting or 0.0)
            time.sleep(0.5)
            for wav in lesson:
                after = len(run.lines)
                end = rig.play(FIXTURES / wav)
                played_ends.append(end)
                heard = run.wait_for(r"you \(microphone\): ", after)
                run.wait_for(r"^kille: ", heard)
                sounds.append(_first_sound_after(speaker, end))
                wait_until_quiet(speaker, since=sounds[-1] or 0.0)
                time.sleep(0.5)
            time.sleep(1.5)          # the last reply echoes through the room: not a turn
            run.settle()
        finally:
            code = run.finish()
    samples = speaker.stop()
    assert code == 0
    said = heard_and_replies(run.text())
    heard = [text for who, text in said if who == "you"]
    assert heard == [transcribe(*(FIXTURES / w for w in lesson))[str(FIXTURES / w)]
                     for w in lesson], run.text()
    assert greeting is not None and all(s is not None for s in sounds), sounds
    # Each reply starts after the utterance it answers ended (no overlap).
    assert all(s > e for s, e in zip(sounds, played_ends))
    # Each turn's spoken replies, merged into one stretch of sound, are as long as their
    # words at a speaking rate of 1.5-5 words a second (espeak-ng speaks ~3).
    spans = sound_spans(samples, gap_s=0.7)
    replies_by_turn, turn = [[]], 0
    for who, text in said:
        if who == "you":
            replies_by_turn.append([])
        else:
            replies_by_turn[-1].append(text)
    starts = [greeting, *sounds]
    assert len(spans) == len(starts), (spans, starts)
    for (a, b), texts in zip(spans, replies_by_turn):
        words = sum(len(t.split()) for t in texts)
        assert 1.5 <= words / (b - a) <= 5.0, (texts, b - a)
