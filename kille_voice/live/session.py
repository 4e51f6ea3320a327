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

What is asked for explicitly (``--camera kinect``, ``--engine vosk``, ``--port 8765``,
``--speak speakers``) is either what the session gets or one sentence and exit status 2,
before anything is created. ``auto`` (the default for each) falls back instead, and says so
in plain words: typing without a microphone, the rendered camera without a Kinect or webcam,
printed replies without speakers, another free port when 8765 is taken.

The rendered camera (``synthetic``) is driven with camera commands, kept apart from what is
said to the agent by a leading colon (``:put cup``, ``:move cup left``, ``:turn book 30``,
``:take cup``, ``:clear``, ``:list``, ``:help``): typed in the terminal, or sent by the live
page's buttons through the same ``POST /say`` the page's text box uses.

A short scripted demo runs on rendered scenes with a scratch database when standard input is
not a terminal and ends before anything was said (a pipe, a service, a test), or with
``--demo always``. A terminal never times out into it: somebody may just be thinking.
Tried and dropped: a demo after a minute without typing on a terminal, which ended real
sessions of people reading the page.

Idle CPU: with the rendered camera, the camera thread renders and perceives only while the
scene changes (and ``SETTLE_FRAMES`` more, to fill the recognition window), then sleeps on
the scene's condition variable. An idle ``run --camera synthetic`` used 21% of one core
before and 0.2% after (20 s of /proc/PID/stat, 2-core machine; the mechanism is tested in
tests/test_live_camera.py). A Kinect or webcam still streams, since its scene can change.
"""

from __future__ import annotations

import queue
import sys
import threading
import time
from contextlib import ExitStack
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any, Iterable, TextIO

from kille_voice.agent import Agent
from kille_voice.asr.factory import find_vosk_model, open_engine
from kille_voice.audio.capture import NO_MICROPHONE, Microphone, PushToTalk
from kille_voice.config import default_db_path
from kille_voice.dialogue.confirm import asks_when_unsure
from kille_voice.errors import AudioError, KilleError, ModelError
from kille_voice.events import stage_events
from kille_voice.knowledge.lock import take_run_lock
from kille_voice.knowledge.store import KnowledgeStore
from kille_voice.language.grammar import Grammar
from kille_voice.language.names import terminal_text
from kille_voice.live.camera import CameraWorker
from kille_voice.live.demo import play_demo
from kille_voice.live.inputs import Heard, TerminalKeys, listen, read_lines
from kille_voice.live.prehear import Prehearing
from kille_voice.messages import Event, Stage, SystemTurn, TurnResult
from kille_voice.settings import AgentSettings
from kille_voice.sources.choose import choose_camera
from kille_voice.sources.synthetic import CATALOG, SceneControl, SceneObject, SyntheticSource
from kille_voice.tts import open_speaker
from kille_voice.web.hub import LiveHub
from kille_voice.web.server import LiveViewServer

LISTEN_MODES = ("auto", "vad", "ptt")
DEMO_MODES = ("auto", "always", "never")
QUIT_WORDS = {"quit", "exit", "/quit"}
SPEAK_MODES = ("auto", "speakers", "print", "wav:DIR")
DEFAULT_PORT = 8765
CAMERA_PREFIX = ":"
# How long after the speaker has played a reply the microphone stays muted: the blocks
# captured before the end are still being read (tens of ms) and a room's echo dies away.
# pyttsx3's espeak ends each reply with 0.24 s of silence, so the last word is 0.5 s back by
# then. 0.5 s here, on top of a mute that ran on by the text's length, kept the microphone
# muted up to a second after the reply and cut the next utterance's onset (issue 18).
ECHO_AFTER_PLAYING_S = 0.25


@dataclass(frozen=True)
class RunSettings:
    """What ``kille-voice run`` was asked to do."""

    camera: str | None = None        # None or "auto": the best found (kinect, webcam, synthetic)
    engine: str = "auto"
    db: Path | None = None
    speech: bool = True              # False: replies are printed, never spoken (= speak="print")
    speak: str = "auto"              # "auto", "speakers", "print", "wav:DIR"
    listen: str = "auto"             # "vad", "ptt" (push-to-talk), "auto": ptt on a terminal
    web: bool = True
    port: int | None = None          # None: 8765, or any free port if taken (said); 0: any
                                     # free port; N: exactly N or exit status 2
    demo: str = "auto"               # "auto": stdin not a terminal and ends; "always"; "never"
    camera_fps: float = 3.0
    retry_s: float = 2.0             # wait between camera reconnection attempts

    def __post_init__(self) -> None:
        if self.listen not in LISTEN_MODES:
            raise ValueError(f"listen must be one of {LISTEN_MODES}")
        if self.demo not in DEMO_MODES:
            raise ValueError(f"demo must be one of {DEMO_MODES}")
        if self.port is not None and not 0 <= self.port <= 65535:
            raise ValueError("port must be between 0 and 65535")
        if not 0.1 <= self.camera_fps <= 60:
            raise ValueError("camera_fps must be between 0.1 and 60")
        if self.retry_s <= 0:
            raise ValueError("retry_s must be positive")
        if self.speak not in ("auto", "speakers", "print") and not (
                self.speak.startswith("wav:") and self.speak[4:].strip()):
            raise ValueError("speak must be auto, speakers, print or wav:DIR")

    @property
    def speaker_spec(self) -> str:
        return "print" if not self.speech else self.speak



class LiveSession:
    """One run of the live agent; ``run()`` returns the exit status.

    Everything that stands for hardware can be handed in (tests, benchmarks): ``audio_input``
    (an ``AudioInput`` such as ``WavPlayback``; None: the microphone, if any), ``speaker``
    (a tts Speaker; None: pyttsx3 if there are speakers), ``stdin``/``out``.
    """

    def __init__(self, settings: RunSettings = RunSettings(), *, audio_input=None,
                 speaker=None, stdin: TextIO | None = None, out: TextIO | None = None,
                 hub=None, engine=None, open_source=None,
                 stages: AgentSettings | None = None):
        self.settings = settings
        self.stages = stages if stages is not None else AgentSettings()
        self.out = out if out is not None else sys.stdout
        self.stdin = stdin if stdin is not None else sys.stdin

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
        self._prehearing: Prehearing | None = None
        # The rendered camera's scene: shared by every (re)opened synthetic source and the
        # camera commands; None while the camera is a device or a recording.
        self.scene = None
        self.camera_spec: str | None = None
        self._store_counts: dict = {}

    # -- output ---------------------------------------------------------------------------

    def say_line(self, text: str) -> None:
        # Text typed on the live page reaches this terminal too: escaped, so "\x1b[31m"
        # prints as letters and colours nothing (issue 16).
        with self._print_lock:
            print(terminal_text(text), file=self.out, flush=True)

    def notice(self, text: str) -> None:
        """A notice, printed once per session and put on the stream."""
        if text in self._said:
            return
        self._said.add(text)
        self.say_line(f"[{text}]")
        self.hub.notice(text)

    def status(self, **values) -> None:
        self.hub.publish(Event(Stage.DIALOGUE, "status", values, time.time()))

    def reply(self, turns: Iterable[SystemTurn], latency_ms: float | None = None) -> None:
        """Print, publish and speak the agent's turns: the one place replies are spoken
        (the Agent speaks nothing), so listening is muted for each of them."""
        for turn in turns:
            self.say_line(f"kille: {turn.text}")
            payload = turn.to_dict()
            if latency_ms is not None:
                payload["latency_ms"] = round(latency_ms, 1)
            self._turn_events(Event(Stage.DIALOGUE, "reply", payload, time.time()))
            self.speak(turn.text)
            if self._loudspeaker and not hasattr(self._speaker_opened, "busy"):
                # A loudspeaker that cannot say when it has played the reply: the microphone
                # would hear it for about as long as its words, ~14 characters a second.
                self._mute_until = time.monotonic() + len(turn.text) / 14.0
        self.publish_knowledge()

    def _turn_events(self, event: Event) -> None:
        """Publish ``event`` stamped with the tutor turn it answers, as the Agent stamps
        its own (a greeting before any turn, or a session without an agent, gets 0)."""
        self.hub.publish(replace(
            event, turn=getattr(self.agent, "turn_id", 0) if self.agent is not None else 0))

    def _asr_events(self, event: Event) -> None:
        """The ASR stage of a spoken turn, stamped with the turn it opens (the Agent counts
        the turn when it is handed the utterance, just after)."""
        self.hub.publish(replace(event, turn=getattr(self.agent, "turn_id", 0) + 1))

    def _hearing_itself(self) -> bool:
        """Whether the microphone would now hear the agent's own reply: while it is queued
        or playing and ``ECHO_AFTER_PLAYING_S`` after, or for
        the estimated length of a reply whose speaker cannot say when it has finished.

        Only the speaker's own account counts when it gives one. A length estimate on top
        of it (the earlier rule, kept for every reply) was wrong both ways: it ended while
        a reply that started late still played (the first reply of a session, 1.2 s late on
        a loaded machine: its tail was heard as the tutor's speech), and it ran on for up
        to a second after a reply that had finished, dropping the onset of what the tutor
        said next (issue 18)."""
        now = time.monotonic()
        speaker = self._speaker_opened or None
        if speaker is not None and (getattr(speaker, "busy", False) or now - getattr(
                speaker, "finished_at", 0.0) < ECHO_AFTER_PLAYING_S):
            return True
        return now < self._mute_until

    def speak(self, text: str) -> None:
        """Speak a reply (already printed; called by ``reply`` only); a speaker that fails
        is dropped with a notice."""
        speaker = self._open_speaker()
        if speaker is None:
            return
        try:
            with stage_events(self._turn_events, Stage.TTS, text=text, speaker=speaker.name):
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
        if not path.exists():
            # Registered before the store opens, so it runs after the store has closed.
            self._stack.callback(_remove_if_empty, path, self._store_counts)
        store = self._stack.enter_context(KnowledgeStore(path))
        self._stack.callback(self._count_store, store)
        if not take_run_lock(path, self._stack):
            self.notice(f"Another kille-voice is already running on {path}; we share it "
                        "safely, and what either learns the other knows at its next turn.")
        return store

    def _count_store(self, store) -> None:
        try:
            self._store_counts.update(store.counts())
        except KilleError:
            self._store_counts.update({"unknown": 1})     # keep a store we cannot read

    def _open_speaker(self):
        if self._speaker_opened is False:
            self._speaker_opened = self._new_speaker()
            self._loudspeaker = getattr(self._speaker_opened, "name", "") == "pyttsx3"
        return self._speaker_opened

    def _new_speaker(self):
        """The speaker asked for: ``auto`` falls back to printing (said), the others are
        what was asked or one sentence (exit status 2)."""
        if self.speaker is not None:
            return self._stack.enter_context(self.speaker)
        spec = self.settings.speaker_spec
        if spec == "print":
            return None                    # every reply is printed anyway

        try:
            if spec.startswith("wav:"):
                sink = self._stack.enter_context(open_speaker(spec))
                self.notice(f"My replies are written as WAV files into {sink.directory}.")
                return sink
            return self._stack.enter_context(open_speaker("speakers"))
        except AudioError as exc:
            if spec != "auto":
                what = "--speak speakers" if spec == "speakers" else f"--speak {spec}"
                raise KilleError(f"{str(exc).rstrip('.')}, so {what} cannot be used "
                                 "(--speak print or auto print the replies).") from None
            self.notice(f"{str(exc).rstrip('.')}, so my replies are printed only.")
            return None

    def _open_engine(self, store, push_to_talk: bool = False):
        """The recogniser, opened now so the tutor hears which engine and grammar it uses."""
        if self.engine is not None:
            return self.engine

        try:
            grammar = Grammar.load().with_taught_names(
                store.names_newest_first(),
                relations=tuple(name for name, _ in store.relations()))
            engine = self._stack.enter_context(open_engine(
                self.settings.engine, grammar=grammar,
                **self.stages.engine_options(self.settings.engine, push_to_talk)))
        except KilleError as exc:
            if self.settings.engine != "auto":
                raise                       # asked for by name: that engine or exit 2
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

        try:
            return self._stack.enter_context(Microphone())
        except AudioError as exc:
            # PortAudio's own words ("Error querying device -1") mean nothing to a tutor.
            text = str(exc)
            self.notice(NO_MICROPHONE if text.startswith("No microphone found") else text)
            return None

    def _check_engine(self) -> None:
        """An engine asked for by name must be installed, microphone or not (exit 2)."""
        if self.engine is not None or self.settings.engine != "vosk":
            return

        if find_vosk_model(None) is None:
            raise ModelError("--engine vosk was asked for, but no English Vosk model is "
                             "installed (`kille-voice models download` installs one; "
                             "--engine auto uses PocketSphinx instead).")

    def _choose_camera(self) -> str:
        """The camera to use (``sources.choose.choose_camera``); the tutor hears why."""
        return choose_camera(self.settings.camera, self.notice, self.open_source)

    def _camera_opener(self, spec: str):
        """Sources for the camera thread; the rendered one always shares ``self.scene``."""
        if spec.split(":")[0].lower() == "synthetic" and self.open_source is None:
            if self.scene is None:
                self.scene = SceneControl([SceneObject("book")])
            return lambda _spec: SyntheticSource(scene=self.scene)
        return self.open_source

    def _start_web(self) -> None:
        """The live view: on the port asked for or exit 2; ``auto`` moves on, and says so."""
        if not self.settings.web:
            return

        asked = self.settings.port
        try:
            view = self._stack.enter_context(
                LiveViewServer(self.hub, port=DEFAULT_PORT if asked is None else asked))
        except OSError as exc:
            if asked is not None:
                raise KilleError(f"port {asked} on 127.0.0.1 is taken ({exc.strerror or exc}), "
                                 "perhaps by another kille-voice run; choose another with "
                                 "--port N, or --port auto for any free one.") from None
            try:
                view = self._stack.enter_context(LiveViewServer(self.hub, port=0))
            except OSError:
                self.notice("The live view could not start (no free port on 127.0.0.1).")
                return
            self.notice(f"Port {DEFAULT_PORT} is taken, so the live view is on port "
                        f"{view.port} instead.")
        self.web_url = view.url
        self.say_line(f"[Live view: {view.url}]")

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
        if self.settings.demo == "always":
            self._start_web()
            return self.run_demo()
        # Everything asked for by name is checked before anything is created, so a wrong
        # flag is one sentence and leaves no database, lock or server behind.
        camera_spec = self.camera_spec = self._choose_camera()
        self._check_engine()
        self._start_web()
        self._stack.callback(self._shutdown)
        interactive = _is_tty(self.stdin)
        store = self._open_store(default_db_path(str(self.settings.db) if self.settings.db else None))
        speaker = self._open_speaker()
        audio = self._open_audio()
        mode = self.settings.listen
        if mode == "auto":
            mode = "ptt" if interactive else "vad"
        engine = self._open_engine(store, push_to_talk=mode == "ptt") if audio is not None \
            else None
        if engine is None:
            audio = None
        self._audio = audio
        self.agent = self._stack.enter_context(
            Agent(store, engine=engine, engine_kind=None, events=self.hub,
                  stages=self.stages))
        self.camera = CameraWorker(camera_spec, self.agent, self.hub, self.notice, self.reply,
                                   fps=self.settings.camera_fps, retry_s=self.settings.retry_s,
                                   open_source=self._camera_opener(camera_spec)).start()
        # Stopped before the store and agent close (the stack unwinds last-in first-out).
        self._stack.callback(self.camera.stop)
        self.publish_scene()
        self.status(camera=camera_spec + (" (rendered; type :help to change it)"
                                          if self.scene is not None else ""),
                    database=str(store.path),
                    speaker=getattr(speaker, "name", "printed"),
                    listening=(f"microphone ({'push-to-talk: hold or tap space' if mode == 'ptt' else 'voice activity'})"
                               if audio is not None else "typing only"),
                    engine=getattr(engine, "name", self.settings.engine) if audio is not None
                    else "none")
        if audio is not None:
            ptt = PushToTalk(self.stages.push_to_talk)
            # Closed before the agent (and its engine) close: the stack unwinds LIFO.
            prehearing = self._prehearing = self._stack.enter_context(
                Prehearing(self.agent.open_engine, self._asr_events,
                           lambda intent: not asks_when_unsure(
                               intent, self.agent.policy.settings.confirm_unsure_questions)))
            self._thread(listen, audio, self.inputs, self.stop, mode, ptt,
                         self._hearing_itself, self.notice,
                         lambda active: self.hub.publish(
                             Event(Stage.AUDIO, "listening", {"active": active}, time.time())),
                         self.stages.endpointer, prehearing.start, prehearing.complete)
            if interactive and mode == "ptt":
                keys = self._stack.enter_context(TerminalKeys(self.stdin, self.inputs, ptt, self.out))
                self._thread(keys.run, self.stop)
            else:
                self._thread(read_lines, self.stdin, self.inputs, self.stop)
        else:
            self._thread(read_lines, self.stdin, self.inputs, self.stop)
        self.publish_knowledge(force=True)
        self.reply(self.agent.greet())
        if self.scene is not None:
            self.say_line("[The camera is a rendered scene: :put cup, :move cup left, "
                          ":turn book 30, :take cup, :clear, :list; :help says more.]")
        return self._dialogue(interactive)

    def _dialogue(self, interactive: bool) -> int:
        # Typed lines may already be waiting (a pipe); let them meet the first picture.
        wait_for_camera = time.monotonic() + 10.0
        while (self.camera is not None and not self.camera.frames and not self.camera.lost
               and not self.camera.ended and time.monotonic() < wait_for_camera):
            time.sleep(0.05)
        heard_anything = False
        typing_ended = False
        while not self.stop.is_set():
            item = self._next_input()
            if item is None:
                # Liveness first, then emptiness: a listener that ends puts its last
                # utterance on the queue before it dies.
                if typing_ended and not self._listening() and self.inputs.empty():
                    return 0           # the microphone stand-in ran dry and typing ended
                continue               # a terminal waits as long as the tutor thinks
            if item.kind == "eof":
                if (not heard_anything and self.settings.demo == "auto" and self._audio is None
                        and not interactive):
                    self.notice("Nobody is typing here, so here is a short demo on rendered "
                                "scenes (with a scratch database; yours is untouched).")
                    return self.run_demo()
                if self._audio is not None:
                    # Typing ended, but the microphone may still talk, or may have ended
                    # already with its last utterance still queued behind this item.
                    typing_ended = True
                    continue
                return 0
            if item.kind == "text" and item.text.startswith(CAMERA_PREFIX):
                self.camera_command(item.text, source=item.source)
                continue
            heard_anything = True
            if item.kind == "text" and item.text.lower() in QUIT_WORDS:
                return 0
            self.handle(item)
            if self.agent.finished:
                return 0
        return 0

    # -- the rendered camera, driven by hand ----------------------------------------------

    def camera_command(self, text: str, source: str = "typed") -> str:
        """``:put cup`` and friends: change the rendered scene, never said to the agent.

        Returns the sentence printed (and put on the stream); a bad command is one sentence
        and leaves the scene as it was.
        """
        if self.scene is None:
            answer = (f"The camera is {self.camera_spec or 'not started'}, not the rendered "
                      "scene, so camera commands do nothing; run with --camera synthetic "
                      "(or without a Kinect and webcam) to drive it.")
            ok = False
        else:
            try:
                answer, ok = self.scene.apply(text), True
            except KilleError as exc:
                answer, ok = str(exc)[:1].upper() + str(exc)[1:], False
        self.say_line("\n".join(f"[camera: {line}]" if i == 0 else f"[  {line.strip()}]"
                                for i, line in enumerate(answer.splitlines())))
        self.hub.publish(Event(Stage.CAMERA, "camera", {"command": text, "text": answer,
                                                         "ok": ok, "source": source},
                               time.time()))
        if ok:
            self.publish_scene()
            if self.camera is not None:
                # What is said next is about the new scene, not the one before it.
                self.camera.wait_settled(self.scene.version)
        return answer

    def publish_scene(self) -> None:
        """What the page's camera buttons offer: the catalogue and the objects in view."""
        payload = {"drivable": self.scene is not None,
                   "catalogue": list(CATALOG) if self.scene is not None else [],
                   "objects": [o.to_dict() for o in self.scene.objects] if self.scene else []}
        self.hub.publish(Event(Stage.CAMERA, "scene", payload, time.time()))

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

    def handle(self, item: Heard) -> TurnResult | None:
        """One tutor turn: publish what was heard, let the agent answer, publish and speak
        the replies. None: the turn failed (said as a notice)."""
        started = item.end_of_speech or time.monotonic()
        if self.camera is not None:
            self.camera.turn_in_progress.set()
        try:
            if item.kind == "audio" and self._prehearing is not None:
                # Decoded here or, with voice activity, already while the endpointer waited
                # out the closing silence (live.prehear): the same text either way.
                # Then the agent's one way from a decode to the dialogue (handle_heard,
                # as handle_audio): a spelled name is decoded there too.
                utterance, rejection = self._prehearing.hear(item.pcm16k)
                result = self.agent.handle_heard(item.pcm16k, utterance, rejection,
                                                 spoken_at=item.spoken_at or None)
            elif item.kind == "audio":
                result = self.agent.handle_audio(item.pcm16k, spoken_at=item.spoken_at or None)
            else:
                result = self.agent.handle_text(item.text)
        except KilleError as exc:
            self.notice(str(exc))
            return None
        finally:
            if self.camera is not None:
                self.camera.turn_in_progress.clear()
        utterance = result.utterance
        payload = utterance.to_dict()
        payload["source"] = item.source
        if item.kind == "audio":
            payload["ended_early"] = item.ended_early
        if item.kind == "audio" or item.source != "typed":
            heard = utterance.text or "(nothing understood)"
            self.say_line(f"you ({item.source}): {heard}")
        self.hub.publish(Event(Stage.ASR, "utterance", payload, time.time()))
        latency = (time.monotonic() - started) * 1000.0
        self.turn_latencies_ms.append(latency)
        self.reply(result.replies, latency_ms=latency)
        return result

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
        return play_demo(self)


def _is_tty(stream) -> bool:
    try:
        return bool(stream.isatty())
    except (AttributeError, ValueError):
        return False



def _remove_if_empty(path: Path, counts: dict) -> None:
    """Remove a database this session created and left empty (nothing taught, nothing
    happened): the user's folder is as it was. Counted before the store closed."""
    if not counts or any(counts.values()):
        return
    for suffix in ("", "-wal", "-shm", "-journal"):
        try:
            path.with_name(path.name + suffix).unlink()
        except FileNotFoundError:
            pass
        except OSError:
            return
