"""The live agent end to end: recorded camera, WAV where the microphone would be, the WAV
file TTS sink, the event stream, the web view in real headless Chromium; the camera lost
and found again; the demo that runs when nobody types; a second instance on one database.
"""

from __future__ import annotations

import io
import json
import os
import shutil
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest

from kille_voice.audio.capture import WavPlayback
from kille_voice.errors import FrameError, KilleError
from kille_voice.frames import write_frame
from kille_voice.knowledge.store import KnowledgeStore
from kille_voice.knowledge.lock import take_run_lock
from kille_voice.live.camera import CameraWorker
from kille_voice.live.session import LiveSession, RunSettings
from kille_voice.sources.synthetic import SceneObject, render_scene
from kille_voice.tts.wav_sink import WavFileSink, render_speech


def wait_for(condition, timeout=60.0, what="condition"):
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        value = condition()
        if value:
            return value
        time.sleep(0.05)
    raise AssertionError(f"timed out waiting for {what}")


class GatedPlayback(WavPlayback):
    """The microphone stand-in: silent until the test lets the tutor speak."""

    def __init__(self, *args, **kwargs):
        super().__init__(*args, **kwargs)
        self.gate = threading.Event()

    def read(self, timeout: float = 0.1):
        if not self.gate.is_set():
            time.sleep(min(timeout, 0.05))
            return None
        return super().read(timeout)


class LockedText(io.StringIO):
    def __init__(self):
        super().__init__()
        self.lock = threading.Lock()

    def write(self, text):
        with self.lock:
            return super().write(text)

    def text(self):
        with self.lock:
            return self.getvalue()


def replies(hub):
    return [e for e in hub.transcript if e["who"] == "kille"]


@pytest.fixture
def recorded(tmp_path):
    frames = tmp_path / "frames"
    frames.mkdir()
    write_frame(render_scene([SceneObject("book", (0.0, 0.0, 850.0))], seed=3), frames / "f000")
    return frames


def _chrome():
    from selenium import webdriver
    from selenium.webdriver.chrome.service import Service

    options = webdriver.ChromeOptions()
    options.binary_location = shutil.which("chromium") or "/usr/bin/chromium"
    for arg in ("--headless=new", "--no-sandbox", "--disable-gpu", "--disable-dev-shm-usage",
                "--disable-background-networking", "--disable-component-update",
                "--disable-sync", "--no-first-run", "--window-size=1500,950"):
        options.add_argument(arg)
    return webdriver.Chrome(options=options,
                            service=Service(shutil.which("chromedriver") or "/usr/bin/chromedriver"))


def test_live_agent_end_to_end_with_wav_microphone_and_browser(tmp_path, recorded):
    from selenium.webdriver.common.by import By
    from selenium.webdriver.support.ui import WebDriverWait

    wav = render_speech("what do you know", tmp_path / "what-do-you-know.wav",
                        words_per_minute=150)
    microphone = GatedPlayback(wav, block_ms=30, trailing_silence_s=1.0)
    read_end, write_end = os.pipe()
    stdin = os.fdopen(read_end, "r")
    typed = os.fdopen(write_end, "w")
    out = LockedText()
    sink = WavFileSink(tmp_path / "replies")
    db = tmp_path / "live.sqlite3"
    session = LiveSession(RunSettings(camera=f"recorded:{recorded}", db=db, port=0,
                                      demo="never", listen="vad", camera_fps=5.0),
                          audio_input=microphone, speaker=sink, stdin=stdin, out=out)
    result = {}
    runner = threading.Thread(target=lambda: result.setdefault("rc", session.run()))
    runner.start()
    driver = None
    try:
        wait_for(lambda: session.camera is not None and session.camera.frames >= 1,
                 what="the first camera frame")
        hub = session.hub
        typed.write("this is a book\n")
        typed.flush()
        wait_for(lambda: any("learned book" in r["text"] for r in replies(hub)),
                 what="the typed teaching turn")
        microphone.gate.set()                       # the tutor speaks
        wait_for(lambda: any(e["who"] == "tutor" and e["engine"] not in ("typed", "")
                             for e in hub.transcript), what="the spoken turn")
        spoken = [e for e in hub.transcript if e["who"] == "tutor" and e["engine"] != "typed"]
        assert spoken[0]["text"] == "what do you know"
        wait_for(lambda: any(r["text"].startswith("I know book") for r in replies(hub)),
                 what="the reply to the spoken turn")

        driver = _chrome()
        driver.get(session.web_url)
        wait = WebDriverWait(driver, 20)
        wait.until(lambda d: d.find_element(By.ID, "link").text == "stream: live")
        wait.until(lambda d: "learned book" in d.find_element(By.ID, "transcript").text)
        assert "what do you know" in driver.find_element(By.ID, "transcript").text
        wait.until(lambda d: "book (1)" in d.find_element(By.ID, "objects").text)
        wait.until(lambda d: d.execute_script(
            "const i = document.getElementById('frame'); return i.complete && i.naturalWidth"))
        assert driver.execute_script("return document.getElementById('frame').naturalWidth") == 640
        wait.until(lambda d: "book" in d.find_element(By.ID, "labels").text)
        assert "recorded:" in driver.find_element(By.ID, "status").text
        # Typing into the page drives the agent too, and the answer arrives live.
        driver.find_element(By.ID, "text").send_keys("what is this")
        driver.find_element(By.CSS_SELECTOR, "#say button").click()
        wait.until(lambda d: d.find_element(By.ID, "transcript").text.count("book") >= 4)
        png = tmp_path / "live-view.png"
        driver.save_screenshot(str(png))
        if os.environ.get("KILLE_SCREENSHOT"):
            shutil.copy(png, os.environ["KILLE_SCREENSHOT"])
        assert png.stat().st_size > 10_000

        typed.write("goodbye\n")
        typed.flush()
        runner.join(timeout=30)
        assert not runner.is_alive() and result["rc"] == 0
    finally:
        if driver is not None:
            driver.quit()
        session.stop.set()
        typed.close()
        runner.join(timeout=30)

    # Every heard utterance, recognition and reply went onto the one stream as JSON.
    events = [json.loads(text) for _, text in hub.events_since(0)]
    kinds = {e["type"] for e in events}
    assert {"utterance", "recognition", "reply", "knowledge", "frame", "listening"} <= kinds
    listening = [e["payload"]["active"] for e in events if e["type"] == "listening"]
    assert listening[:2] == [True, False]
    heard = [e["payload"] for e in events if e["type"] == "utterance"]
    assert [h["source"] for h in heard] == ["typed", "microphone", "web", "typed"]
    assert heard[1]["engine"] in ("sphinx", "vosk") and heard[1]["seconds"] > 0.5
    recognition = next(e for e in events if e["type"] == "recognition" and e["payload"]["regions"]
                       and e["payload"]["regions"][0]["ranked"])
    assert recognition["payload"]["regions"][0]["ranked"][0]["name"] == "book"
    assert any(e["type"] == "reply" and "latency_ms" in e["payload"] for e in events)
    assert sink.files and all(f.stat().st_size > 1000 for f in sink.files)
    assert "Goodbye" in sink.spoken[-1] or "goodbye" in sink.spoken[-1].lower()
    with KnowledgeStore(db) as store:                      # consistent after shutdown
        assert [o.name for o in store.objects()] == ["book"]
        assert store.integrity_check() == "ok"


class FlakyCamera:
    """Stands in for a Kinect whose cable is pulled: frames, then errors, then frames."""

    def __init__(self, script):
        self.script = script            # per open: number of frames before failing, or an error
        self.opens = 0

    def __call__(self, spec):
        plan = self.script[min(self.opens, len(self.script) - 1)]
        self.opens += 1
        return _FlakySource(plan)


class _FlakySource:
    name = "kinect"

    def __init__(self, plan):
        self.plan = plan
        self.reads = 0

    def __enter__(self):
        if isinstance(self.plan, Exception):
            raise self.plan
        return self

    def __exit__(self, *exc):
        pass

    def read(self):
        self.reads += 1
        if self.plan is not None and self.reads > self.plan:
            raise FrameError("the USB cable was pulled")
        return render_scene([SceneObject("book")], seed=self.reads)


def test_camera_lost_mid_session_is_said_once_retried_and_talking_goes_on(tmp_path):
    from kille_voice.agent import Agent

    notices = []
    from kille_voice.web.hub import LiveHub

    hub = LiveHub()
    flaky = FlakyCamera([2, KilleError("no Kinect found"), KilleError("no Kinect found"), None])
    with KnowledgeStore(tmp_path / "k.sqlite3") as store, Agent(store) as agent:
        worker = CameraWorker("kinect", agent, hub, notices.append, lambda turns: None,
                              fps=20.0, retry_s=0.05, open_source=flaky).start()
        try:
            wait_for(lambda: any("back" in n for n in notices), timeout=30, what="reconnection")
            lost = [n for n in notices if n.startswith("I lost the camera")]
            assert len(lost) == 1 and "USB cable was pulled" in lost[0]
            assert flaky.opens >= 4
            # The dialogue never waited for the camera: it answers, and sees again.
            wait_for(lambda: agent.view is not None and agent.view.regions, what="a view")
            turns = agent.handle_text("this is a book")
            assert "book" in turns[-1].text
        finally:
            worker.stop()


def test_nobody_typing_runs_the_demo_and_exits_zero(tmp_path):
    db = tmp_path / "mine.sqlite3"
    done = subprocess.run([sys.executable, "-m", "kille_voice", "run", "--db", str(db),
                           "--port", "0", "--camera", "synthetic"],
                          stdin=subprocess.DEVNULL, capture_output=True, text=True, timeout=240)
    assert done.returncode == 0, done.stderr
    out = done.stdout
    assert "No microphone found" in out and "short demo" in out
    assert "learned book" in out and "learned cup" in out
    assert "The object is thought to be a book" in out or "This is a book" in out.replace("this", "This")
    assert "cup is to the left of the book" in out.lower()
    assert "I know book" in out and "Goodbye" in out
    assert out.count("No microphone found") == 1
    assert "Error querying device" not in out          # PortAudio's words are not the tutor's
    # The demo's goodbye does not promise to remember: its database was a scratch one.
    assert "I will remember" not in out and "scratch database, now deleted" in out
    # Nothing left behind: neither the (empty) database the run opened, nor its lock.
    assert sorted(p.name for p in tmp_path.iterdir()) == []


def test_second_instance_on_one_database_is_told_and_shares_safely(tmp_path):
    from contextlib import ExitStack

    db = tmp_path / "shared.sqlite3"
    with ExitStack() as first:
        assert take_run_lock(db, first)
        with ExitStack() as second:
            assert not take_run_lock(db, second)
        out = LockedText()
        session = LiveSession(RunSettings(camera="synthetic", db=db, web=False, demo="never",
                                          speech=False),
                              audio_input=None, stdin=io.StringIO("this is a book\n"), out=out)
        session.open_source = None
        assert session.run() == 0
        assert "Another kille-voice is already running" in out.text()
    with ExitStack() as again:
        assert take_run_lock(db, again)       # released when the first one ended


def test_run_settings_and_bad_camera_spec_are_one_sentence(tmp_path):
    with pytest.raises(ValueError):
        RunSettings(listen="shout")
    done = subprocess.run([sys.executable, "-m", "kille_voice", "run", "--camera", "hologram",
                           "--db", str(tmp_path / "x.sqlite3")], stdin=subprocess.DEVNULL,
                          capture_output=True, text=True, timeout=60)
    assert done.returncode == 2
    assert done.stderr.startswith("kille-voice: unknown camera 'hologram'")
    assert len(done.stderr.strip().splitlines()) == 1


def test_ctrl_c_shuts_down_cleanly_with_the_store_consistent(tmp_path):
    import signal

    db = tmp_path / "k.sqlite3"
    # As from a terminal: a run started in the background of a shell without job control
    # (``cmd &`` in a script, as CI may be) inherits SIGINT ignored, and Python then leaves
    # it ignored, so Ctrl-C could not reach the run at all.
    proc = subprocess.Popen([sys.executable, "-m", "kille_voice", "run", "--db", str(db),
                             "--port", "0", "--camera", "synthetic", "--demo", "never"],
                            stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True,
                            preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    try:
        proc.stdin.write("this is a book\n")
        proc.stdin.flush()
        lines = []
        deadline = time.monotonic() + 120
        while time.monotonic() < deadline:
            line = proc.stdout.readline()
            lines.append(line)
            if "learned book" in line or not line:
                break
        assert any("learned book" in line for line in lines), lines
        proc.send_signal(signal.SIGINT)
        # stdin stays open until it has exited: communicate() closes it at once, and an end
        # of typed input also ends the session (with 0), which would hide a lost interrupt
        proc.wait(timeout=60)
        out, err = proc.communicate(timeout=10)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 130
    assert "Goodbye (interrupted)" in out
    assert "Traceback" not in err
    with KnowledgeStore(db) as store:
        assert [o.name for o in store.objects()] == ["book"]
        assert store.integrity_check() == "ok"


@pytest.mark.parametrize("camera", ["recorded:{tmp}/no-such-frames", "rosbag:{tmp}/no.bag"])
def test_a_recording_that_cannot_be_opened_is_one_sentence_before_anything_starts(tmp_path, camera):
    done = subprocess.run([sys.executable, "-m", "kille_voice", "run", "--port", "0",
                           "--camera", camera.format(tmp=tmp_path),
                           "--db", str(tmp_path / "x.sqlite3")],
                          stdin=subprocess.DEVNULL, capture_output=True, text=True, timeout=60)
    assert done.returncode == 2
    assert done.stderr.startswith("kille-voice: ") and len(done.stderr.strip().splitlines()) == 1
    assert "Live view" not in done.stdout
    assert not (tmp_path / "x.sqlite3").exists()          # nothing was created
