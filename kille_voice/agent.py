"""The agent: camera -> perception, (audio -> asr ->) text -> nlu -> dialogue.

``Agent`` wires the stages together and keeps the transcript; it decides nothing itself
(that is ``DialoguePolicy``). It is used by ``kille-voice chat`` (typed and scripted
sessions) and by the live agent (``kille-voice run``). It speaks nothing: its caller does
(the live session is the one place replies are spoken, since it also mutes listening while
the loudspeaker talks and says so when a speaker fails). The whole API:

    with Agent.open(db="k.sqlite3", camera="synthetic") as agent:   # or Agent(store, ...)
        agent.greet()                     -> list[SystemTurn]
        agent.show(frames)                -> list[SystemTurn]   present a scene (Frame or frames)
        agent.set_view(scene_view)        -> list[SystemTurn]   a scene perceived elsewhere
        agent.show_nothing()                                    empty the view
        agent.look()                      -> list[SystemTurn]   read a frame from the camera
        agent.handle_text("what is this") -> TurnResult         a typed turn
        agent.handle_audio(pcm16k)        -> TurnResult         a spoken turn (int16, 16 kHz)
        agent.handle_wav("turn.wav")      -> TurnResult
        agent.handle_heard(pcm, utt, why) -> TurnResult         a turn decoded elsewhere (live)
        agent.open_engine()               -> SpeechEngine (opened on first use otherwise)
        agent.history                     UserTurn / SystemTurn values, in order
        agent.finished                    True after "goodbye"

Every stage reports start/end/error events through the one ``events`` callback: camera and
perception (segmenting a shown frame), asr, nlu here; dialogue, recognition and knowledge
changes in the policy; tts in the live session.

The methods may be called from several threads (a camera thread calling ``set_view`` or
``look`` while the dialogue thread handles turns): one lock keeps turns and views whole.
Perceiving is the slow part of a frame; a live loop can run ``Perceiver.perceive`` on its
own thread and hand the result to ``set_view`` so listening never waits for it.
"""

from __future__ import annotations

import collections
import threading
import time
from contextlib import ExitStack, contextmanager
from dataclasses import dataclass, replace
from functools import partial
from typing import Any, Callable, Iterator, Sequence

import numpy as np

from kille_voice.asr.factory import open_engine
from kille_voice.asr.sphinx_engine import SphinxSettings
from kille_voice.asr.spelling import SPELLING_MARGIN, SpellingDecoder, spelling_wins
from kille_voice.audio.wavio import read_wav
from kille_voice.config import default_db_path
from kille_voice.dialogue.confirm import CHANGING, SPELLED, spelled_utterance
from kille_voice.dialogue.policy import DialoguePolicy
from kille_voice.dialogue.replies import phrase
from kille_voice.dialogue.scene import Presentation
from kille_voice.dialogue.settings import DialogueSettings
from kille_voice.errors import AudioError
from kille_voice.events import EventCallback, ignore, stage_events, stamped
from kille_voice.knowledge.store import KnowledgeStore
from kille_voice.language.grammar import Grammar, names_to_listen_for, normalize_words
from kille_voice.language.spelled_names import LetterCosts, name_for
from kille_voice.messages import (LOW_CONFIDENCE, NOT_SPEECH, Intent, Stage, SystemTurn,
                                  TurnResult, Utterance, Word)
from kille_voice.nlu.parse import IntentParser
from kille_voice.perception.match import ObjectMatcher
from kille_voice.perception.pipeline import Perceiver
from kille_voice.perception.relations import RelationModel
from kille_voice.settings import AgentSettings
from kille_voice.sources import open_source


@dataclass(frozen=True)
class UserTurn:
    """What the tutor said and what the parser made of it (None: not understood)."""

    utterance: Utterance
    intent: Intent | None

    def to_dict(self) -> dict[str, Any]:
        return {"speaker": "user", "text": self.utterance.text,
                "intent": self.intent.name if self.intent else None,
                "slots": dict(self.intent.slots) if self.intent else {},
                "engine": self.utterance.engine, "confidence": self.utterance.confidence}


def system_turn_dict(turn: SystemTurn) -> dict[str, Any]:
    """A system turn as one line of ``chat --json``."""
    return {"speaker": "system", **turn.to_dict()}


def typed_utterance(text: str) -> Utterance:
    """Typed text: every word certain."""
    text = " ".join(str(text).split())
    return Utterance(text=text, words=tuple(Word(w, 1.0) for w in text.split()),
                     confidence=1.0, engine="typed")


class Agent:
    """One tutoring session over a knowledge store.

    store: an open KnowledgeStore. camera: an open CameraSource for ``look()`` (optional;
    scenes can also be given to ``show``). engine: an open SpeechEngine, or ``engine_kind``
    ("auto", "vosk", "sphinx") to open one on the first spoken turn (None: typed turns
    only). Either way the engine's grammar is grown (``set_grammar``)
    whenever a new name or relation has been learned (of the names, the most recently taught
    MAX_TAUGHT_NAMES; typed text is read with every known name). Components passed in belong
    to the caller; what the agent opens itself it closes in ``close()``. speller: the
    spelling decoder (asr.spelling) to use while a name is asked for (None: made then).
    """

    def __init__(self, store, *, camera=None, engine=None,
                 engine_kind: str | None = None, parser=None, perceiver=None,
                 settings: DialogueSettings = DialogueSettings(),
                 matcher: Callable[[], Any] | None = None,
                 relation_model: Callable[[], Any] | None = None,
                 events: EventCallback = ignore,
                 stages: AgentSettings | None = None,
                 speller: SpellingDecoder | None = None) -> None:
        # ``stages``: every stage's settings in one tree (``run --config/--set``); where it
        # is given it decides the dialogue's, matcher's, relation model's, parser's,
        # perceiver's and recogniser's settings, unless a ready part is passed in.
        self.stages = stages if stages is not None else AgentSettings(dialogue=settings)
        if stages is not None:
            settings = stages.dialogue
            if matcher is None:
                matcher = partial(ObjectMatcher, stages.matcher)
            if relation_model is None:
                relation_model = partial(RelationModel, stages.relations)
        self.store = store
        self.camera = camera
        # Tutor turns handled so far; every event is stamped with it (Event.turn), so a
        # listener can group the stages of one turn. Nested entry points (handle_wav ->
        # handle_audio -> handle_utterance) count once: _turn_depth tracks the nesting.
        self.turn_id = 0
        self._turn_depth = threading.local()
        self._turn_lock = threading.Lock()
        self.events = stamped(events, lambda: self.turn_id)
        self.policy = DialoguePolicy(store, settings, matcher=matcher,
                                     relation_model=relation_model, events=self.events,
                                     vocabulary=lambda: self._base_grammar().objects)
        self.history: list[UserTurn | SystemTurn] = []
        self.view = None
        self.presentation = Presentation()
        # (time.monotonic(), view, the presentation's views then) of the last
        # SCENE_LOG_SECONDS: a spoken turn is about the scene as it was when the tutor spoke
        # (``_scene_at``), not as it is once the utterance has been endpointed and decoded.
        self._scene_log: collections.deque = collections.deque()
        self._frames_since_notice = 0
        self._engine = engine
        self._engine_kind = engine_kind
        self._engine_vocabulary: tuple | None = None if engine is None else ()
        self._parser = parser
        self._perceiver = perceiver
        self._grammar = None
        # Said once a session: a lesson pushed a name out of the recogniser's grammar.
        self._told_names_left_out = False
        self._listening_at = None      # (store revision, Listening) of the last choice
        # Spelled names (issue 12 A): the letter decoder, made at the first name asked for,
        # and the fitted choice and letter costs (``bench spelling`` refits them).
        self._speller = speller
        self.spelling_margin = SPELLING_MARGIN
        self.letter_costs = LetterCosts()
        self._owned = ExitStack()
        self._lock = threading.RLock()

    @classmethod
    def open(cls, db=None, *, camera: str | None = None,
             engine_kind: str | None = "auto", events: EventCallback = ignore,
             settings: DialogueSettings = DialogueSettings(), **kwargs) -> "Agent":
        """An agent that opens (and will close) its store and camera itself.

        db: path (None: the default database); camera: a source spec such as "synthetic",
        "kinect" or "recorded:PATH" (None: scenes only through ``show``).
        """
        owned = ExitStack()
        try:
            store = owned.enter_context(KnowledgeStore(default_db_path(db)))
            source = None
            if camera:
                source = owned.enter_context(open_source(camera))
            agent = cls(store, camera=source, engine_kind=engine_kind,
                        events=events, settings=settings, **kwargs)
        except BaseException:
            owned.close()
            raise
        agent._owned.push(owned)
        return agent

    # ------------------------------------------------------------------ session

    @property
    def finished(self) -> bool:
        return self.policy.finished

    def greet(self) -> list[SystemTurn]:
        with self._lock:
            return self._reply([self.policy.greet()])

    def close(self) -> None:
        with self._lock:
            self._owned.close()

    def __enter__(self) -> "Agent":
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    # ------------------------------------------------------------------ seeing

    def _log_scene(self, at: float) -> None:
        log = self._scene_log
        log.append((at, self.view, tuple(self.presentation.views)))
        while log and log[0][0] < at - self.SCENE_LOG_SECONDS:
            log.popleft()

    def _scene_at(self, spoken_at: float | None) -> tuple[Any, Sequence]:
        """The view and presentation a turn spoken at ``spoken_at`` is about: the last ones
        seen by then. A tutor who says "this is a book" and puts the book down as the
        endpointer waits out its closing silence (0.6 s) means the book, not what the
        camera sees a second later (the lesson stored the next object as the book). The
        current ones when the presentation then goes on now (more frames of the same
        object), when nothing was in view then (the object was still being brought in), for
        typed text (``spoken_at`` None) and when nothing was logged by then."""
        now = self.view, tuple(self.presentation.views)
        if spoken_at is None:
            return now
        for at, view, presentation in reversed(self._scene_log):
            if at <= spoken_at:
                if view is None or not view.regions or view is self.view or (
                        presentation and presentation[-1] in now[1]):
                    return now
                return view, presentation
        return now

    def show(self, frames) -> list[SystemTurn]:
        """Present a scene (one Frame or a sequence; the last one is the current view).

        Frames of one object being turned form a presentation: naming it then stores a few
        diverse views, not just the last frame.

        Returns the agent's unsolicited turn, if the new scene prompts one ("One of the
        objects is gnome, the other is box. Please tell me where these things are.").
        """
        frames = [frames] if not isinstance(frames, (list, tuple)) else list(frames)
        if not frames:
            self.show_nothing()
            return []
        with stage_events(self.events, Stage.CAMERA, frames=len(frames)):
            pass
        perceiver = self._get_perceiver()
        for i, frame in enumerate(frames):
            with stage_events(self.events, Stage.PERCEPTION, op="segment") as end:
                view = perceiver.perceive(frame)
                end["regions"] = len(view.regions)
            last = i == len(frames) - 1
            turns = self._set_view(view, notice="always" if last else "never")
        return turns

    def set_view(self, view, at: float | None = None) -> list[SystemTurn]:
        """Make an already perceived SceneView the current view (None: nothing in view).

        Meant for a camera loop calling it every frame: whether the scene prompts a
        question is checked when the number of objects changes, and then every
        ``NOTICE_EVERY_FRAMES`` frames, because it means recognising every region.
        ``at``: when the view was seen (time.monotonic(); default now).
        """
        return self._set_view(view, notice="cadence", at=at)

    NOTICE_EVERY_FRAMES = 15
    # How far back the scenes a spoken turn may be about are kept.
    SCENE_LOG_SECONDS = 5.0

    def _set_view(self, view, notice: str, at: float | None = None) -> list[SystemTurn]:
        with self._lock:
            regions = len(view.regions) if view is not None else 0
            changed = regions != (len(self.view.regions) if self.view is not None else 0)
            self.view = view
            self.presentation.add(view)
            self._log_scene(time.monotonic() if at is None else at)
            self._frames_since_notice += 1
            if regions < 2:
                self.policy.notice(view)         # cheap: lets the next pair be asked about
                return []
            if notice == "never" or (notice == "cadence" and not changed
                                     and self._frames_since_notice < self.NOTICE_EVERY_FRAMES):
                return []
            self._frames_since_notice = 0
            noticed = self.policy.notice(view)
            return self._reply([noticed] if noticed else [])

    def recognize(self, view) -> list:
        """The policy's recognition of every region of ``view`` (labels for the live view).

        One recogniser serves the dialogue and the camera, so a taught view is fitted once.
        """
        with self._lock:
            return self.policy.recognize(view)

    def recognize_presented(self, view) -> list:
        """Per region of ``view``, the Recognition "what is this" would answer with now (the
        mean over the presentation's last frames for one presented object): the live page's
        labels, so what it shows and what the agent says agree."""
        with self._lock:
            return self.policy.recognize_presented(view, self.presentation.views)

    def show_nothing(self) -> None:
        self.set_view(None)

    def look(self) -> list[SystemTurn]:
        """Take the camera's next frame as the current view (no camera: nothing happens)."""
        if self.camera is None:
            return []
        with stage_events(self.events, Stage.CAMERA, source=self.camera.name) as end:
            frame = self.camera.read()
            end["frame"] = frame is not None
        if frame is None:
            return []
        return self.show(frame)   # one frame per call (chat --camera): always a new scene

    # ------------------------------------------------------------------ hearing

    @contextmanager
    def _turn(self) -> Iterator[None]:
        """One handled tutor turn: the outermost entry point counts it.

        Not under ``self._lock``: that would hold the camera loop's ``set_view`` back for
        the whole speech decode. The nesting depth is per thread.
        """
        depth = getattr(self._turn_depth, "n", 0)
        if depth == 0:
            with self._turn_lock:
                self.turn_id += 1
        self._turn_depth.n = depth + 1
        try:
            yield
        finally:
            self._turn_depth.n = depth

    def handle_text(self, text: str) -> TurnResult:
        """One typed tutor turn."""
        return self.handle_utterance(typed_utterance(text))

    def handle_wav(self, path) -> TurnResult:
        """One spoken tutor turn from a WAV file (any common PCM form)."""
        with self._turn():
            return self._handle_wav(path)

    def _handle_wav(self, path) -> TurnResult:
        with stage_events(self.events, Stage.AUDIO, file=str(path)) as end:
            pcm = read_wav(path)
            end["seconds"] = round(len(pcm) / 16000.0, 3)
        return self.handle_audio(pcm)

    def handle_audio(self, pcm16k: np.ndarray, spoken_at: float | None = None) -> TurnResult:
        """One spoken tutor turn: 16 kHz mono int16 samples through the speech engine;
        ``spoken_at`` as for ``handle_heard``."""
        with self._turn():
            return self._handle_audio(pcm16k, spoken_at)

    def _handle_audio(self, pcm16k: np.ndarray, spoken_at: float | None = None) -> TurnResult:
        engine = self.open_engine()
        pcm = np.asarray(pcm16k, dtype=np.int16)
        with stage_events(self.events, Stage.ASR, engine=engine.name) as end:
            utterance = engine.transcribe(pcm)
            rejection = getattr(engine, "last_rejection", None) if not utterance.text else None
            end.update(text=utterance.text, confidence=utterance.confidence, rejection=rejection)
        return self.handle_heard(pcm, utterance, rejection, spoken_at)

    def handle_heard(self, pcm16k: np.ndarray, utterance: Utterance,
                     rejection: str | None = None,
                     spoken_at: float | None = None) -> TurnResult:
        """A spoken turn whose grammar decode (``utterance``, ``rejection``) is made: the one
        way from a decode to the dialogue, for ``handle_audio`` and the live session alike.
        While the dialogue asks for a name, the audio is also decoded as spelled letters
        and the turn is the name they spell when the letters win (``spelling_wins``).
        ``spoken_at``: when the tutor's voice ended (time.monotonic()); the turn is about
        the scene in view then (``_scene_at``)."""
        with self._turn():
            utterance, rejection = self.policy.take_refusal(
                utterance, rejection, self._refused_candidate(rejection))
            if self.policy.awaits_name() and rejection not in NOT_SPEECH:
                utterance, rejection = self._spelled_or_said(
                    np.asarray(pcm16k, dtype=np.int16), utterance, rejection)
            return self.handle_utterance(utterance, rejection=rejection, spoken_at=spoken_at)

    def _refused_candidate(self, rejection: str | None) -> tuple[str, Intent] | None:
        """The sentence the engine refused as too unsure, and its grammar reading: what
        the policy counts refused naming sentences by (``DialoguePolicy.take_refusal``)."""
        if rejection != LOW_CONFIDENCE or self._engine is None:
            return None
        candidate = getattr(self._engine, "last_candidate", "")
        intent = self.grammar().match(candidate) if candidate else None
        return (candidate, intent) if intent is not None else None

    def _spelled_or_said(self, pcm: np.ndarray, utterance: Utterance,
                         rejection: str | None) -> tuple[Utterance, str | None]:
        engine = self.open_engine()
        scores = dict(getattr(engine, "last_scores", {}) or {})
        speller = self._get_speller()
        with stage_events(self.events, Stage.ASR, op="spelling") as end:
            spelled = speller.decode(pcm)
            wins = spelling_wins(utterance, scores, spelled, self.spelling_margin)
            guess = (name_for(spelled.alternatives, self.letter_costs,
                              exclude=self.policy.denied_names()) if wins else None)
            end.update(letters=spelled.letters, normalised=round(spelled.choice_normalised, 3)
                       if spelled.letters else None, chosen=bool(guess),
                       name=guess.name if guess else None)
        if guess is None:
            intent = self.grammar().match(utterance.text) if utterance.text else None
            if intent is not None and intent.name in CHANGING and not utterance.unsure:
                # The tutor was asked to spell or type, and a sentence that changes the
                # store was heard sure instead: as likely spelled letters the grammar forced
                # onto a sentence as said. Held-out names (voices/spelled_heldout/, espeak-ng
                # in babble and clean) had "R, A, K, E" heard as "this is a shoebox" and a
                # spelled "dinosaur" as "this is a bottle", each stored at once; so it is
                # asked about ("Did you say ...?"), never acted on unasked.
                utterance = replace(utterance, unsure=True)
            return utterance, rejection
        return spelled_utterance(guess.name, guess.letters, utterance.seconds), None

    def _get_speller(self) -> SpellingDecoder:
        if self._speller is None:
            settings = getattr(self._engine, "settings", None)
            self._speller = SpellingDecoder(
                settings if isinstance(settings, SphinxSettings) else SphinxSettings())
        return self._speller

    def handle_utterance(self, utterance: Utterance, rejection: str | None = None,
                         spoken_at: float | None = None) -> TurnResult:
        """The tutor's turn as heard: parse and respond (the caller speaks the replies).

        ``rejection``: why the engine gave no text ("silence", "not_in_grammar", ...);
        ``spoken_at``: as for ``handle_heard``.
        """
        with self._lock, self._turn():
            return self._handle_utterance(utterance, rejection, spoken_at)

    def _handle_utterance(self, utterance: Utterance, rejection: str | None,
                          spoken_at: float | None = None) -> TurnResult:
        intent = None
        if utterance.text.strip() and utterance.engine != SPELLED:
            with stage_events(self.events, Stage.NLU, text=utterance.text) as end:
                intent = self._get_parser().parse(
                    utterance.text, known_objects=self._known_objects(),
                    known_relations=self._known_relations())
                end.update(intent=intent.name if intent else None,
                           slots=dict(intent.slots) if intent else {})
        self.history.append(UserTurn(utterance, intent))
        suggestion = self._suggestion(utterance) if self._may_be_typo(utterance, intent) else None
        heard_before = None if self._told_names_left_out else self._listening().heard
        view, presentation = self._scene_at(spoken_at)
        turn = self.policy.respond(intent, utterance, view, presentation=presentation,
                                   rejection=rejection, suggestion=suggestion)
        replies = self._reply([self._with_names_left_out(turn, heard_before)])
        return TurnResult(utterance, intent, tuple(replies))

    def _with_names_left_out(self, turn: SystemTurn,
                             heard_before: tuple[str, ...] | None) -> SystemTurn:
        """``turn``, and once a session, after the turn whose lesson pushed a name out of
        the recogniser's grammar, the sentence saying so: the name is still known, by sight
        and typed, but no longer heard (``names_to_listen_for``)."""
        if heard_before is None or not set(heard_before) & set(self._listening().unheard):
            return turn
        self._told_names_left_out = True
        return replace(turn, text=f"{turn.text} {phrase('names_left_out')}",
                       reply="names_left_out")

    def _may_be_typo(self, utterance: Utterance, intent: Intent | None) -> bool:
        """Worth looking for the sentence typed text was meant to be: nothing was read, or
        a loose reading whose words outside its names are not words of the grammar
        ("thsi is a bok" reads as learning "bok", but "thsi" is no command word). A typo
        inside the name alone ("this is a boox") is the name check's ("Did you mean box?"),
        and a new name in a well-typed sentence ("it is called a kettle") is no typo."""
        if utterance.engine != "typed" or not utterance.text.strip():
            return False
        if intent is None:
            return True
        if intent.confidence >= 1.0:
            return False
        named = {w for value in intent.slots.values() for w in str(value).split()}
        vocabulary = self.grammar().vocabulary()
        return any(w not in vocabulary and w not in named
                   for w in normalize_words(utterance.text))

    def _suggestion(self, utterance: Utterance) -> tuple[str, Intent] | None:
        """The grammar sentence nearest typed text the parser could not read, with its
        reading ("thsi is a bok" -> "this is a book"), for "Did you mean ...?" (issue 15).

        Only typed text: a speech engine returns grammar sentences, or nothing.
        """
        if utterance.engine != "typed" or not utterance.text.strip():
            return None
        parser = self._get_parser()
        suggest = getattr(parser, "suggest", None)
        if suggest is None:          # a parser without typo suggestions
            return None
        with stage_events(self.events, Stage.NLU, op="suggest", text=utterance.text) as end:
            try:
                sentence = suggest(utterance.text, known_objects=self._known_objects(),
                                   known_relations=self._known_relations())
            except ImportError:      # the suggester's module is not installed (yet)
                sentence = None
            intent = None
            if sentence:
                intent = parser.parse(sentence, known_objects=self._known_objects(),
                                      known_relations=self._known_relations())
            end.update(suggestion=sentence if intent is not None else None)
        return (sentence, intent) if intent is not None else None

    # ------------------------------------------------------------------ parts

    def _reply(self, turns: Sequence[SystemTurn]) -> list[SystemTurn]:
        """Record the agent's turns in the transcript; speaking them is the caller's."""
        self.history.extend(turns)
        return list(turns)

    def _known_objects(self) -> tuple[str, ...]:
        return tuple(o.name for o in self.store.objects())

    def _known_relations(self) -> tuple[str, ...]:
        return tuple(name for name, _ in self.store.relations())

    def _base_grammar(self) -> Grammar:
        if self._grammar is None:
            self._grammar = Grammar.load()
        return self._grammar

    def _listening(self):
        """Which taught names the recogniser's grammar holds and which it leaves out
        (``names_to_listen_for``), chosen once per store revision: a turn asks for it up to
        three times, and at 1,000 names each choice queried and sorted them all again."""
        revision = self.store.revision
        if self._listening_at is None or self._listening_at[0] != revision:
            self._listening_at = (revision, names_to_listen_for(
                self.store.names_newest_first(), self._base_grammar().objects))
        return self._listening_at[1]

    def grammar(self):
        """The speech recogniser's grammar: every relation learned so far, and the most
        recently taught object names up to MAX_TAUGHT_NAMES (the same choice as
        ``Grammar.with_taught_names``). The parser reads typed text with every known name."""
        return self._base_grammar().with_vocabulary(self._listening().heard,
                                                    relations=self._known_relations())

    def _get_parser(self):
        if self._parser is None:
            self._parser = IntentParser(self._base_grammar(), settings=self.stages.parser)
        return self._parser

    def _get_perceiver(self):
        if self._perceiver is None:
            self._perceiver = Perceiver(segment_settings=self.stages.segment,
                                        feature_settings=self.stages.features)
        return self._perceiver

    def open_engine(self):
        """The speech engine, opened now if it was not yet (to say at start which engine and
        grammar are in use: ``agent.open_engine().describe()``), its grammar up to date."""
        with self._lock:
            return self._get_engine()

    def _get_engine(self):
        if self._engine is None:
            if self._engine_kind is None:
                raise AudioError("No speech engine is set up, so I can only take typed turns.")
            self._engine = open_engine(self._engine_kind, grammar=self.grammar(),
                                       **self.stages.engine_options(self._engine_kind))
            self._engine_vocabulary = self._vocabulary()
            self._owned.callback(self._engine.close)
        elif self._vocabulary() != self._engine_vocabulary:
            # The grammar grows with every learned name, so a new name can be heard next turn.
            with stage_events(self.events, Stage.ASR, op="set_grammar") as end:
                end["unusable"] = list(self._engine.set_grammar(self.grammar()))
                # Known names the grammar leaves out (heard only when typed), for the log.
                end["not_listened_for"] = len(self._listening().unheard)
            self._engine_vocabulary = self._vocabulary()
        return self._engine

    def _vocabulary(self) -> tuple:
        return (self._listening().heard, self._known_relations())
