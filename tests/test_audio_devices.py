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
import pty
import re
import select
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from audio_rig import MISSING, AudioRig, RigError, missing_tools, sound_spans
from kille_voice.audio.wavio import read_wav_native

ROOT = Path(__file__).resolve().parents[1]
FIXTURES = ROOT / "audio_fixtures"
KILLE = str(Path(sys.executable).with_name("kille-voice"))

if missing_tools():
    pytestmark = pytest.mark.skip(reason=MISSING)

# A short lesson with one camera view (a book): unknown, learned, recognised, confirmed,
# listed. Known-good clips of the espeak-ng en-us voice.
LESSON = ["in-00a-what_is_this.wav", "in-02a-this_is_a_book.wav",
          "in-01a-do_you_know_what_this_is.wav", "in-15a-that_is_correct.wav"]


@pytest.fixture
def rig(tmp_path):
    with AudioRig(tmp_path / "pa") as started:
        yield started


@pytest.fixture(scope="module")
def book_camera(tmp_path_factory):
    from test_dialogue_scenes import write_scenes

    return write_scenes(tmp_path_factory.mktemp("camera"), ["book"]) / "book"


class LiveRun:
    """``kille-voice run`` as a subprocess on the rig, read line by line."""

    def __init__(self, rig: AudioRig, db: Path, camera: Path, *flags: str, tty: bool = False):
        args = [KILLE, "run", "--no-web", "--db", str(db), "--camera", f"recorded:{camera}",
                "--engine", "sphinx", *flags]
        env = rig.client_env()
        env["PYTHONUNBUFFERED"] = "1"
        self.tty = tty
        self.lines: list[tuple[float, str]] = []
        self._buffer = b""
        if tty:
            master, slave = pty.openpty()
            self.process = subprocess.Popen(args, stdin=slave, stdout=slave, stderr=slave,
                                            env=env, close_fds=True)
            os.close(slave)
            self.fd = master
        else:
            self.process = subprocess.Popen(args, stdin=subprocess.PIPE, stdout=subprocess.PIPE,
                                            stderr=subprocess.STDOUT, env=env)
            self.fd = self.process.stdout.fileno()

    def write(self, data: str) -> None:
        if self.tty:
            os.write(self.fd, data.encode())
        else:
            self.process.stdin.write(data.encode())
            self.process.stdin.flush()

    def _pump(self, timeout: float) -> None:
        ready, _, _ = select.select([self.fd], [], [], timeout)
        if not ready:
            return
        try:
            data = os.read(self.fd, 4096)
        except OSError:          # the pty's other side closed
            data = b""
        if not data:
            if self.process.poll() is None:
                time.sleep(0.05)
            return
        self._buffer += data
        *complete, self._buffer = self._buffer.split(b"\n")
        now = time.monotonic()
        for raw in complete:
            self.lines.append((now, raw.decode("utf-8", "replace").rstrip("\r")))

    def wait_for(self, pattern: str, after: int = 0, timeout: float = 30.0) -> int:
        """Index of the first line from ``after`` on matching ``pattern``; fails on timeout."""
        deadline = time.monotonic() + timeout
        regex = re.compile(pattern)
        while True:
            for i in range(after, len(self.lines)):
                if regex.search(self.lines[i][1]):
                    return i
            if time.monotonic() > deadline or self.process.poll() is not None:
                self._pump(0.2)
                for i in range(after, len(self.lines)):
                    if regex.search(self.lines[i][1]):
                        return i
                raise AssertionError(f"no line matching {pattern!r}; got:\n"
                                     + "\n".join(t for _, t in self.lines))
            self._pump(0.1)

    def settle(self, quiet_s: float = 0.8) -> None:
        """Read until nothing was printed for ``quiet_s`` (the turn's replies are all out)."""
        last = len(self.lines)
        deadline = time.monotonic() + quiet_s
        while time.monotonic() < deadline:
            self._pump(0.1)
            if len(self.lines) != last:
                last, deadline = len(self.lines), time.monotonic() + quiet_s

    def finish(self, timeout: float = 20.0) -> int:
        try:
            self.write("quit\n" if not self.tty else "quit\r")
        except (BrokenPipeError, OSError):
            pass
        deadline = time.monotonic() + timeout
        while self.process.poll() is None and time.monotonic() < deadline:
            self._pump(0.1)
        if self.process.poll() is None:
            self.process.kill()
        code = self.process.wait()
        self._pump(0)
        if self.tty:
            os.close(self.fd)
        return code

    def text(self) -> list[str]:
        return [t for _, t in self.lines]


def heard_and_replies(lines: list[str]) -> list[tuple[str, str]]:
    """("you", text) and ("kille", text) in order, from run's printed transcript."""
    out = []
    for line in lines:
        line = re.sub(r"\x1b\[[0-9;]*[A-Za-z]", "", line).strip()
        if m := re.match(r"you \(microphone\): (.*)$", line):
            out.append(("you", m.group(1)))
        elif m := re.match(r"kille: (.*)$", line):
            out.append(("kille", m.group(1)))
    return out


def knowledge(db: Path) -> dict:
    done = subprocess.run([KILLE, "knowledge", "list", "--json", "--db", str(db)],
                          capture_output=True, text=True, check=True)
    listed = json.loads(done.stdout)
    for volatile in ("db",):
        listed.pop(volatile, None) if isinstance(listed, dict) else None
    return listed


def chat_script(tmp_path: Path, camera: Path, wavs: list[str]) -> tuple[list[dict], Path]:
    db = tmp_path / "chat.sqlite3"
    script = tmp_path / "spoken.txt"
    script.write_text("".join(f"hear {FIXTURES / w}\n" for w in wavs))
    done = subprocess.run([KILLE, "chat", "--db", str(db), "--camera", f"recorded:{camera}",
                           "--engine", "sphinx", "--script", str(script), "--json"],
                          capture_output=True, text=True, check=True)
    return [json.loads(line) for line in done.stdout.splitlines()], db


def speak_lesson(run: LiveRun, rig: AudioRig, wavs: list[str]) -> None:
    """Play each WAV into the microphone and wait for the turn it causes to be answered."""
    after = run.wait_for(r"^kille: ")          # the greeting: listening has started
    run.settle()
    for wav in wavs:
        after = len(run.lines)
        rig.play(FIXTURES / wav)
        heard = run.wait_for(r"you \(microphone\): ", after)
        run.wait_for(r"^kille: ", heard)
        run.settle()


def transcribe(wav: Path) -> str:
    done = subprocess.run([KILLE, "transcribe", "--engine", "sphinx", str(wav)],
                          capture_output=True, text=True, check=True)
    return done.stdout.strip()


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
    scripted = [("you" if t["speaker"] == "user" else "kille", t["text"]) for t in turns]
    assert live == scripted
    assert [t for t, _ in live].count("you") == len(LESSON)
    assert knowledge(db) == knowledge(chat_db)
    assert knowledge(db)["objects"], "the lesson taught the book"


def test_the_same_clip_is_heard_as_the_file_is_at_the_start_and_later(rig, tmp_path, book_camera):
    """Issue 18's play-to-play difference: every play gives ``transcribe``'s text."""
    flite = FIXTURES / "voices" / "known" / "237-flite-rms-none-that_is_called_a_book.wav"
    espeak = FIXTURES / "in-02a-this_is_a_book.wav"
    other = FIXTURES / "in-34a-what_do_you_know.wav"
    expected = {str(w): transcribe(w) for w in (flite, espeak, other)}
    plays = [flite, flite, other, espeak, flite, espeak]
    run = LiveRun(rig, tmp_path / "run.sqlite3", book_camera, "--listen", "vad", "--speak", "print")
    try:
        speak_lesson(run, rig, [str(p.relative_to(FIXTURES)) for p in plays])
    finally:
        run.finish()
    heard = [text for who, text in heard_and_replies(run.text()) if who == "you"]
    assert heard == [expected[str(p)] for p in plays]


def test_push_to_talk_through_a_terminal_tap_play_tap(rig, tmp_path, book_camera):
    wav = FIXTURES / "in-02a-this_is_a_book.wav"
    run = LiveRun(rig, tmp_path / "run.sqlite3", book_camera, "--listen", "ptt",
                  "--speak", "print", tty=True)
    try:
        run.wait_for(r"kille: ")
        run.settle()
        for _ in range(2):
            after = len(run.lines)
            run.write(" ")
            run.wait_for(r"\[listening", after, timeout=5)
            rig.play(wav)
            run.write(" ")
            heard = run.wait_for(r"you \(microphone\): ", after)
            run.wait_for(r"kille: ", heard)
            run.settle()
    finally:
        run.finish()
    heard = [text for who, text in heard_and_replies(run.text()) if who == "you"]
    assert heard == [transcribe(wav)] * 2
