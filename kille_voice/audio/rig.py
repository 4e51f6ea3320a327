"""A private PulseAudio daemon with a virtual microphone and a virtual speaker.

Used by the device tests (``tests/audio_rig.py``, ``tests/test_audio_devices.py``) and by
``kille-voice bench live``; it needs the Debian packages pulseaudio, pulseaudio-utils and
libasound2-plugins and nothing else.

``AudioRig`` starts its own ``pulseaudio`` in a temporary folder and never talks to anybody
else's sound server: the daemon gets its own ``HOME``, ``XDG_RUNTIME_DIR``,
``PULSE_RUNTIME_PATH`` and ``PULSE_STATE_PATH``, listens on a socket in that folder with
anonymous access, and every client the tests start gets ``PULSE_SERVER`` pointing at that
socket, ``PULSE_COOKIE`` and a ``client.conf`` that forbids autospawning. Nothing is changed
in the test process's own environment unless ``apply(monkeypatch)`` is called.

Two null sinks:
- ``kille_mic``: what is played into it is what the microphone hears; its monitor is the
  default source, so PortAudio's "default"/"pulse" input (through ALSA's pulse plugin) and
  ``kille_voice.audio.capture.Microphone()`` record it. ``play(wav)`` is a person speaking.
- ``kille_speaker``: the default sink, so the agent's replies (pyttsx3 -> aplay -> ALSA
  "default" -> pulse) land there; ``record()`` listens on its monitor with ``parec``.

``room()`` adds the acoustic path from the speaker back into the microphone
(module-loopback), for "the agent does not hear itself".

Tried and dropped: ``--daemonize=yes`` (the lead's first recipe) leaves a daemon whose pid
has to be read back from a pid file; a foreground daemon under ``Popen`` is ours to stop.
"""

from __future__ import annotations

import os
import shutil
import signal
import subprocess
import tempfile
import threading
import time
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path
from typing import Iterator

import numpy as np

from kille_voice.errors import AudioError

PACKAGES = "pulseaudio pulseaudio-utils libasound2-plugins"
MISSING = f"the virtual audio rig needs PulseAudio: apt-get install -y {PACKAGES}"
RECORD_RATE = 16000


class RigError(AudioError):
    """The rig could not start (PulseAudio missing or refusing); the message says which."""


def missing_tools() -> list[str]:
    return [tool for tool in ("pulseaudio", "pactl", "paplay", "parec") if shutil.which(tool) is None]


@dataclass
class Recording:
    """``parec`` on a monitor: 16 kHz mono int16, with the wall-clock time of its first byte."""

    process: subprocess.Popen
    started: float = 0.0                      # time.monotonic() of the first sample
    chunks: list[bytes] = field(default_factory=list)
    _reader: threading.Thread | None = None

    def _read(self) -> None:
        stream = self.process.stdout
        first = stream.read(2)
        if not first:
            return
        # parec delivers with ~latency_msec of buffering: the first bytes arrive that late.
        self.started = time.monotonic() - len(first) / 2 / RECORD_RATE
        self.chunks.append(first)
        while True:
            data = stream.read1(4096) if hasattr(stream, "read1") else stream.read(4096)
            if not data:
                return
            self.chunks.append(data)

    def samples(self) -> np.ndarray:
        data = b"".join(self.chunks)
        return np.frombuffer(data[:len(data) // 2 * 2], dtype="<i2").astype(np.float32) / 32768.0

    def stop(self) -> np.ndarray:
        if self.process.poll() is None:
            self.process.send_signal(signal.SIGTERM)
        try:
            self.process.wait(timeout=5)
        except subprocess.TimeoutExpired:
            self.process.kill()
            self.process.wait()
        if self._reader is not None:
            self._reader.join(timeout=5)
        return self.samples()


class AudioRig:
    """``with AudioRig() as rig:`` a private PulseAudio with ``kille_mic`` and ``kille_speaker``."""

    def __init__(self, root: str | Path | None = None, start_timeout_s: float = 10.0):
        self._own_root = root is None
        self.root = Path(root) if root is not None else Path(tempfile.mkdtemp(prefix="kille-pa-"))
        self.start_timeout_s = start_timeout_s
        self.socket = self.root / "runtime" / "native"
        self.log = self.root / "pulseaudio.log"
        self.env: dict[str, str] = {}
        self._daemon: subprocess.Popen | None = None
        self._loopbacks: list[str] = []

    # -- life --------------------------------------------------------------------------

    def __enter__(self) -> "AudioRig":
        missing = missing_tools()
        if missing:
            raise RigError(f"{', '.join(missing)} not found, and {MISSING}.")
        runtime, state, home = self.root / "runtime", self.root / "state", self.root / "home"
        for folder in (runtime, state, home):
            folder.mkdir(parents=True, exist_ok=True)
        os.chmod(runtime, 0o700)
        script = self.root / "default.pa"
        script.write_text(
            f"load-module module-native-protocol-unix socket={self.socket} auth-anonymous=1\n"
            # The microphone at 16 kHz mono, as the fixtures are: what is played into it
            # reaches the recogniser unresampled, as a USB headset at 16 kHz would.
            "load-module module-null-sink sink_name=kille_mic rate=16000 channels=1 "
            "sink_properties=device.description=kille-mic\n"
            "load-module module-null-sink sink_name=kille_speaker "
            "sink_properties=device.description=kille-speaker\n"
            "set-default-sink kille_speaker\n"
            "set-default-source kille_mic.monitor\n")
        client_conf = self.root / "client.conf"
        client_conf.write_text("autospawn = no\n")
        private = {"HOME": str(home), "XDG_RUNTIME_DIR": str(runtime),
                   "XDG_CONFIG_HOME": str(home / ".config"),
                   "PULSE_RUNTIME_PATH": str(runtime), "PULSE_STATE_PATH": str(state),
                   "PULSE_COOKIE": str(self.root / "cookie"),
                   "PULSE_CLIENTCONFIG": str(client_conf)}
        daemon_env = {**os.environ, **private}
        daemon_env.pop("PULSE_SERVER", None)
        # Clients keep their own HOME (models, caches) and only learn where the server is;
        # client.conf's "autospawn = no" stops them from starting a daemon of their own.
        self.env = {"PULSE_SERVER": f"unix:{self.socket}", "PULSE_COOKIE": private["PULSE_COOKIE"],
                    "PULSE_CLIENTCONFIG": str(client_conf)}
        with open(self.log, "wb") as log:
            self._daemon = subprocess.Popen(
                ["pulseaudio", "--daemonize=no", "--exit-idle-time=-1", "--disallow-exit",
                 "--system=false", "--use-pid-file=no", "--disable-shm=yes", "-n",
                 "-F", str(script), "--log-level=notice"],
                stdin=subprocess.DEVNULL, stdout=log, stderr=subprocess.STDOUT,
                env=daemon_env, cwd=self.root)
        try:
            self._wait_ready()
        except BaseException:
            self.__exit__(None, None, None)
            raise
        return self

    def _wait_ready(self) -> None:
        deadline = time.monotonic() + self.start_timeout_s
        while time.monotonic() < deadline:
            if self._daemon.poll() is not None:
                raise RigError(f"pulseaudio exited with status {self._daemon.returncode}: "
                               f"{self.log.read_text(errors='replace').strip()[-600:]}")
            if self.socket.exists():
                done = subprocess.run(["pactl", "info"], env=self.client_env(),
                                      capture_output=True, text=True, timeout=5)
                if done.returncode == 0 and "kille_speaker" in done.stdout:
                    return
            time.sleep(0.05)
        raise RigError(f"pulseaudio did not answer within {self.start_timeout_s} s")

    def __exit__(self, *exc) -> None:
        daemon, self._daemon = self._daemon, None
        if daemon is not None and daemon.poll() is None:
            daemon.terminate()
            try:
                daemon.wait(timeout=5)
            except subprocess.TimeoutExpired:
                daemon.kill()
                daemon.wait()
        if self._own_root:
            shutil.rmtree(self.root, ignore_errors=True)

    # -- clients -----------------------------------------------------------------------

    def client_env(self, base: dict[str, str] | None = None) -> dict[str, str]:
        """An environment for a child process that should use this rig (and nothing else)."""
        return {**(os.environ if base is None else base), **self.env}

    def apply(self, monkeypatch) -> None:
        """Point this test process's own clients at the rig (undone by monkeypatch)."""
        for key, value in self.env.items():
            monkeypatch.setenv(key, value)

    def pactl(self, *args: str) -> str:
        done = subprocess.run(["pactl", *args], env=self.client_env(), capture_output=True,
                              text=True, timeout=10)
        if done.returncode != 0:
            raise RigError(f"pactl {' '.join(args)}: {done.stderr.strip()}")
        return done.stdout

    def play(self, wav: str | Path, device: str = "kille_mic") -> float:
        """Play a WAV into ``device`` (by default: say it into the microphone), blocking.

        Returns time.monotonic() when paplay finished, i.e. when the last sample had been
        handed to the server (paplay drains before it exits).
        """
        subprocess.run(["paplay", f"--device={device}", str(wav)], env=self.client_env(),
                       check=True, timeout=60)
        return time.monotonic()

    def record(self, source: str = "kille_speaker.monitor") -> Recording:
        """Start recording ``source``; ``stop()`` returns the float samples at 16 kHz."""
        process = subprocess.Popen(
            ["parec", f"--device={source}", "--raw", "--format=s16le", f"--rate={RECORD_RATE}",
             "--channels=1", "--latency-msec=20"],
            stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, env=self.client_env())
        recording = Recording(process)
        recording._reader = threading.Thread(target=recording._read, daemon=True)
        recording._reader.start()
        return recording

    @contextmanager
    def room(self, latency_msec: int = 30) -> Iterator[None]:
        """While inside: whatever the speaker plays, the microphone hears too."""
        module = self.pactl("load-module", "module-loopback", "source=kille_speaker.monitor",
                            "sink=kille_mic", f"latency_msec={latency_msec}").strip()
        try:
            yield
        finally:
            self.pactl("unload-module", module)


def sound_spans(samples: np.ndarray, rate: int = RECORD_RATE, frame_ms: int = 20,
                threshold_dbfs: float = -45.0, gap_s: float = 0.5) -> list[tuple[float, float]]:
    """Where a recording is not silent: (start, end) seconds, gaps shorter than gap_s merged.

    The null sink's monitor is digital silence between sounds, so a fixed threshold is
    enough here (this is not the endpointer, which has to work on real rooms).
    """
    frame = rate * frame_ms // 1000
    n = len(samples) // frame
    if n == 0:
        return []
    frames = samples[:n * frame].reshape(n, frame).astype(np.float64)
    loud = 10 * np.log10(np.mean(frames ** 2, axis=1) + 1e-12) > threshold_dbfs
    spans: list[list[float]] = []
    for i in np.flatnonzero(loud):
        start, end = i * frame / rate, (i + 1) * frame / rate
        if spans and start - spans[-1][1] < gap_s:
            spans[-1][1] = end
        else:
            spans.append([start, end])
    return [(a, b) for a, b in spans]
