"""Decoding an utterance while the endpointer still waits for the tutor to go on.

With voice activity, an utterance's audio is settled ``kept_silence_ms`` after its last
voiced frame (the endpointer keeps that much closing silence), but it only ends the
utterance after ``end_silence_ms``, in case the tutor was just pausing. ``Prehearing``
decodes the settled audio in that wait, so the end silence and the decode overlap: when
the utterance ends, its text is ready (or nearly). The final decode of a voice-activity
utterance is the decode of exactly the samples the endpointer returns, on the grammar
the engine has when the turn is handled, the same as ``transcribe`` on them; a decode
made in advance is used only when both are what it decoded (the samples are compared,
the grammar object is the engine's), otherwise the utterance is decoded again.

Ending early: when the decode in advance is a whole sentence that no longer sentence of the
grammar starts with ("what is this"; not "yes", which goes on as "yes it is"), and the
turn would act on it without asking "Did you say ...?" (``is_final``), the endpointer ends
the utterance then (``complete``, ``capture.utterances``' ``ends_early``)
instead of waiting out the rest of its closing silence. The samples are the same either
way; only a tutor who pauses inside a sentence, after words that decode as such a sentence,
is heard differently: ``kille-voice bench endpoint`` counts those.

With push-to-talk the audio settles while the key is still down (``PushToTalkRecorder``),
and the release finds its decode made.

PocketSphinx is not thread-safe (and holds the GIL while it decodes), so every decode of
the session goes through ``hear``'s lock: one at a time, and the engine's grammar is
brought up to date (``Agent.open_engine``) only between decodes.

Measured with ``kille-voice bench live`` (see its docstring and the README's figures).
"""

from __future__ import annotations

import threading
from dataclasses import dataclass, field
from typing import Any, Callable

import numpy as np

from kille_voice.events import stage_events
from kille_voice.messages import Stage, Utterance


@dataclass(eq=False)
class _Decode:
    """One decode made in advance: its samples and, once done, what it heard."""

    segment: Any
    pcm16k: np.ndarray
    done: threading.Event = field(default_factory=threading.Event)
    grammar: Any = None
    utterance: Utterance | None = None
    rejection: str | None = None
    final: bool = False        # the turn can go ahead on it at once (``is_final``)


_STOP = object()


class Prehearing:
    """``start(segment)`` decodes in advance on a worker thread; ``hear(pcm16k)`` gives the
    utterance (the one decoded in advance when it applies) and why it is empty, if it is.

    ``open_engine`` is ``Agent.open_engine`` (the engine, its grammar up to date);
    ``events`` gets the ASR stage's start and end, as ``Agent.handle_audio`` reports them;
    ``acts_without_asking(intent)`` says whether the dialogue acts on an unsure decode of
    that intent without asking "Did you say ...?" first (``confirm.asks_when_unsure``).
    """

    def __init__(self, open_engine: Callable[[], Any], events: Callable[[Any], None],
                 acts_without_asking: Callable[[str], bool] = lambda intent: False):
        self._open_engine = open_engine
        self._events = events
        self._acts_without_asking = acts_without_asking
        self._decoding = threading.Lock()       # one decode at a time, on any thread
        self._wake = threading.Condition()
        self._next: Any = None                  # a _Decode to make, or _STOP
        self._last: _Decode | None = None       # the latest decode started in advance
        self.used = 0                           # decodes made in advance that were used
        self._thread = threading.Thread(target=self._run, name="kille-prehear", daemon=True)
        self._thread.start()

    def start(self, segment) -> None:
        """Decode ``segment`` (a settled ``SpeechSegment``) in advance; a decode asked for
        earlier that has not begun is dropped (its speech went on)."""
        job = _Decode(segment, segment.pcm16k())
        with self._wake:
            if self._next is _STOP:
                return
            if isinstance(self._next, _Decode):
                self._next.done.set()          # never made: whoever waits decodes itself
            self._next = job
            self._last = job
            self._wake.notify()

    def complete(self, segment) -> bool:
        """Whether the utterance whose settled audio is ``segment`` can end now: its decode
        in advance is done and ``is_final`` ("what is this", not "yes", which goes on as
        "yes it is"). The endpointer then ends it instead of waiting out its closing
        silence (``capture.utterances``' ``ends_early``); ``hear`` gives that same decode."""
        with self._wake:
            job = self._last
        return job is not None and job.segment is segment and job.done.is_set() and job.final

    def hear(self, pcm16k: np.ndarray) -> tuple[Utterance, str | None]:
        """The utterance in ``pcm16k`` and, when its text is empty, the engine's reason."""
        pcm = np.asarray(pcm16k, dtype=np.int16)
        with self._wake:
            job = self._last
        if job is not None and not np.array_equal(job.pcm16k, pcm):
            job = None
        if job is not None and self._thread.is_alive():
            job.done.wait()
        with self._decoding:
            engine = self._open_engine()
            with stage_events(self._events, Stage.ASR, engine=engine.name) as end:
                if (job is not None and job.utterance is not None
                        and job.grammar is engine.grammar):
                    utterance, rejection = job.utterance, job.rejection
                    self.used += 1
                    end["in_advance"] = True
                else:
                    utterance, rejection = self._decode(engine, pcm)
                end.update(text=utterance.text, confidence=utterance.confidence,
                           rejection=rejection)
        return utterance, rejection

    def close(self) -> None:
        with self._wake:
            self._next = _STOP
            self._wake.notify()
        self._thread.join(timeout=10)

    def __enter__(self) -> "Prehearing":
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    @staticmethod
    def _decode(engine, pcm: np.ndarray) -> tuple[Utterance, str | None]:
        utterance = engine.transcribe(pcm)
        rejection = getattr(engine, "last_rejection", None) if not utterance.text else None
        return utterance, rejection

    def _run(self) -> None:
        while True:
            with self._wake:
                while self._next is None:
                    self._wake.wait()
                job, self._next = self._next, None
            if job is _STOP:
                return
            try:
                with self._decoding:
                    engine = self._open_engine()
                    job.grammar = engine.grammar
                    job.utterance, job.rejection = self._decode(engine, job.pcm16k)
                    job.final = is_final(job.utterance, job.grammar,
                                         self._acts_without_asking)
            except Exception:
                # hear() decodes again, and its decode reports the error (a KilleError as
                # a notice, anything else as the bug it is) on the dialogue thread.
                job.utterance = None
            finally:
                job.done.set()


def is_final(utterance: Utterance, grammar,
             acts_without_asking: Callable[[str], bool] = lambda intent: False) -> bool:
    """Whether the turn can go ahead on ``utterance`` without waiting for more speech: a
    whole sentence of ``grammar`` that no longer sentence starts with, either sure or
    unsure but of an intent the dialogue acts on without asking (a question: it is
    answered at once anyway). An unsure request waits: it is asked about ("Did you say
    ...?"), and that question must not meet the rest of a sentence the tutor was still
    saying. Sure decodes alone were tried first: none of the clean espeak-ng fixtures, nor
    ``bench live``'s clip, decodes as sure, so the endpointer hardly ever ended early
    (``kille-voice bench endpoint``: 1 of the 100 fixtures; README)."""
    continues = getattr(grammar, "continues", None)
    if not (utterance.text and utterance.in_grammar) or continues is None:
        return False
    if continues(utterance.text):
        return False
    if not utterance.unsure:
        return True
    intent = grammar.match(utterance.text)
    return intent is not None and acts_without_asking(intent.name)
