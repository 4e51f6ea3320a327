"""Audio in from a microphone: capture, push-to-talk and voice-activity endpointing.

The microphone is captured at the device's own rate (many cards refuse 16 kHz) and each
finished utterance is resampled to 16 kHz mono int16 in one piece with ``wavio.to_pcm16k``,
so a spoken sentence reaches the recogniser exactly as a WAV file would: the same
resampler, and no seams at block boundaries.

Everything that decides *when* speech starts and ends (``VoiceActivityEndpointer``,
``PushToTalk``) is a plain state machine over samples and timestamps, fed by whichever
``AudioInput`` is present: ``Microphone`` (sounddevice/PortAudio) or ``WavPlayback``, which
stands in for the microphone in tests and demos with real recorded audio.
"""

from __future__ import annotations

import queue
import time
from collections import deque
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Callable, Iterator, Protocol

import numpy as np

from kille_voice.audio.wavio import read_wav_native, to_pcm16k
from kille_voice.errors import AudioError

NO_MICROPHONE = "No microphone found, so type your sentences instead."


class AudioInput(Protocol):
    """A source of mono float32 blocks at ``rate`` Hz (a microphone or a stand-in)."""

    rate: int

    def read(self, timeout: float = 0.1) -> np.ndarray | None:
        """The next block, or None when nothing arrived within ``timeout`` seconds."""


# --------------------------------------------------------------------------- devices

def find_input_device(device: int | str | None = None) -> dict:
    """PortAudio's description of the input device to use; AudioError when there is none."""
    import sounddevice as sd

    try:
        info = sd.query_devices(device, kind="input")
    except (sd.PortAudioError, ValueError) as exc:
        raise AudioError(_no_microphone(exc)) from None
    if not info or int(info.get("max_input_channels", 0)) < 1:
        raise AudioError(NO_MICROPHONE)
    return dict(info)


def _no_microphone(exc: Exception) -> str:
    # PortAudio says "Error querying device -1" when there is no default input at all.
    detail = str(exc).strip().rstrip(".")
    return f"No microphone found ({detail}), so type your sentences instead."


def _capture_rate(sd, device, info: dict) -> int:
    """16 kHz when the device takes it, else its own default rate.

    At 16 kHz the recogniser gets the samples as they came, with no resampling of ours in
    between (issue 18: on the virtual microphone, a 16 kHz clip captured at 44.1 kHz and
    resampled back was heard as "do you know what this is" in one play and "... it is" in
    the next, where the file gives "it is"). Many cards refuse 16 kHz; they keep their own
    rate and ``wavio.to_pcm16k`` resamples each utterance in one piece.
    """
    try:
        sd.check_input_settings(device=device, samplerate=16000, channels=1, dtype="float32")
        return 16000
    except Exception:      # PortAudioError or ValueError: the device refuses 16 kHz
        return int(info.get("default_samplerate") or 16000)


class Microphone:
    """The default (or a chosen) input device, captured at its own rate in mono.

    Opening happens in ``__enter__``, never in the constructor; a missing device raises
    ``AudioError`` with one sentence the agent can say before falling back to typing.
    """

    def __init__(self, device: int | str | None = None, block_ms: int = 30,
                 max_queued_s: float = 5.0):
        if not 5 <= block_ms <= 500:
            raise ValueError("block_ms must be between 5 and 500")
        self.device = device
        self.block_ms = block_ms
        self.max_queued_s = max_queued_s
        self.rate = 0
        self.name = ""
        self.overflows = 0
        self._stream = None
        self._blocks: queue.Queue[np.ndarray] = queue.Queue()

    def __enter__(self) -> "Microphone":
        import sounddevice as sd

        info = find_input_device(self.device)
        self.rate = _capture_rate(sd, self.device, info)
        self.name = str(info.get("name", "microphone"))
        blocksize = max(1, self.rate * self.block_ms // 1000)
        self._blocks = queue.Queue(maxsize=max(1, int(self.max_queued_s * 1000 / self.block_ms)))
        try:
            self._stream = sd.InputStream(samplerate=self.rate, blocksize=blocksize,
                                          device=self.device, channels=1, dtype="float32",
                                          callback=self._callback)
            self._stream.start()
        except (sd.PortAudioError, ValueError) as exc:
            self._close_stream()
            raise AudioError(f"The microphone {self.name!r} cannot be opened "
                             f"({str(exc).rstrip('.')}).") from None
        return self

    def __exit__(self, *exc) -> None:
        self._close_stream()

    def _close_stream(self) -> None:
        stream, self._stream = self._stream, None
        if stream is not None:
            try:
                stream.stop()
            finally:
                stream.close()

    def _callback(self, indata, frames, time_info, status) -> None:
        # PortAudio's thread: copy and hand over, never block. When the consumer falls
        # behind, the oldest audio goes first (the newest is what the tutor is saying now).
        if status:
            self.overflows += 1
        block = indata[:, 0].copy()
        try:
            self._blocks.put_nowait(block)
        except queue.Full:
            try:
                self._blocks.get_nowait()
            except queue.Empty:
                pass
            self._blocks.put_nowait(block)

    def read(self, timeout: float = 0.1) -> np.ndarray | None:
        try:
            return self._blocks.get(timeout=timeout)
        except queue.Empty:
            return None


class WavPlayback:
    """A WAV file (or samples) delivered in blocks the way a microphone delivers them.

    ``realtime=True`` paces the blocks at the audio's own speed, for demos; tests run it
    as fast as the consumer reads. After the audio, ``trailing_silence_s`` of digital
    silence follows so an endpointer sees the speech end, then ``read`` returns None.
    """

    def __init__(self, source: str | Path | np.ndarray, rate: int | None = None,
                 block_ms: int = 30, realtime: bool = False, trailing_silence_s: float = 1.0):
        if isinstance(source, (str, Path)):
            samples, native = read_wav_native(source)
            self.samples = samples.mean(axis=1).astype(np.float32)
            self.rate = native
        else:
            if rate is None:
                raise ValueError("rate is required when samples are given")
            x = np.asarray(source)
            self.samples = (x.astype(np.float32) / 32768.0 if x.dtype == np.int16
                            else x.astype(np.float32))
            self.rate = int(rate)
        pad = np.zeros(int(trailing_silence_s * self.rate), np.float32)
        self.samples = np.concatenate([self.samples, pad])
        self.block = max(1, self.rate * block_ms // 1000)
        self.realtime = realtime
        self._pos = 0
        self._started = 0.0

    @property
    def finished(self) -> bool:
        return self._pos >= len(self.samples)

    def read(self, timeout: float = 0.1) -> np.ndarray | None:
        if self.finished:
            return None
        if self.realtime:
            if not self._started:
                self._started = time.monotonic()
            due = self._started + self._pos / self.rate
            wait = due - time.monotonic()
            if wait > timeout:
                time.sleep(timeout)
                return None
            if wait > 0:
                time.sleep(wait)
        block = self.samples[self._pos:self._pos + self.block]
        self._pos += self.block
        return block


# ------------------------------------------------------------------------ endpointing

@dataclass(frozen=True)
class EndpointerSettings:
    """When a stretch of audio counts as one utterance.

    The detector is energy against a noise floor, the quietest frame of the last
    ``floor_window_s`` (minimum statistics): a frame is speech when it is ``margin_db``
    louder than the floor and louder than ``min_dbfs``. Steady noise that switches on (a
    fan, a hum) first looks loud, but the floor catches up within the window, and a stretch
    whose loudness hardly varies (``min_variation_db`` between its 10th and 90th percentile
    frame) is not speech: syllables make speech rise and fall by 10 dB and more.
    """

    frame_ms: int = 30
    margin_db: float = 9.0
    min_dbfs: float = -50.0
    start_ms: int = 90            # this much speech in a row opens an utterance
    end_silence_ms: int = 600     # this much non-speech closes it
    pre_roll_ms: int = 300        # kept from before the start: soft onsets ("f", "th")
    min_speech_ms: int = 200      # shorter voiced stretches are clicks and coughs
    max_utterance_s: float = 15.0
    floor_window_s: float = 1.5
    min_variation_db: float = 6.0
    # Closing silence handed to the recogniser with the utterance (recorded anyway while
    # the endpointer waits for end_silence_ms; at most settle_silence_ms, so the decode in
    # advance can start). The gate was fitted on files, which end about 0.5 s after the
    # voice, and scores per frame, silence included: the 279 known-name sentences of
    # audio_fixtures/ and voices/known played through ``utterances`` kept 180 right (intent
    # and slots; 17 accepted wrong) at 150 ms and 188 (23 wrong) at 300 ms, against 203 (29)
    # for the files; 2 of 48 off-grammar through at both; the 30 clean fixtures came out as
    # their file's text 21 and 26 times. A first sweep on 8 fixtures (6 of 8 agreeing at
    # each of 150/300/450/600 ms) had kept 150.
    kept_silence_ms: int = 300
    # Silence after which an utterance counts as settled (``take_settled``) and the live
    # session decodes it while the endpointer waits on to ``end_silence_ms``. Its audio is
    # fixed from ``kept_silence_ms`` on; waiting longer spares decodes of a sentence that
    # goes on after a pause (a decode holds the CPU the rest of the sentence is captured
    # with), and the decode has ``end_silence_ms - settle_silence_ms`` to finish unseen.
    # Decodes of a sentence that then went on, at 150/240/300/420 ms: 11/2/1/1 in the 100
    # spoken fixtures, 32/9/7/3 in the 185 voices/known clips (chosen on these two), and
    # 5/1/1/0 in the 11 human recordings (audio_fixtures/human, not looked at to choose).
    settle_silence_ms: int = 300
    # End a settled utterance at once when its decode in advance is a whole sentence that
    # cannot go on and the turn acts on without asking (``utterances``' ``ends_early``,
    # live.prehear), instead of after end_silence_ms. ``kille-voice bench endpoint``: it
    # ended 14 of the 100 spoken fixtures and 65 of 191 voices/known clips early, and changed
    # what was heard in none; 1 of 36 off-grammar clips, unchanged (with 150 ms kept, one
    # came out as the question "is the car close to the cup"); on data nothing was written
    # for: 19 of 72 audio_fixtures/paused clips (a pause inside the sentence; seen before
    # unsure questions were let in, so not fully held out), one changed ("what is ... this"
    # heard as "what is it": the same question), and 2 of 6 human recordings, none changed.
    end_on_final_sentence: bool = True

    def __post_init__(self) -> None:
        if not 0.2 <= self.floor_window_s <= 30:
            raise ValueError("floor_window_s must be between 0.2 and 30 seconds")
        if not 10 <= self.frame_ms <= 100:
            raise ValueError("frame_ms must be between 10 and 100")
        if self.margin_db <= 0:
            raise ValueError("margin_db must be positive")
        if not -120 < self.min_dbfs < 0:
            raise ValueError("min_dbfs must be between -120 and 0")
        for name in ("start_ms", "end_silence_ms", "pre_roll_ms", "min_speech_ms",
                     "kept_silence_ms", "settle_silence_ms"):
            if getattr(self, name) < 0:
                raise ValueError(f"{name} must not be negative")
        if self.settle_silence_ms < self.kept_silence_ms:
            raise ValueError("settle_silence_ms must be at least kept_silence_ms (before "
                             "that the utterance's audio is not yet complete)")
        if self.max_utterance_s <= 0:
            raise ValueError("max_utterance_s must be positive")


@dataclass(frozen=True, eq=False)
class SpeechSegment:
    """One endpointed utterance: native-rate samples and where it lies in the stream."""

    samples: np.ndarray          # float32 mono at ``rate``
    rate: int
    start_s: float
    end_s: float                 # end of speech (before the closing silence)
    # Ended on the settled audio before the closing silence was over (``end_settled``).
    ended_early: bool = False

    def pcm16k(self) -> np.ndarray:
        """The utterance as the recognisers take it: int16, 16 kHz, mono."""
        return to_pcm16k(self.samples, self.rate)


class VoiceActivityEndpointer:
    """Cuts a continuous stream into utterances; feed it blocks of any size.

    ``feed`` returns the utterances that ended inside the block; ``flush`` ends the one in
    progress (end of stream). Times are seconds since the first sample fed.

    ``take_settled()`` gives an utterance's audio once it is settled: from
    ``kept_silence_ms`` of silence after the speech on, the samples ``feed`` will return
    for it are fixed, though the endpointer waits ``end_silence_ms`` before it ends the
    utterance; it is offered after ``settle_silence_ms``. A listener may start decoding
    then; if speech resumes the utterance goes on and the settled audio is not what
    ``feed`` returns (compare the samples).
    """

    def __init__(self, rate: int, settings: EndpointerSettings = EndpointerSettings()):
        if rate <= 0:
            raise ValueError("rate must be positive")
        self.rate = int(rate)
        self.settings = settings
        self.frame = max(1, self.rate * settings.frame_ms // 1000)
        self._pending = np.zeros(0, np.float32)
        self._frames_seen = 0
        self._floor_db: float | None = None
        self._recent: deque[float] = deque(
            maxlen=max(2, int(settings.floor_window_s * 1000 / settings.frame_ms)))
        self._energies: list[float] = []     # every frame of the utterance, from its onset
        self._run_energy: deque[float] = deque(maxlen=max(1, settings.start_ms // settings.frame_ms))
        self._history: deque[np.ndarray] = deque(
            maxlen=max(1, settings.pre_roll_ms // settings.frame_ms))
        self._speech: list[np.ndarray] = []
        self._in_speech = False
        self._run = 0            # consecutive speech frames (before start)
        self._silence = 0        # consecutive non-speech frames (inside an utterance)
        self._voiced = 0
        self._start_frame = 0
        self._last_voiced_frame = 0
        self._settled: SpeechSegment | None = None
        self._open_settled: SpeechSegment | None = None   # settled, taken or not
        self._opened = 0         # utterances opened so far

    @property
    def in_speech(self) -> bool:
        return self._in_speech

    @property
    def noise_floor_dbfs(self) -> float | None:
        return self._floor_db

    @property
    def last_voiced_end(self) -> int | None:
        """The sample (counted from the first one fed) just after the last voiced frame of
        any utterance so far; None while no utterance has opened."""
        return None if self._opened == 0 else (self._last_voiced_frame + 1) * self.frame

    def feed(self, block: np.ndarray) -> list[SpeechSegment]:
        x = np.asarray(block)
        x = x.astype(np.float32) / 32768.0 if x.dtype == np.int16 else x.astype(np.float32)
        if x.ndim == 2:
            x = x.mean(axis=1)
        data = np.concatenate([self._pending, x])
        done: list[SpeechSegment] = []
        n = len(data) // self.frame
        for i in range(n):
            segment = self._step(data[i * self.frame:(i + 1) * self.frame])
            if segment is not None:
                done.append(segment)
        self._pending = data[n * self.frame:]
        return done

    def take_settled(self) -> SpeechSegment | None:
        """The utterance in progress, once its audio is settled (see the class); None
        before that, and after it was taken once."""
        settled, self._settled = self._settled, None
        return settled

    def end_settled(self, settled: SpeechSegment) -> SpeechSegment | None:
        """End the utterance in progress now, without waiting out ``end_silence_ms``, if
        ``settled`` (from ``take_settled``) is still its audio: no speech since. Returns the
        utterance (``settled``'s samples, marked ``ended_early``), or None when speech went
        on."""
        if not self._in_speech or self._open_settled is not settled:
            return None
        return replace(self._close(), ended_early=True)

    def discard(self) -> None:
        """Forget the utterance in progress (the agent's own voice); the noise floor stays."""
        self._settled = self._open_settled = None
        self._speech, self._energies, self._in_speech = [], [], False
        self._run, self._silence, self._voiced = 0, 0, 0
        self._run_energy.clear()
        self._history.clear()
        self._pending = np.zeros(0, np.float32)

    def flush(self) -> list[SpeechSegment]:
        segment = self._close() if self._in_speech else None
        self._pending = np.zeros(0, np.float32)
        return [segment] if segment is not None else []

    def _step(self, frame: np.ndarray) -> SpeechSegment | None:
        s = self.settings
        index = self._frames_seen
        self._frames_seen += 1
        energy = float(10.0 * np.log10(np.mean(frame.astype(np.float64) ** 2) + 1e-12))
        self._recent.append(energy)
        self._floor_db = min(self._recent)
        voiced = energy > max(self._floor_db + s.margin_db, s.min_dbfs)
        start_frames = max(1, s.start_ms // s.frame_ms)
        if not self._in_speech:
            self._history.append(frame)
            self._run = self._run + 1 if voiced else 0
            if voiced:
                self._run_energy.append(energy)
            else:
                self._run_energy.clear()
            if self._run >= start_frames:
                self._in_speech = True
                self._opened += 1
                self._speech = list(self._history)
                self._start_frame = index - len(self._history) + 1
                self._voiced = self._run
                self._energies = list(self._run_energy)
                self._last_voiced_energy = len(self._energies)
                self._silence = 0
                self._last_voiced_frame = index
                self._history.clear()
            return None
        self._speech.append(frame)
        self._energies.append(energy)
        if voiced:
            self._voiced += 1
            self._last_voiced_energy = len(self._energies)
            self._silence = 0
            self._last_voiced_frame = index
            self._settled = self._open_settled = None   # speech resumed: what was settled is not
        else:
            self._silence += 1
            if self._silence == max(self._kept_frames(),
                                    self.settings.settle_silence_ms // s.frame_ms):
                self._settled = self._open_settled = self._segment()
        too_long = len(self._speech) * s.frame_ms >= s.max_utterance_s * 1000
        if self._silence * s.frame_ms >= s.end_silence_ms or too_long:
            return self._close()
        return None

    def _kept_frames(self) -> int:
        return max(1, self.settings.kept_silence_ms // self.settings.frame_ms)

    def _segment(self) -> SpeechSegment | None:
        """The utterance in progress as it would be returned now, or None if it would be
        dropped (too little voicing, or steady noise)."""
        s = self.settings
        start, last = self._start_frame, self._last_voiced_frame
        spoken = self._energies[:self._last_voiced_energy]
        steady = len(spoken) > 2 and float(
            np.percentile(spoken, 90) - np.percentile(spoken, 10)) < s.min_variation_db
        if self._voiced * s.frame_ms < s.min_speech_ms or steady:
            return None
        # Keep the closing silence: recognisers want to hear the sentence end.
        keep = (last - start + 1) + self._kept_frames()
        samples = np.concatenate(self._speech[:keep]).astype(np.float32)
        seconds = self.frame / self.rate
        return SpeechSegment(samples=samples, rate=self.rate, start_s=start * seconds,
                             end_s=(last + 1) * seconds)

    def _close(self) -> SpeechSegment | None:
        segment = self._open_settled or self._segment()
        self._settled = self._open_settled = None
        self._speech, self._in_speech, self._run, self._silence, self._voiced = [], False, 0, 0, 0
        return segment


def endpoint(samples: np.ndarray, rate: int, settings: EndpointerSettings = EndpointerSettings(),
             block: int = 1024) -> list[SpeechSegment]:
    """All utterances in a recording, fed in microphone-sized blocks."""
    vad = VoiceActivityEndpointer(rate, settings)
    found: list[SpeechSegment] = []
    for i in range(0, len(samples), block):
        found.extend(vad.feed(samples[i:i + block]))
    return found + vad.flush()


# ----------------------------------------------------------------------- push-to-talk

@dataclass(frozen=True)
class PushToTalkSettings:
    """How key presses become talking.

    A terminal reports no key releases, only presses and, while a key is held, the
    keyboard's auto-repeat (first repeat after 250-660 ms, then every 30-100 ms). So: a
    press followed by repeats is a hold, and talking ends when the repeats stop; a single
    press with no repeat toggles talking on, and the next press toggles it off.
    """

    repeat_window_s: float = 0.75   # longer than the slowest common auto-repeat delay
    # Closing silence kept after the last voiced sound: a key let go later adds none, so
    # the audio is settled (and decoded in advance, live.prehear) this long after the
    # tutor stops speaking, while the key is still down. The recogniser's gate was fitted
    # on files, which end 0.47-0.59 s after the voice: the 279 known-name sentences of
    # audio_fixtures/ and voices/known cut this long after their last voiced frame kept
    # 190 (300 ms), 200 (450 ms), 201 (600 ms) of the whole files' 203 right (intent and
    # slots), with 4 of 48 off-grammar through as for the files (2 at 300 ms).
    kept_silence_ms: int = 450
    # Audio kept after the release: what was said just before the key went up is still on
    # its way through the device (PulseAudio and PortAudio buffers). On the virtual
    # microphone (tests/test_audio_devices.py), a tap at the very end of a clip lost its last
    # word in 1 of 3 turns without it; 150 ms is several device periods and costs 150 ms,
    # except after a tutor who had been quiet for kept_silence_ms: nothing is waited for.
    release_tail_ms: int = 150

    def __post_init__(self) -> None:
        if not 0.05 <= self.repeat_window_s <= 5.0:
            raise ValueError("repeat_window_s must be between 0.05 and 5 seconds")
        if not 0 <= self.release_tail_ms <= 2000:
            raise ValueError("release_tail_ms must be between 0 and 2000")
        if not 0 <= self.kept_silence_ms <= 5000:
            raise ValueError("kept_silence_ms must be between 0 and 5000")


class PushToTalk:
    """Key presses and clock ticks in, "talking or not" out; ``ended`` marks each release."""

    IDLE, PENDING, HELD, TOGGLED = "idle", "pending", "held", "toggled"

    def __init__(self, settings: PushToTalkSettings = PushToTalkSettings()):
        self.settings = settings
        self.state = self.IDLE
        self._last_press = -1e9
        self._ended = 0
        self._repeat_gaps: deque[float] = deque(maxlen=8)   # the keyboard's auto-repeat

    @property
    def talking(self) -> bool:
        return self.state != self.IDLE

    def press(self, t: float) -> None:
        gap = t - self._last_press
        window = self.settings.repeat_window_s
        self._last_press = t
        if self.state == self.IDLE:
            if gap > window:          # a repeat of the key that just stopped talking is ignored
                self.state = self.PENDING
        elif self.state == self.PENDING:
            self.state = self.HELD if gap <= window else self.TOGGLED
            if self.state == self.TOGGLED:   # a second, separate press: stop
                self._stop()
            self._repeat_gaps.clear()        # that gap was the repeat delay, not the rate
        elif self.state == self.TOGGLED:
            self._stop()
        elif self.state == self.HELD:        # a repeat: learn the rate, keep talking
            if gap > 0.005:                  # keys read in one burst share a timestamp
                self._repeat_gaps.append(gap)

    def release_after_s(self) -> float:
        """How long without a repeat means the held key was let go.

        Once the repeat rate is known (every 30-100 ms), five missed repeats are enough,
        which hands the utterance over in ~0.2 s instead of the full repeat window.
        """
        window = self.settings.repeat_window_s
        if len(self._repeat_gaps) < 2:
            return window
        return max(0.2, min(window, 5 * float(np.median(self._repeat_gaps))))

    def tick(self, t: float) -> None:
        quiet_for = t - self._last_press
        if self.state == self.PENDING and quiet_for > self.settings.repeat_window_s:
            self.state = self.TOGGLED
        elif self.state == self.HELD and quiet_for > self.release_after_s():
            self._stop()

    def _stop(self) -> None:
        self.state = self.IDLE
        self._ended += 1

    def take_ended(self) -> int:
        """How many talk spells ended since the last call."""
        ended, self._ended = self._ended, 0
        return ended


class PushToTalkRecorder:
    """Collects audio while ``PushToTalk`` says talking; yields a segment on each release.

    The segment runs from the press to ``kept_silence_ms`` after the last voiced sound
    (the voice-activity endpointer's frames, fed the same audio), or to the end of the
    release tail when that comes first or nothing was voiced. So its samples are fixed once
    the tutor has been quiet that long with the key still down: ``take_settled`` then
    offers them, the way ``VoiceActivityEndpointer.take_settled`` does, and unless speech
    went on, the release yields that same object at once, without the release tail.
    """

    def __init__(self, rate: int, ptt: PushToTalk | None = None,
                 endpointer: EndpointerSettings = EndpointerSettings()):
        self.rate = rate
        self.ptt = ptt or PushToTalk()
        self._endpointer = endpointer
        self._voice = VoiceActivityEndpointer(rate, endpointer)
        self._blocks: list[np.ndarray] = []
        self._recorded = 0        # samples in _blocks
        self._elapsed = 0.0
        self._start = 0.0
        self._tail_left = 0       # samples still to keep after a release; 0: not closing
        self._settled: SpeechSegment | None = None        # offered, not taken yet
        self._open_settled: SpeechSegment | None = None   # the spell's settled audio
        self._settled_at: int | None = None               # its last voiced sample

    def take_settled(self) -> SpeechSegment | None:
        settled, self._settled = self._settled, None
        return settled

    def feed(self, block: np.ndarray, t: float) -> list[SpeechSegment]:
        self.ptt.tick(t)
        out: list[SpeechSegment] = []
        block = np.asarray(block, np.float32)
        at = self._elapsed
        self._elapsed += len(block) / self.rate
        if self.ptt.take_ended() and self._blocks and not self._tail_left:
            if self._is_settled():
                # Quiet for kept_silence_ms before the key went up: the audio still on its
                # way is more of that quiet, and the segment is already complete.
                out.append(self._segment())
            else:
                self._tail_left = max(1, self.rate * self.ptt.settings.release_tail_ms // 1000)
        if self._tail_left:
            keep = block[:self._tail_left]
            self._record(keep)
            self._tail_left -= len(keep)
            if self._tail_left > 0:
                return out
            out.append(self._segment())
            at += len(keep) / self.rate
            block = block[len(keep):]
        if self.ptt.talking and len(block):
            if not self._blocks:
                self._start = at
            self._record(block)
        return out

    def _kept_end(self) -> int | None:
        """Where the spell's audio ends once settled; None while nothing was voiced."""
        voiced = self._voice.last_voiced_end
        if voiced is None:
            return None
        return voiced + self.rate * self.ptt.settings.kept_silence_ms // 1000

    def _record(self, block: np.ndarray) -> None:
        self._blocks.append(block)
        self._recorded += len(block)
        self._voice.feed(block)
        end = self._kept_end()
        if end is None or end > self._recorded or self._settled_at == self._voice.last_voiced_end:
            return
        self._settled_at = self._voice.last_voiced_end
        self._settled = self._open_settled = self._cut(end)

    def _cut(self, end: int) -> SpeechSegment:
        samples = np.concatenate(self._blocks)[:end]
        return SpeechSegment(samples=samples, rate=self.rate, start_s=self._start,
                             end_s=self._start + len(samples) / self.rate)

    def _is_settled(self) -> bool:
        """The spell's audio settled and nothing was voiced since."""
        return (self._open_settled is not None
                and self._settled_at == self._voice.last_voiced_end)

    def _segment(self) -> SpeechSegment:
        end = self._kept_end()
        if self._is_settled():
            segment = self._open_settled            # no speech since it settled
        else:
            segment = self._cut(self._recorded if end is None else min(end, self._recorded))
        self._blocks, self._recorded = [], 0
        self._voice = VoiceActivityEndpointer(self.rate, self._endpointer)
        self._settled = self._open_settled = self._settled_at = None
        return segment


def utterances(source: AudioInput, settings: EndpointerSettings = EndpointerSettings(),
               stop: Callable[[], bool] = lambda: False, *, ptt: PushToTalk | None = None,
               muted: Callable[[], bool] = lambda: False,
               on_listening: Callable[[bool], None] = lambda active: None,
               on_settled: Callable[[SpeechSegment], None] = lambda segment: None,
               ends_early: Callable[[SpeechSegment], bool] = lambda segment: False,
               clock: Callable[[], float] = time.monotonic) -> Iterator[SpeechSegment]:
    """Utterances from a live input until ``stop()`` or the input runs dry: THE listening loop.

    ``kille-voice run`` (``live.listen``), the device tests and ``bench live`` all listen
    through this one function. Without ``ptt`` the voice-activity endpointer cuts the
    stream; with it, ``PushToTalk`` (fed key presses by someone else) does.

    ``muted()`` is true while the agent's own reply plays: those blocks are dropped, and
    an utterance the endpointer had opened is discarded, so a reply heard through the room
    is never taken, whole or in part, as the tutor's speech. ``on_listening`` hears when an
    utterance starts and ends. ``on_settled`` gets an utterance as soon as its audio is
    settled (``VoiceActivityEndpointer.take_settled``, ``PushToTalkRecorder.take_settled``),
    before it is yielded. With voice activity, ``ends_early(settled)`` is asked after every
    block until the utterance ends: true ends it then, with that audio, instead of after
    ``end_silence_ms`` (the session says so when the decode in advance is a whole sentence
    that cannot go on: ``live.prehear``). Errors of the input (an unplugged device)
    propagate.
    """
    vad = VoiceActivityEndpointer(source.rate, settings)
    recorder = PushToTalkRecorder(source.rate, ptt, settings) if ptt is not None else None
    hearing = False
    waiting: SpeechSegment | None = None     # settled, while the endpointer waits on
    while not stop():
        block = source.read(0.1)
        if block is None:
            if getattr(source, "finished", False):
                break
            continue
        if muted():
            if recorder is None and vad.in_speech:
                vad.discard()
            if hearing and recorder is None:
                hearing = False
                on_listening(False)
            continue
        found = recorder.feed(block, clock()) if recorder else vad.feed(block)
        settled = (recorder or vad).take_settled()
        if settled is not None and not found:
            on_settled(settled)
            waiting = settled if recorder is None else None
        if found:
            waiting = None
        elif waiting is not None and settings.end_on_final_sentence and ends_early(waiting):
            ended = vad.end_settled(waiting)
            waiting = None
            if ended is not None:
                found = [ended]
        active = recorder.ptt.talking if recorder else vad.in_speech
        if active != hearing:
            hearing = active
            on_listening(active)
        yield from found
    if recorder is None:
        yield from vad.flush()
