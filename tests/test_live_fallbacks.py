"""Honest fallbacks of ``kille-voice run`` (issue 15): what is asked for by name is what the
session gets, or one sentence and exit status 2 with nothing created; ``auto`` falls back
and says so in plain words; a terminal never turns into the demo."""

from __future__ import annotations

import io
import os
import socket
import subprocess
import sys
import threading
import time

import pytest

from kille_voice.errors import AudioError, KilleError
from kille_voice.live.session import LiveSession, RunSettings


def run_cli(*args, tmp_path, stdin="", env=None, timeout=120):
    return subprocess.run([sys.executable, "-m", "kille_voice", "run",
                           "--db", str(tmp_path / "k.sqlite3"), *args],
                          input=stdin, capture_output=True, text=True, timeout=timeout,
                          env={**os.environ, **(env or {})})


def one_sentence(done):
    assert done.returncode == 2, (done.stdout, done.stderr)
    assert done.stderr.startswith("kille-voice: ")
    assert len(done.stderr.strip().splitlines()) == 1
    assert "Traceback" not in done.stderr


@pytest.mark.parametrize("camera", ["kinect", "webcam", "webcam:7"])
def test_an_explicit_camera_that_is_missing_stops_instead_of_becoming_the_rendered_one(
        tmp_path, camera):
    done = run_cli("--camera", camera, "--port", "0", "--no-speech", tmp_path=tmp_path,
                   stdin="this is a book\n")
    one_sentence(done)
    assert ("Kinect" in done.stderr) if camera == "kinect" else ("webcam" in done.stderr)
    assert "synthetic" not in done.stdout and "Live view" not in done.stdout
    assert list(tmp_path.iterdir()) == []              # no database, no lock


def test_an_explicit_port_that_is_taken_stops_with_one_sentence(tmp_path):
    with socket.socket() as taken:
        taken.bind(("127.0.0.1", 0))
        taken.listen()
        port = taken.getsockname()[1]
        done = run_cli("--camera", "synthetic", "--port", str(port), "--no-speech",
                       tmp_path=tmp_path, stdin="this is a book\n")
    one_sentence(done)
    assert f"port {port}" in done.stderr and "--port auto" in done.stderr
    assert list(tmp_path.iterdir()) == []


def test_port_auto_moves_to_a_free_port_and_says_so(tmp_path, monkeypatch):
    import kille_voice.live.session as live_session

    with socket.socket() as taken:
        taken.bind(("127.0.0.1", 0))
        taken.listen()
        port = taken.getsockname()[1]
        monkeypatch.setattr(live_session, "DEFAULT_PORT", port)
        out = io.StringIO()
        session = LiveSession(RunSettings(camera="synthetic", db=tmp_path / "k.sqlite3",
                                          demo="never", speech=False),
                              stdin=io.StringIO(""), out=out)
        assert session.run() == 0
    text = out.getvalue()
    assert f"Port {port} is taken, so the live view is on port" in text
    assert session.web_url and f":{port}/" not in session.web_url


def test_engine_vosk_without_a_model_stops_with_one_sentence(tmp_path):
    empty = tmp_path / "models"
    empty.mkdir()
    done = run_cli("--camera", "synthetic", "--port", "0", "--engine", "vosk", "--no-speech",
                   tmp_path=tmp_path, stdin="this is a book\n",
                   env={"KILLE_MODELS": str(empty), "HOME": str(tmp_path),
                        "KILLE_VOSK_MODEL": ""})
    one_sentence(done)
    assert "Vosk model" in done.stderr and "--engine auto" in done.stderr
    assert sorted(p.name for p in tmp_path.iterdir()) == ["models"]


def test_speak_speakers_without_speakers_stops_and_auto_prints(tmp_path, monkeypatch):
    import kille_voice.tts.pyttsx3_speaker as pyttsx3_speaker

    def no_output():
        raise AudioError("No audio output device was found.")

    monkeypatch.setattr(pyttsx3_speaker, "check_audio_output", no_output)
    session = LiveSession(RunSettings(camera="synthetic", db=tmp_path / "k.sqlite3",
                                      web=False, demo="never", speak="speakers"),
                          stdin=io.StringIO("this is a book\n"), out=io.StringIO())
    with pytest.raises(KilleError, match="--speak speakers cannot be used"):
        session.run()
    out = io.StringIO()
    session = LiveSession(RunSettings(camera="synthetic", db=tmp_path / "k.sqlite3",
                                      web=False, demo="never", speak="auto"),
                          stdin=io.StringIO("this is a book\n"), out=out)
    assert session.run() == 0
    assert "No audio output device was found, so my replies are printed only." in out.getvalue()
    assert "kille: Ok, I learned book." in out.getvalue()


def test_speak_wav_writes_every_reply_as_a_wav_file(tmp_path):
    replies = tmp_path / "replies"
    done = run_cli("--camera", "synthetic", "--port", "0", "--speak", f"wav:{replies}",
                   tmp_path=tmp_path, stdin="this is a book\ngoodbye\n", timeout=180)
    assert done.returncode == 0, done.stderr
    files = sorted(replies.glob("*.wav"))
    assert [f.name for f in files][:2] == ["0001-hello-i-want-to-learn.wav",
                                           "0002-ok-i-learned-book.wav"]
    assert all(f.stat().st_size > 1000 for f in files)
    assert f"written as WAV files into {replies}" in done.stdout


def test_bad_speak_and_port_values_are_one_sentence(tmp_path):
    one_sentence(run_cli("--speak", "loudly", tmp_path=tmp_path))
    done = run_cli("--port", "eighty", tmp_path=tmp_path)
    assert done.returncode == 2 and "port must be a number or auto" in done.stderr


def test_a_terminal_never_turns_into_the_demo(tmp_path):
    """On a terminal, nothing typed is somebody thinking, and Ctrl-D just ends the session."""
    import pty

    master, slave = pty.openpty()
    stdin = os.fdopen(slave, "r")
    out = io.StringIO()
    session = LiveSession(RunSettings(camera="synthetic", db=tmp_path / "k.sqlite3",
                                      web=False, speech=False), stdin=stdin, out=out)
    result = {}
    runner = threading.Thread(target=lambda: result.setdefault("rc", session.run()))
    runner.start()
    try:
        time.sleep(3.0)
        assert runner.is_alive() and "demo" not in out.getvalue()
        os.write(master, b"\x04")                    # Ctrl-D on an empty line
        runner.join(timeout=30)
        assert not runner.is_alive() and result["rc"] == 0
        assert "demo" not in out.getvalue()
        # Nothing was taught: the database this run created is gone again, as is its lock.
        assert list(tmp_path.iterdir()) == []
    finally:
        session.stop.set()
        os.close(master)
        runner.join(timeout=10)
        stdin.close()


def test_auto_camera_fallback_is_said_in_plain_words(tmp_path):
    out = io.StringIO()
    session = LiveSession(RunSettings(db=tmp_path / "k.sqlite3", web=False, demo="never",
                                      speech=False), stdin=io.StringIO(""), out=out)
    assert session._choose_camera() in ("kinect", "webcam", "synthetic")
    text = out.getvalue()
    if "rendered scene" in text:                   # this machine has neither device
        assert "type :help" in text and "Error querying" not in text
        assert text.count("\n") == 1


def test_auto_camera_says_why_it_is_the_webcam(tmp_path):
    """Kinect missing, webcam there: the session uses the webcam and says why."""
    from kille_voice.sources.synthetic import SyntheticSource

    def opener(spec):
        if spec == "kinect":
            raise KilleError("no Kinect found: freenect sees no device.")
        source = SyntheticSource()
        source.name = "webcam:0"
        return source

    out = io.StringIO()
    session = LiveSession(RunSettings(db=tmp_path / "k.sqlite3", web=False, demo="never",
                                      speech=False), stdin=io.StringIO(""), out=out,
                          open_source=opener)
    assert session._choose_camera() == "webcam"
    assert out.getvalue() == "[No Kinect found: freenect sees no device. So the camera is " \
                             "the webcam (webcam:0).]\n"
