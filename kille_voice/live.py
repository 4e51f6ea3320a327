"""``kille-voice run``: the live agent in one command.

Threads, and why each exists:
- the dialogue thread (the caller's) takes one input at a time from ``inputs`` (typed lines,
  endpointed speech, text posted to the web view) and hands it to the ``Agent``;
- the camera thread reads frames, perceives and recognises them and gives the agent the
  finished ``SceneView`` (``Agent.set_view``), so SIFT and matching never hold up listening;
  it also draws the annotated frame for the live view, and reconnects a lost camera;
- the listening thread turns microphone blocks into utterances (voice activity or
  push-to-talk) and queues them;
- the typing thread reads lines (or, on a terminal with a microphone, keys: space is
  push-to-talk, anything else is typed);
- the web server's threads serve the page and the event stream.

Every heard utterance, recognition and reply goes to one ``LiveHub`` as a JSON event; the
web page and any other local program read the same stream.

A machine without microphone, Kinect or speakers gets one notice for each and a fallback:
typing, the best camera found, printed replies. When nobody is there to type (standard input
is not a terminal and ends, or nothing arrives for a while), a short scripted demo runs on
rendered scenes with a scratch database, so the command finishes by itself.
"""

from __future__ import annotations

import os
import queue
import sys
import tempfile
import threading
import time
from contextlib import ExitStack
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable, TextIO

from kille_voice.errors import AudioError, KilleError
from kille_voice.events import stage_events
from kille_voice.messages import Event, Stage, SystemTurn, Utterance

CAMERA_FALLBACKS = ("kinect", "webcam", "synthetic")
LISTEN_MODES = ("auto", "vad", "ptt")
DEMO_MODES = ("auto", "always", "never")
QUIT_WORDS = {"quit", "exit", "/quit"}


@dataclass(frozen=True)
class RunSettings:
    """What ``kille-voice run`` was asked to do."""

    camera: str | None = None        # None: the best source found (kinect, webcam, synthetic)
    engine: str = "auto"
    db: Path | None = None
    speech: bool = True              # False: replies are printed, never spoken
    listen: str = "auto"             # "vad", "ptt" (push-to-talk), "auto": ptt on a terminal
    web: bool = True
    port: int = 8765                 # live view port; 0 = any free port
    demo: str = "auto"               # "auto": when nobody types; "always"; "never"
    idle_demo_s: float = 60.0        # "auto" on a terminal: nothing typed for this long
    camera_fps: float = 3.0
    retry_s: float = 2.0             # wait between camera reconnection attempts

    def __post_init__(self) -> None:
        if self.listen not in LISTEN_MODES:
            raise ValueError(f"listen must be one of {LISTEN_MODES}")
        if self.demo not in DEMO_MODES:
            raise ValueError(f"demo must be one of {DEMO_MODES}")
        if not 0 <= self.port <= 65535:
            raise ValueError("port must be between 0 and 65535")
        if not 0.1 <= self.camera_fps <= 60:
            raise ValueError("camera_fps must be between 0.1 and 60")
        if self.idle_demo_s <= 0 or self.retry_s <= 0:
            raise ValueError("idle_demo_s and retry_s must be positive")


@dataclass(frozen=True)
class Heard:
    """One item on the dialogue thread's input queue."""

    kind: str                        # "text", "audio", "eof"
    text: str = ""
    pcm16k: Any = None
    source: str = "typed"            # "typed", "web", "microphone", "demo"
    end_of_speech: float = 0.0       # time.monotonic() when the tutor stopped talking


# ------------------------------------------------------------------------- the camera

class CameraWorker:
    """Reads, perceives, recognises and publishes frames on its own thread.

    A source that raises, or (for live devices) delivers nothing for ``lost_after_s``, is
    lost: the tutor is told once, the view is emptied, and the source is reopened every
    ``retry_s`` until it answers again. A recording that ends keeps its last view.
    """

    def __init__(self, spec: str, agent, hub, notice: Callable[[str], None],
                 on_turns: Callable[[list[SystemTurn]], None], fps: float = 3.0,
                 retry_s: float = 2.0, lost_after_s: float = 3.0, open_source=None):
        from kille_voice.perception.pipeline import Perceiver

        self.spec = spec
        self.agent = agent
        self.hub = hub
        self.notice = notice
        self.on_turns = on_turns
        self.period = 1.0 / fps
        self.retry_s = retry_s
        self.lost_after_s = lost_after_s
        self.live_device = spec.split(":")[0] in ("kinect", "webcam")
        self.perceiver = Perceiver()
        self._open_source = open_source
        self._stop = threading.Event()
        # Set while the dialogue handles a turn: on 2 cores, SIFT on the next frame would
        # take CPU from the recogniser exactly when the tutor is waiting for the answer.
        self.turn_in_progress = threading.Event()
        self._thread: threading.Thread | None = None
        self.frames = 0
        self.lost = False
        self.ended = False
        self.error: str | None = None

    def start(self) -> "CameraWorker":
        self._thread = threading.Thread(target=self._run, name="kille-camera", daemon=True)
        self._thread.start()
        return self

    def stop(self) -> None:
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout=10)

    def _open(self):
        if self._open_source is not None:
            return self._open_source(self.spec)
        from kille_voice.sources import open_source

        return open_source(self.spec)

    def _run(self) -> None:
        while not self._stop.is_set():
            try:
                with self._open() as source:
                    if self.lost:
                        self.lost = False
                        self.notice(f"The camera ({source.name}) is back.")
                    self._frames_from(source)
            except KilleError as exc:
                self._lose(str(exc))
            except Exception as exc:        # a driver's own exception: still just "lost"
                self._lose(f"{type(exc).__name__}: {exc}")
            if self.ended or self._stop.is_set():
                return
            self._stop.wait(self.retry_s)

    def _frames_from(self, source) -> None:
        quiet_since = time.monotonic()
        while not self._stop.is_set():
            started = time.monotonic()
            frame = source.read()
            if frame is None:
                if not self.live_device:
                    self.ended = True
                    self.notice("The recording has ended; I keep its last picture in view.")
                    return
                if time.monotonic() - quiet_since > self.lost_after_s:
                    raise KilleError(f"{source.name} has sent no frame for "
                                     f"{self.lost_after_s:.0f} seconds")
                self._stop.wait(0.05)
                continue
            quiet_since = time.monotonic()
            while self.turn_in_progress.is_set() and not self._stop.is_set():
                self._stop.wait(0.02)
            self.process(frame)
            self._stop.wait(max(0.0, self.period - (time.monotonic() - started)))

    def process(self, frame) -> None:
        """Perceive one frame, recognise its regions, give it to the agent and the page."""
        view = self.perceiver.perceive(frame)
        seen = self.agent.recognize(view)
        publish_view(self.hub, view, [s.recognition for s in seen])
        self.frames += 1
        turns = self.agent.set_view(view)
        if turns:
            self.on_turns(turns)

    def _lose(self, reason: str) -> None:
        self.error = reason
        if self._stop.is_set():
            return                  # shutting down: not a lost camera
        if not self.lost:
            self.lost = True
            self.agent.show_nothing()
            self.notice(f"I lost the camera ({reason.rstrip('.')}); I keep listening and "
                        "try to reconnect.")


def publish_view(hub, view, recognitions) -> None:
    """The annotated frame and the recognition of each region, onto the live stream."""
    from kille_voice.web.annotate import annotate, to_jpeg

    image = annotate(view.frame, view.regions, view.features, recognitions)
    hub.set_frame(to_jpeg(image), {"regions": len(view.regions)})
    regions = []
    for region, features, recognition in zip(view.regions, view.features, recognitions):
        entry = {"bbox": [int(v) for v in region.bbox], "keypoints": len(features),
                 "centroid_mm": [round(float(v), 1) for v in region.centroid_mm]}
        if recognition is not None:
            entry.update(recognition.to_dict())
        else:
            entry.update({"ranked": [], "verdict": "unknown"})
        regions.append(entry)
    hub.publish(Event(Stage.PERCEPTION, "recognition", {"regions": regions}, time.time()))


# ------------------------------------------------------------------------- input threads

def read_lines(stream: TextIO, inputs: queue.Queue, stop: threading.Event) -> None:
    """Typed lines onto the queue; an "eof" item when the stream ends."""
    while not stop.is_set():
        try:
            line = stream.readline()
        except (OSError, ValueError, AttributeError):   # closed, or no stdin at all (None)
            line = ""
        if not line:
            inputs.put(Heard("eof"))
            return
        text = line.strip()
        if text:
            inputs.put(Heard("text", text=text, source="typed"))


def listen(audio_input, inputs: queue.Queue, stop: threading.Event, mode: str = "vad",
           ptt=None, muted: Callable[[], bool] = lambda: False,
           notice: Callable[[str], None] = lambda text: None,
           on_listening: Callable[[bool], None] = lambda active: None) -> None:
    """Microphone blocks -> utterances (voice activity, or push-to-talk) onto the queue.

    A device that fails mid-session ends listening with a notice; typing goes on.
    ``on_listening`` hears when an utterance starts and ends (the page shows it).
    """
    from kille_voice.audio.capture import PushToTalkRecorder, VoiceActivityEndpointer

    vad = VoiceActivityEndpointer(audio_input.rate)
    recorder = PushToTalkRecorder(audio_input.rate, ptt) if mode == "ptt" else None
    hearing = False
    while not stop.is_set():
        try:
            block = audio_input.read(0.1)
        except Exception as exc:          # PortAudio's own errors, an unplugged headset
            notice(f"The microphone stopped working ({str(exc).rstrip('.') or type(exc).__name__}); "
                   "type your sentences instead.")
            return
        if block is None:
            if getattr(audio_input, "finished", False):
                break
            continue
        if muted():
            continue             # our own voice from the speakers is not the tutor
        segments = recorder.feed(block, time.monotonic()) if recorder else vad.feed(block)
        active = recorder.ptt.talking if recorder else vad.in_speech
        if active != hearing:
            hearing = active
            on_listening(active)
        for segment in segments:
            inputs.put(Heard("audio", pcm16k=segment.pcm16k(), source="microphone",
                             end_of_speech=time.monotonic()))
    if recorder is None:
        for segment in vad.flush():
            inputs.put(Heard("audio", pcm16k=segment.pcm16k(), source="microphone",
                             end_of_speech=time.monotonic()))


class TerminalKeys:
    """A terminal in cbreak mode: space on an empty line is push-to-talk, the rest is typing.

    Terminals report presses (and auto-repeat), not releases; ``PushToTalk`` makes "hold"
    and "tap to toggle" out of them. Restores the terminal on exit.
    """

    def __init__(self, stream: TextIO, inputs: queue.Queue, ptt, echo: TextIO):
        self.stream = stream
        self.inputs = inputs
        self.ptt = ptt
        self.echo = echo
        self.buffer = ""
        self._saved = None

    def __enter__(self) -> "TerminalKeys":
        import termios
        import tty

        fd = self.stream.fileno()
        self._saved = termios.tcgetattr(fd)
        tty.setcbreak(fd)
        return self

    def __exit__(self, *exc) -> None:
        import termios

        if self._saved is not None:
            termios.tcsetattr(self.stream.fileno(), termios.TCSADRAIN, self._saved)

    def key(self, char: str, t: float) -> None:
        """One key press (the unit tests feed these directly)."""
        if char == " " and not self.buffer:
            was = self.ptt.talking
            self.ptt.press(t)
            if self.ptt.talking != was:
                self.echo.write("[listening…]\n" if self.ptt.talking else "[done]\n")
                self.echo.flush()
        elif char in ("\r", "\n"):
            text, self.buffer = self.buffer.strip(), ""
            self.echo.write("\n")
            if text:
                self.inputs.put(Heard("text", text=text, source="typed"))
        elif char in ("\x7f", "\b"):
            if self.buffer:
                self.buffer = self.buffer[:-1]
                self.echo.write("\b \b")
        elif char == "\x04":                       # Ctrl-D on an empty line: end
            if not self.buffer:
                self.inputs.put(Heard("eof"))
        elif char.isprintable():
            self.buffer += char
            self.echo.write(char)
        self.echo.flush()

    def run(self, stop: threading.Event) -> None:
        import select

        fd = self.stream.fileno()
        while not stop.is_set():
            ready, _, _ = select.select([fd], [], [], 0.1)
            if not ready:
                continue
            data = os.read(fd, 64).decode("utf-8", "replace")
            if not data:
                self.inputs.put(Heard("eof"))
                return
            for char in data:
                self.key(char, time.monotonic())


# ------------------------------------------------------------------------- the session

class LiveSession:
    """One run of the live agent; ``run()`` returns the exit status.

    Everything that stands for hardware can be handed in (tests, benchmarks): ``audio_input``
    (an ``AudioInput`` such as ``WavPlayback``; None: the microphone, if any), ``speaker``
    (a tts Speaker; None: pyttsx3 if there are speakers), ``stdin``/``out``.
    """

    def __init__(self, settings: RunSettings = RunSettings(), *, audio_input=None,
                 speaker=None, stdin: TextIO | None = None, out: TextIO | None = None,
                 hub=None, engine=None, open_source=None):
        self.settings = settings
        self.out = out if out is not None else sys.stdout
        self.stdin = stdin if stdin is not None else sys.stdin
        from kille_voice.web.hub import LiveHub

        self.hub = hub if hub is not None else LiveHub()
        self.inputs: queue.Queue[Heard] = queue.Queue()
        self.stop = threading.Event()
        self.audio_input = audio_input
        self.speaker = speaker
        self.engine = engine
        self.open_source = open_source
        self.web_url: str | None = None
        self.camera: CameraWorker | None = None
        self.agent = None
        self.turn_latencies_ms: list[float] = []
        self._stack = ExitStack()
        self._threads: list[threading.Thread] = []
        self._revision = None
        self._mute_until = 0.0
        self._loudspeaker = False
        self._speaker_opened: Any = False
        self._said: set[str] = set()
        self._print_lock = threading.Lock()
        self._audio = None

    # -- output ---------------------------------------------------------------------------

    def say_line(self, text: str) -> None:
        with self._print_lock:
            print(text, file=self.out, flush=True)

    def notice(self, text: str) -> None:
        """A notice, printed once per session and put on the stream."""
        if text in self._said:
            return
        self._said.add(text)
        self.say_line(f"[{text}]")
        self.hub.notice(text)

    def status(self, **values) -> None:
        self.hub.publish(Event(Stage.DIALOGUE, "status", values, time.time()))

    def reply(self, turns: list[SystemTurn], latency_ms: float | None = None) -> None:
        for turn in turns:
            self.say_line(f"kille: {turn.text}")
            payload = turn.to_dict()
            if latency_ms is not None:
                payload["latency_ms"] = round(latency_ms, 1)
            self.hub.publish(Event(Stage.DIALOGUE, "reply", payload, time.time()))
            self.speak(turn.text)
            if self._loudspeaker:
                # While the reply plays, the microphone would hear it: ~14 characters a second.
                self._mute_until = time.monotonic() + len(turn.text) / 14.0
        self.publish_knowledge()

    def speak(self, text: str) -> None:
        """Speak a reply (already printed); a speaker that fails is dropped with a notice."""
        speaker = self._open_speaker()
        if speaker is None:
            return
        try:
            with stage_events(self.hub, Stage.TTS, text=text, speaker=speaker.name):
                speaker.say(text)
        except KilleError as exc:
            self._speaker_opened = None
            self._loudspeaker = False
            self.notice(f"I cannot speak any more ({str(exc).rstrip('.')}); my replies are "
                        "printed only.")

    def publish_knowledge(self, force: bool = False) -> None:
        store = self.agent.store
        if not force and store.revision == self._revision:
            return
        self._revision = store.revision
        objects = [{"name": o.name, "samples": o.samples} for o in store.objects()]
        relation_samples = [{"relation": r.relation, "target": r.target, "landmark": r.landmark,
                             "vector": [float(v) for v in r.vector]}
                            for r in store.relation_samples()]
        self.hub.publish(Event(Stage.KNOWLEDGE, "knowledge",
                               {"objects": objects, "relation_samples": relation_samples},
                               time.time()))

    # -- setting up -----------------------------------------------------------------------

    def _open_store(self, path: Path):
        from kille_voice.knowledge.store import KnowledgeStore

        store = self._stack.enter_context(KnowledgeStore(path))
        if not _take_run_lock(path, self._stack):
            self.notice(f"Another kille-voice is already running on {path}; we share it "
                        "safely, and what either learns the other knows at its next turn.")
        return store

    def _open_speaker(self):
        if self._speaker_opened is False:
            self._speaker_opened = self._new_speaker()
            self._loudspeaker = getattr(self._speaker_opened, "name", "") == "pyttsx3"
        return self._speaker_opened

    def _new_speaker(self):
        if self.speaker is not None:
            return self._stack.enter_context(self.speaker)
        if not self.settings.speech:
            return None
        from kille_voice.tts import open_speaker

        try:
            return self._stack.enter_context(open_speaker("pyttsx3"))
        except AudioError as exc:
            self.notice(f"{str(exc).rstrip('.')}, so my replies are printed only.")
            return None

    def _open_engine(self, store):
        """The recogniser, opened now so the tutor hears which engine and grammar it uses."""
        if self.engine is not None:
            return self.engine
        from kille_voice.asr.engine import open_engine
        from kille_voice.asr.grammar import Grammar

        try:
            grammar = Grammar.load().with_vocabulary(
                objects=tuple(o.name for o in store.objects()),
                relations=tuple(name for name, _ in store.relations()))
            engine = self._stack.enter_context(open_engine(self.settings.engine, grammar=grammar))
        except KilleError as exc:
            self.notice(f"{str(exc).rstrip('.')}; type your sentences instead.")
            return None
        describe = getattr(engine, "describe", None)
        if describe is not None:
            self.notice(describe())
        if engine.name == "sphinx" and getattr(engine, "adaptation", None) is None:
            self.notice("If I often mishear you, `kille-voice models adapt --record` fits "
                        "the recogniser to your voice (30 sentences, read once).")
        return engine

    def _open_audio(self):
        if self.audio_input is not None:
            return self.audio_input
        from kille_voice.audio.capture import Microphone

        try:
            return self._stack.enter_context(Microphone())
        except AudioError as exc:
            self.notice(str(exc))
            return None

    def _choose_camera(self) -> str:
        """The camera to use, told to the tutor when it is not the one asked for.

        A device (kinect, webcam) that is missing falls back along kinect -> webcam ->
        synthetic; a recording that cannot be opened is the user's mistake and an error.
        """
        from kille_voice.sources import open_source

        asked = self.settings.camera
        if asked and asked.split(":")[0].lower() not in ("kinect", "webcam"):
            opener = self.open_source or open_source
            with opener(asked):
                pass                       # FrameError/KilleError: one sentence, exit 2
            return asked
        chain = ([asked] if asked else []) + [c for c in CAMERA_FALLBACKS if c != asked]
        reasons = []
        for spec in chain:
            try:
                with open_source(spec) as source:
                    if spec == "synthetic" or source.read() is not None:
                        break
                    reasons.append(f"{spec} sent no frame")
            except KilleError as exc:
                reasons.append(str(exc).rstrip("."))
        if spec != (asked or "kinect"):
            why = "; ".join(reasons)
            self.notice(f"{why[:1].upper()}{why[1:]}: using the {spec} camera instead.")
        return spec

    def _start_web(self) -> None:
        if not self.settings.web:
            return
        from kille_voice.web.server import LiveViewServer

        for port in dict.fromkeys((self.settings.port, 0)):
            try:
                view = self._stack.enter_context(LiveViewServer(self.hub, port=port))
            except OSError:
                continue
            self.web_url = view.url
            self.say_line(f"[Live view: {view.url}]")
            return
        self.notice("The live view could not start (no free port on 127.0.0.1).")

    def _thread(self, target, *args) -> None:
        thread = threading.Thread(target=target, args=args, daemon=True,
                                  name=f"kille-{target.__name__}")
        thread.start()
        self._threads.append(thread)

    # -- running --------------------------------------------------------------------------

    def run(self) -> int:
        try:
            with self._stack:
                return self._run()
        except KeyboardInterrupt:
            self.say_line("kille: Goodbye (interrupted).")
            return 130
        finally:
            self.stop.set()
            self.hub.close()

    def _run(self) -> int:
        from kille_voice.agent import Agent
        from kille_voice.config import default_db_path

        if self.settings.demo == "always":
            self._start_web()
            return self.run_demo()
        camera_spec = self._choose_camera()     # a bad recording fails here, before anything
        self._start_web()
        self._stack.callback(self._shutdown)
        interactive = _is_tty(self.stdin)
        store = self._open_store(default_db_path(str(self.settings.db) if self.settings.db else None))
        speaker = self._open_speaker()
        audio = self._open_audio()
        engine = self._open_engine(store) if audio is not None else None
        if engine is None:
            audio = None
        self._audio = audio
        self.agent = self._stack.enter_context(
            Agent(store, engine=engine, engine_kind=None, events=self.hub))
        self.camera = CameraWorker(camera_spec, self.agent, self.hub, self.notice, self.reply,
                                   fps=self.settings.camera_fps, retry_s=self.settings.retry_s,
                                   open_source=self.open_source).start()
        # Stopped before the store and agent close (the stack unwinds last-in first-out).
        self._stack.callback(self.camera.stop)
        mode = self.settings.listen
        if mode == "auto":
            mode = "ptt" if interactive else "vad"
        self.status(camera=camera_spec, database=str(store.path),
                    speaker=getattr(speaker, "name", "printed"),
                    listening=(f"microphone ({'push-to-talk: hold or tap space' if mode == 'ptt' else 'voice activity'})"
                               if audio is not None else "typing only"),
                    engine=getattr(engine, "name", self.settings.engine) if audio is not None
                    else "none")
        if audio is not None:
            from kille_voice.audio.capture import PushToTalk

            ptt = PushToTalk()
            self._thread(listen, audio, self.inputs, self.stop, mode, ptt,
                         lambda: time.monotonic() < self._mute_until, self.notice,
                         lambda active: self.hub.publish(
                             Event(Stage.AUDIO, "listening", {"active": active}, time.time())))
            if interactive and mode == "ptt":
                keys = self._stack.enter_context(TerminalKeys(self.stdin, self.inputs, ptt, self.out))
                self._thread(keys.run, self.stop)
            else:
                self._thread(read_lines, self.stdin, self.inputs, self.stop)
        else:
            self._thread(read_lines, self.stdin, self.inputs, self.stop)
        self.publish_knowledge(force=True)
        self.reply(self.agent.greet())
        return self._dialogue(interactive)

    def _dialogue(self, interactive: bool) -> int:
        # Typed lines may already be waiting (a pipe); let them meet the first picture.
        wait_for_camera = time.monotonic() + 10.0
        while (self.camera is not None and not self.camera.frames and not self.camera.lost
               and not self.camera.ended and time.monotonic() < wait_for_camera):
            time.sleep(0.05)
        heard_anything = False
        idle_since = time.monotonic()
        typing_ended = False
        while not self.stop.is_set():
            item = self._next_input()
            if item is None:
                # Liveness first, then emptiness: a listener that ends puts its last
                # utterance on the queue before it dies.
                if typing_ended and not self._listening() and self.inputs.empty():
                    return 0           # the microphone stand-in ran dry and typing ended
                if (self.settings.demo == "auto" and interactive and not heard_anything
                        and time.monotonic() - idle_since > self.settings.idle_demo_s):
                    self.notice("Nobody has said anything for a while, so here is a short demo.")
                    return self.run_demo()
                continue
            if item.kind == "eof":
                if not heard_anything and self.settings.demo == "auto" and self._audio is None:
                    self.notice("Nobody is typing here, so here is a short demo on rendered "
                                "scenes (with a scratch database; yours is untouched).")
                    return self.run_demo()
                if self._audio is not None:
                    # Typing ended, but the microphone may still talk, or may have ended
                    # already with its last utterance still queued behind this item.
                    typing_ended = True
                    continue
                return 0
            heard_anything = True
            if item.kind == "text" and item.text.lower() in QUIT_WORDS:
                return 0
            self.handle(item)
            if self.agent.finished:
                return 0
        return 0

    def _listening(self) -> bool:
        return self._audio is not None and any(
            t.is_alive() for t in self._threads if t.name == "kille-listen")

    def _next_input(self) -> Heard | None:
        try:
            return Heard("text", text=self.hub.inbox.get_nowait(), source="web")
        except queue.Empty:
            pass
        try:
            return self.inputs.get(timeout=0.2)
        except queue.Empty:
            return None

    def handle(self, item: Heard) -> list[SystemTurn]:
        """One tutor turn: publish what was heard, let the agent answer, publish the reply."""
        started = item.end_of_speech or time.monotonic()
        if self.camera is not None:
            self.camera.turn_in_progress.set()
        try:
            if item.kind == "audio":
                turns = self.agent.handle_audio(item.pcm16k)
            else:
                turns = self.agent.handle_text(item.text)
        except KilleError as exc:
            self.notice(str(exc))
            return []
        finally:
            if self.camera is not None:
                self.camera.turn_in_progress.clear()
        utterance = _last_utterance(self.agent)
        if utterance is not None:
            payload = utterance.to_dict()
            payload["source"] = item.source
            if item.kind == "audio" or item.source != "typed":
                heard = utterance.text or "(nothing understood)"
                self.say_line(f"you ({item.source}): {heard}")
            self.hub.publish(Event(Stage.ASR, "utterance", payload, time.time()))
        latency = (time.monotonic() - started) * 1000.0
        self.turn_latencies_ms.append(latency)
        self.reply(turns, latency_ms=latency)
        return turns

    def _shutdown(self) -> None:
        self.stop.set()
        if self.camera is not None:
            self.camera.stop()
        for thread in self._threads:
            if thread.name != "kille-read_lines":    # may sit in a blocking readline()
                thread.join(timeout=2)

    # -- the demo -------------------------------------------------------------------------

    def run_demo(self) -> int:
        """The scripted demo on rendered scenes, in a scratch database; returns 0."""
        from kille_voice.agent import Agent
        from kille_voice.knowledge.store import KnowledgeStore

        greeted = self.agent is not None
        if self.camera is not None:
            self.camera.stop()              # the demo shows its own rendered scenes
        with tempfile.TemporaryDirectory(prefix="kille-demo-") as scratch, \
                KnowledgeStore(Path(scratch) / "demo.sqlite3") as store, \
                Agent(store, engine_kind=None,
                      events=self.hub) as agent:
            self.agent = agent
            self.status(camera="synthetic (demo)", database="scratch (demo)",
                        listening="demo script", engine="none")
            from kille_voice.perception.pipeline import Perceiver

            perceiver = Perceiver()
            self.publish_knowledge(force=True)
            if not greeted:
                self.reply(agent.greet())
            for step, (scene, text) in enumerate(DEMO_SCRIPT):
                if self.stop.is_set():
                    break
                if scene is not None:
                    view = perceiver.perceive(_render(scene, seed=step))
                    publish_view(self.hub, view, [s.recognition for s in agent.recognize(view)])
                    turns = agent.set_view(view)
                    if turns:
                        self.reply(turns)
                self.handle(Heard("text", text=text, source="demo"))
                if agent.finished:
                    break
        return 0


# The demo: learn two objects, recognise one, teach a relation, ask, list, leave.
DEMO_SCRIPT: tuple[tuple[tuple | None, str], ...] = (
    ((("book", (0.0, 0.0, 850.0), 0.0),), "this is a book"),
    ((("cup", (0.0, 30.0, 820.0), 0.0),), "this is a cup"),
    ((("book", (40.0, 0.0, 870.0), 12.0),), "what is this"),
    ((("cup", (-170.0, 30.0, 840.0), 0.0), ("book", (150.0, 0.0, 860.0), 0.0)),
     "the cup is to the left of the book"),
    ((("cup", (-150.0, 30.0, 800.0), 10.0), ("book", (170.0, 0.0, 880.0), -8.0)),
     "where are these"),
    (None, "what do you know"),
    (None, "goodbye"),
)


def _render(scene, seed: int = 0) -> Any:
    from kille_voice.sources.synthetic import SceneObject, render_scene

    objects = [SceneObject(name, position_mm=pos, yaw_deg=yaw) for name, pos, yaw in scene]
    return render_scene(objects, seed=seed)


def _last_utterance(agent) -> Utterance | None:
    from kille_voice.agent import UserTurn

    for turn in reversed(agent.history):
        if isinstance(turn, UserTurn):
            return turn.utterance
    return None


def _is_tty(stream) -> bool:
    try:
        return bool(stream.isatty())
    except (AttributeError, ValueError):
        return False


def _take_run_lock(db: Path, stack: ExitStack) -> bool:
    """An advisory lock beside the database: False when another ``run`` holds it."""
    try:
        import fcntl
    except ImportError:               # not POSIX: nothing to detect with, sharing is still safe
        return True
    path = db.with_name(db.name + ".run.lock")
    try:
        handle = open(path, "a+")
    except OSError:
        return True
    stack.callback(handle.close)
    try:
        fcntl.flock(handle, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except OSError:
        return False
    return True
