"""``kille-voice bench live``: end of the tutor's speech to the reply's first sound, on devices.

A private PulseAudio (``kille_voice.audio.rig``) gives a virtual microphone and a virtual
loudspeaker. ``kille-voice run --speak speakers`` is started on it as a subprocess, exactly
as a tutor starts it (voice activity, or push-to-talk through a pseudo-terminal), with a
scratch database holding N learned objects and a recorded camera frame of a book in view.
A clip of "do you know what this is" (the fixture as it is, as ``transcribe`` reads it) is played into
the microphone with ``paplay``; both monitors are recorded with ``parec``. The figure for one turn is the
time to the first sample of the reply on the loudspeaker from:
- voice activity: the clip's last sound on the microphone's monitor; the endpointer's
  closing silence (``EndpointerSettings.end_silence_ms``) is part of the figure and is
  reported beside it;
- push-to-talk: the key's release. The tutor taps space, the clip plays, space is tapped
  again when ``paplay`` has ended (the clip's own trailing silence after the voice). Tried
  and dropped: clips cut 50 ms or 0.3 s after their voice, which the recogniser refused
  more often than the file (its confidence sits near the refusal line for these), so
  turns measured a "say it again" instead of the answer.

Also reported per turn: when the reply line was printed (read from the run's output as it
came), which splits the figure into "hearing and deciding" and "starting to speak".

Clock error: ``parec``'s first sample time is estimated from when its first bytes arrive
(20 ms latency asked for); the two recordings share that error for the VAD figure, and the
push-to-talk figure compares it with the clock of the tap; a few tens of milliseconds.
"""

from __future__ import annotations

import os
import pty
import re
import select
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from kille_voice.audio.capture import EndpointerSettings
from kille_voice.audio.rig import RECORD_RATE, AudioRig, sound_spans
from kille_voice.audio.wavio import read_wav_native
from kille_voice.bench.turn import fixture_wav, object_names
from kille_voice.errors import KilleError
from kille_voice.frames import write_frame
from kille_voice.knowledge.store import KnowledgeStore
from kille_voice.perception.pipeline import Perceiver
from kille_voice.sources.synthetic import SceneObject, render_scene

MODES = ("vad", "ptt")


def kille_command() -> list[str]:
    """How to start kille-voice as a child: the console script beside this Python."""
    script = Path(sys.executable).with_name("kille-voice")
    return [str(script)] if script.exists() else [sys.executable, "-m", "kille_voice"]


class LiveRun:
    """``kille-voice run`` as a subprocess on a rig, its output read line by line as it comes.

    ``tty=True`` gives it a pseudo-terminal for standard input and output, so ``run`` sees
    a terminal: push-to-talk with the space key (``write(" ")``).
    """

    def __init__(self, rig, db: Path, camera: Path, *flags: str, tty: bool = False,
                 engine: str = "sphinx"):
        args = [*kille_command(), "run", "--no-web", "--db", str(db),
                "--camera", f"recorded:{camera}", "--engine", engine, *flags]
        env = rig.client_env()
        env["PYTHONUNBUFFERED"] = "1"
        self.tty = tty
        self.lines: list[tuple[float, str]] = []     # (time.monotonic() read, line)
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

    def __enter__(self) -> "LiveRun":
        return self

    def __exit__(self, *exc) -> None:
        self.finish()

    def write(self, data: str) -> None:
        if self.tty:
            os.write(self.fd, data.encode())
        else:
            self.process.stdin.write(data.encode())
            self.process.stdin.flush()

    def pump(self, timeout: float) -> None:
        """Read what the run printed within ``timeout`` seconds."""
        if self.fd < 0:
            return
        ready, _, _ = select.select([self.fd], [], [], timeout)
        if not ready:
            return
        try:
            data = os.read(self.fd, 65536)
        except OSError:          # the pty's other side closed
            data = b""
        if not data:
            if self.process.poll() is None:
                time.sleep(0.05)
            return
        now = time.monotonic()
        self._buffer += data
        *complete, self._buffer = self._buffer.split(b"\n")
        for raw in complete:
            text = re.sub(r"\x1b\[[0-9;?]*[A-Za-z]", "", raw.decode("utf-8", "replace"))
            self.lines.append((now, text.rstrip("\r")))

    def wait_for(self, pattern: str, after: int = 0, timeout: float = 30.0) -> int:
        """Index of the first line from ``after`` on that matches; KilleError on timeout."""
        deadline = time.monotonic() + timeout
        regex = re.compile(pattern)
        checked = after
        while True:
            for i in range(checked, len(self.lines)):
                if regex.search(self.lines[i][1]):
                    return i
            checked = len(self.lines)
            if time.monotonic() > deadline or self.process.poll() is not None:
                self.pump(0.2)
                for i in range(checked, len(self.lines)):
                    if regex.search(self.lines[i][1]):
                        return i
                raise KilleError(f"kille-voice run printed no line matching {pattern!r} "
                                 f"within {timeout:.0f} s; it printed:\n" + "\n".join(self.text()))
            self.pump(0.05)

    def settle(self, quiet_s: float = 0.5) -> None:
        """Read until nothing was printed for ``quiet_s`` (the turn's replies are all out)."""
        last = len(self.lines)
        deadline = time.monotonic() + quiet_s
        while time.monotonic() < deadline:
            self.pump(0.05)
            if len(self.lines) != last:
                last, deadline = len(self.lines), time.monotonic() + quiet_s

    def finish(self, timeout: float = 20.0) -> int:
        if self.fd < 0:
            return self.process.returncode
        try:
            self.write("quit\r" if self.tty else "quit\n")
        except OSError:
            pass
        deadline = time.monotonic() + timeout
        while self.process.poll() is None and time.monotonic() < deadline:
            self.pump(0.1)
        if self.process.poll() is None:
            self.process.kill()
        code = self.process.wait()
        self.pump(0)
        if self.tty:
            os.close(self.fd)
        elif self.process.stdin is not None:
            self.process.stdin.close()
        if not self.tty:
            self.process.stdout.close()
        self.fd = -1
        return code

    def text(self) -> list[str]:
        return [t for _, t in self.lines]


def heard_and_replies(lines: list[str]) -> list[tuple[str, str]]:
    """("you", text) and ("kille", text) in order, from run's printed transcript."""
    out = []
    for line in lines:
        line = line.strip()
        if m := re.match(r"you \(microphone\): (.*)$", line):
            out.append(("you", m.group(1)))
        elif m := re.match(r"kille: (.*)$", line):
            out.append(("kille", m.group(1)))
    return out


def wait_until_quiet(recording, quiet_s: float = 0.5, timeout: float = 20.0,
                     since: float = 0.0) -> None:
    """Wait until the recorded loudspeaker has been silent for ``quiet_s`` seconds.

    ``since``: when a sound is known to have started (a reply's first sound, from
    ``_first_sound_after``); the quiet is counted from then on only. Without it a reply
    whose onset the whole recording's 20 ms frames did not yet show as loud counted as
    quiet since the reply before, and the tutor's next clip was played over the agent's
    reply (heard by nobody: the microphone is muted then), 1 run in 8 at load 8-10.
    """
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        samples = recording.samples()
        first = max(0, int((since - recording.started) * RECORD_RATE)) if since else 0
        spans = sound_spans(samples[first:])
        heard_until = max(since, recording.started + first / RECORD_RATE
                          + (spans[-1][1] if spans else 0.0))
        recorded_until = recording.started + len(samples) / RECORD_RATE
        if recording.started and recorded_until - heard_until >= quiet_s:
            return
        time.sleep(0.1)


@dataclass(frozen=True)
class LiveBenchSettings:
    objects: tuple[int, ...] = (10, 100)
    turns: int = 8
    modes: tuple[str, ...] = MODES
    wav: str | None = None

    def __post_init__(self) -> None:
        if not self.objects or any(not 1 <= n <= 500 for n in self.objects):
            raise ValueError("objects must be between 1 and 500")
        if not 1 <= self.turns <= 200:
            raise ValueError("turns must be between 1 and 200")
        if not self.modes or any(m not in MODES for m in self.modes):
            raise ValueError(f"modes must be some of {MODES}")


def _learned_db(path: Path, count: int) -> int:
    """A database with ``count`` learned objects (rendered and perceived, as bench turn)."""

    perceiver = Perceiver()
    with KnowledgeStore(path) as store:
        for i, name in enumerate(object_names(count)):
            view = perceiver.perceive(render_scene([SceneObject(name)], seed=i))
            try:
                store.learn(name, view.focus_features(), {"bench": True})
            except KilleError:
                continue                 # a texture too plain to learn: fewer objects
        return len(store.objects())


def _book_camera(folder: Path) -> Path:

    prefix = folder / "camera" / "book"
    prefix.parent.mkdir(parents=True, exist_ok=True)
    write_frame(render_scene([SceneObject("book", (30.0, 0.0, 860.0), yaw_deg=10.0)], seed=999),
                prefix)
    return prefix


def _percentile(values: list[float], q: float) -> float:
    return float(np.percentile(values, q)) if values else float("nan")


def _first_sound_after(recording, since: float, timeout: float = 15.0) -> float | None:
    """time.monotonic() of the first sound on ``recording`` after ``since``; None if none."""

    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        start = max(0, int((since - recording.started) * RECORD_RATE))
        spans = sound_spans(recording.samples()[start:], gap_s=0.3)
        if spans:
            return recording.started + start / RECORD_RATE + spans[0][0]
        time.sleep(0.05)
    return None


def _last_sound_before(recording, until: float, window_s: float = 5.0) -> float | None:
    """time.monotonic() of the end of the last sound on ``recording`` before ``until``."""

    end = int((until - recording.started) * RECORD_RATE)
    start = max(0, end - int(window_s * RECORD_RATE))
    spans = sound_spans(recording.samples()[start:end], gap_s=0.3)
    return recording.started + start / RECORD_RATE + spans[-1][1] if spans else None


def measure_session(rig, db: Path, camera: Path, clip: Path, mode: str, turns: int,
                    warmup: int = 1) -> dict:
    """One ``run`` session: ``turns`` spoken turns, each timed end of speech -> reply sound.

    Both ends are read off recordings of the two monitors, made the same way (parec), so
    their clock offsets cancel: the end of speech is the last sound on the microphone's
    monitor, the reply's start the first sound on the loudspeaker's monitor after it.
    ``warmup`` turns first are not counted (the first turn also waits for the camera).
    """
    speaker, microphone = rig.record(), rig.record("kille_mic.monitor")
    latencies, printed, missed, heard = [], [], 0, []
    replied = 0.0                             # the last reply's first sound
    try:
        with LiveRun(rig, db, camera, "--listen", mode, "--speak", "speakers",
                     tty=(mode == "ptt")) as run:
            run.wait_for(r"^kille: ", timeout=60)
            for turn in range(warmup + turns):
                counted = turn >= warmup
                run.settle(0.3)
                wait_until_quiet(speaker, since=replied)
                time.sleep(0.3)               # the run's own mute after a reply
                after = len(run.lines)
                if mode == "ptt":
                    run.write(" ")
                    run.wait_for(r"\[listening", after, timeout=5)
                played = rig.play(clip)
                if mode == "ptt":
                    run.write(" ")
                    released = time.monotonic()
                try:
                    you = run.wait_for(r"^you \(microphone\): ", after, timeout=20)
                    reply = run.wait_for(r"^kille: ", you, timeout=20)
                except KilleError:
                    missed += counted
                    continue
                time.sleep(0.1)               # the last microphone samples reach parec
                end_of_speech = (released if mode == "ptt"
                                 else _last_sound_before(microphone, time.monotonic()))
                sounded = _first_sound_after(speaker, end_of_speech or played)
                replied = sounded or replied
                if not counted:
                    continue
                heard.append(run.lines[you][1].split(": ", 1)[1])
                if end_of_speech is None or sounded is None:
                    missed += 1
                    continue
                printed.append((run.lines[reply][0] - end_of_speech) * 1000.0)
                latencies.append((sounded - end_of_speech) * 1000.0)
    finally:
        speaker.stop()
        microphone.stop()
    return {"latencies": latencies, "printed": printed, "missed": missed, "heard": heard}


def run_live_bench(settings: LiveBenchSettings = LiveBenchSettings(),
                   progress=lambda text: None) -> dict:

    # "do you know what this is" rather than bench turn's "what is this": its clean fixture
    # is accepted far above the refusal line (0.96), "what is this" (0.81) was refused on
    # some device turns, which then timed a "say it again".
    wav, label = fixture_wav(settings.wav, text="do you know what this is")
    rows = []
    load_before = os.getloadavg()[0]
    with tempfile.TemporaryDirectory(prefix="kille-bench-live-") as scratch:
        folder = Path(scratch)
        clip = Path(wav)
        clip_seconds = _clip_seconds(clip)
        camera = _book_camera(folder)
        with AudioRig(folder / "pa") as rig:
            for count in settings.objects:
                template = folder / f"objects-{count}.sqlite3"
                progress(f"learning {count} objects")
                learned = _learned_db(template, count)
                for mode in settings.modes:
                    db = folder / f"run-{count}-{mode}.sqlite3"
                    shutil.copyfile(template, db)
                    progress(f"{mode} with {learned} objects: {settings.turns} turns")
                    got = measure_session(rig, db, camera, clip, mode, settings.turns)
                    lat, printed = got["latencies"], got["printed"]
                    rows.append({
                        "mode": mode, "objects": learned, "turns": settings.turns,
                        "measured": len(lat), "missed": got["missed"],
                        "p50_ms": round(statistics.median(lat), 1) if lat else None,
                        "p95_ms": round(_percentile(lat, 95), 1) if lat else None,
                        "max_ms": round(max(lat), 1) if lat else None,
                        # The reply's line printed: hearing and deciding; the rest is the
                        # speaker starting (pyttsx3 -> espeak -> aplay -> PulseAudio).
                        "printed_p50_ms": round(statistics.median(printed), 1) if printed else None,
                        # Turns answered sooner than the closing silence lasts: the
                        # endpointer ended them on a sure, final sentence (live.prehear).
                        "under_end_silence": sum(
                            bool(ms < EndpointerSettings().end_silence_ms) for ms in lat)
                        if mode == "vad" else None,
                        "heard": max(set(got["heard"]), key=got["heard"].count)
                        if got["heard"] else "",
                    })
    # The machine's load, since the figures move with it (2 shared cores here).
    load = {"before": round(load_before, 2), "after": round(os.getloadavg()[0], 2)}
    return {"wav": label, "clip_seconds": round(clip_seconds, 3), "load_average_1min": load,
            "clock_starts_at": {"vad": "the last sound of the clip on the microphone's monitor",
                                "ptt": "the key's release (after the clip, with its trailing silence)"},
            "vad_end_silence_ms": EndpointerSettings().end_silence_ms,
            "vad_settle_silence_ms": EndpointerSettings().settle_silence_ms,
            "goal_p50_ms": {"vad": 600, "ptt": 300}, "rows": rows}


def _clip_seconds(clip: Path) -> float:

    samples, rate = read_wav_native(clip)
    return len(samples) / rate


def format_report(report: dict) -> str:
    lines = [f"End of speech -> first sound of the reply on the loudspeaker ({report['wav']}; "
             f"virtual PulseAudio devices, kille-voice run --speak speakers)",
             f"{'mode':5} {'objects':>7} {'n':>3} {'p50 ms':>8} {'p95 ms':>8} {'max ms':>8} "
             f"{'printed p50':>11}  heard"]
    for row in report["rows"]:
        def ms(value):
            return f"{value:8.0f}" if value is not None else f"{'-':>8}"
        lines.append(f"{row['mode']:5} {row['objects']:7d} {row['measured']:3d} {ms(row['p50_ms'])} "
                     f"{ms(row['p95_ms'])} {ms(row['max_ms'])} {ms(row['printed_p50_ms']):>11}  "
                     f"{row['heard']!r}" + (f" ({row['missed']} missed)" if row["missed"] else ""))
    early = [f"{row['under_end_silence']} of {row['measured']} at {row['objects']} objects"
             for row in report["rows"] if row.get("under_end_silence") is not None]
    lines.append(f"VAD figures include the endpointer's closing silence: "
                 f"{report['vad_settle_silence_ms']} ms when the decode in advance (made after "
                 f"that much of it) is a sure sentence that cannot go on, else "
                 f"{report['vad_end_silence_ms']} ms; answered before "
                 f"{report['vad_end_silence_ms']} ms: " + (", ".join(early) or "-") + ". "
                 "Push-to-talk has none. Goals: p50 < 600 ms (VAD), < 300 ms (PTT).")
    load = report.get("load_average_1min")
    if load:
        lines.append(f"Load average (1 min): {load['before']} before, {load['after']} after.")
    return "\n".join(lines)


