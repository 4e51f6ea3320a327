"""Build audio_fixtures/paused/: grammar sentences spoken with one hesitation pause inside.

Each clip is one whole sentence of grammars/kille.jsgf (object names from
grammars/objects.txt, relations from grammars/relations.tsv) with ONE pause of
250, 350, 450 or 550 ms at a word boundary, spoken by one of three synthesizer
families (espeak-ng, flite, festival). The set is for measuring endpointing: a
recogniser that stops listening at the pause hears only the words before it.

How a clip is made
  * espeak-ng honours SSML breaks (-m), so the whole sentence is synthesised at once
    with a long <break time="1000ms"/> at the pause and the waveform is cut in the
    middle of that break (the words keep one sentence's intonation). flite 2.2 -ssml
    ignores a timed break and festival's SABLE BREAK has no time, so for them the
    words before and after the pause are synthesised separately.
  * flite and festival leave a faint hiss or buzz in their leading and trailing "pau"
    segments, so their pieces are first cut to the synthesizer's own phone labels
    (flite -psdur; festival's Segment relation), keeping the decay frames next to
    the labels that are within TAIL_BELOW_PEAK_DB of the loudest frame.
  * Every piece is then trimmed by energy: speech runs from the first to the last
    5 ms frame within TRIM_BELOW_PEAK_DB (40 dB) of the loudest 5 ms frame of the
    clip's two pieces, with 5 ms fades at the cuts. The pieces are joined with exactly
    pause_ms of quiet, LEAD_IN_S before and TAIL_S after.
  * The speech is scaled to an active-speech RMS of SPEECH_RMS_DBFS (peak capped),
    a third of the clips get white noise at 15 dB or babble at 12 dB SNR (SNR =
    active-speech RMS over noise RMS), and every clip gets a -66 dBFS white noise
    floor over its whole length, so no stretch is digital zero.
  * Checks: the build fails unless the quiet between the pieces of the speech track is
    pause_ms to the sample, and unless every clean clip, read back from its file,
    shows a pause of pause_ms +-10 ms as a frame-energy endpointer sees it (10 ms
    frames, quiet under -56 dBFS = 10 dB over the floor); that figure is the
    manifest's measured_pause_ms. Every text must be a sentence of the grammar by
    this script's own small JSGF expander (not the project's parser, so the set can
    score the parser without sharing its bugs).

Run from the repository root:
    python audio_fixtures/make_paused.py           # rebuild the set
    python audio_fixtures/make_paused.py --check   # check the written set only
Everything random comes from numpy generators with fixed seeds and the synthesizers
are deterministic, so a rebuild gives the same bytes.
"""

from __future__ import annotations

import argparse
import csv
import json
import math
import re
import shutil
import subprocess
import sys
import tempfile
import wave
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from scipy.signal import resample_poly

REPO = Path(__file__).resolve().parent.parent
GRAMMAR = REPO / "grammars" / "kille.jsgf"
OBJECTS = REPO / "grammars" / "objects.txt"
RELATIONS = REPO / "grammars" / "relations.tsv"
OUT_DIR = REPO / "audio_fixtures" / "paused"

RATE = 16000
LEAD_IN_S = 0.4
TAIL_S = 0.6
PAUSES_MS = (250, 350, 450, 550)
FLOOR_DBFS = -66.0
CHECK_FRAME_S = 0.010
CHECK_QUIET_DBFS = FLOOR_DBFS + 10.0
SPEECH_RMS_DBFS = -20.0
PEAK_CAP = 0.89  # about -1 dBFS
TRIM_FRAME_S = 0.005
TRIM_BELOW_PEAK_DB = 40.0
ESPEAK_BREAK_BELOW_PEAK_DB = 50.0
TAIL_BELOW_PEAK_DB = 30.0
FADE_S = 0.005
ESPEAK_MARKER_BREAK_MS = 1000
NOISY = {"white": 15.0, "babble": 12.0}
BASE_SEED = 20261216

# ----------------------------------------------------------------------------
# The sentences. "|" marks the pause; `kind` says why a tutor would hesitate there.
#   before_object   "this is a ... book"
#   after_the       "the ... cup is to the left of the book"
#   relation_halves "the bottle is ... to the left of the book"
#   after_opener    after "forget", "where is", "what is"
#   whole_prefix    the words before the pause are already a sentence of the grammar
#   other           elsewhere (knowledge, bye)
# Each item is spoken by two of the three families (rotating), so 36 items give 72 clips.
# ----------------------------------------------------------------------------
ITEMS: tuple[tuple[str, str], ...] = (
    ("this is a | book", "before_object"),
    ("this is an | apple", "before_object"),
    ("here is a | cup", "before_object"),
    ("call this a | bottle", "before_object"),
    ("that is called a | paint can", "before_object"),
    ("i said a | shoebox", "before_object"),
    ("when i said a cap i meant a | cup", "before_object"),
    ("rename the box to a | car", "before_object"),
    ("the | cup is to the left of the book", "after_the"),
    ("the | shoe is behind the car", "after_the"),
    ("is the | book near the cup", "after_the"),
    ("the | apple is in front of the bear", "after_the"),
    ("call the | car a box", "after_the"),
    ("the bottle is | to the left of the book", "relation_halves"),
    ("the gnome is | near the banana", "relation_halves"),
    ("the cap is | close to the cup", "relation_halves"),
    ("the paint can is | in front of the shoebox", "relation_halves"),
    ("is the book | to the right of the cup", "relation_halves"),
    ("forget | the book", "after_opener"),
    ("forget | everything about the gnome", "after_opener"),
    ("where is | the bottle", "after_opener"),
    ("where is | banana", "after_opener"),
    ("what is | this", "after_opener"),
    ("yes | it is", "whole_prefix"),
    ("yes it is | correct", "whole_prefix"),
    ("yes | that is right", "whole_prefix"),
    ("no | it is not", "whole_prefix"),
    ("no | that is not what i said", "whole_prefix"),
    ("no | i said a box", "whole_prefix"),
    ("help | me", "whole_prefix"),
    ("where are these | things", "whole_prefix"),
    ("the left one | is called a cup", "whole_prefix"),
    ("the one on the right | is a shoe", "whole_prefix"),
    ("what do you | know", "other"),
    ("what have you | learned", "other"),
    ("thank you | goodbye", "other"),
)

FAMILIES = ("espeak-ng", "flite", "festival")
# Which two families speak item k: rotating pairs give each family 24 of the 72 clips.
FAMILY_PAIRS = (("espeak-ng", "flite"), ("flite", "festival"), ("festival", "espeak-ng"))

# (voice as shown in the manifest, how to call it). flite's awb_time is left out:
# it is a limited-domain voice that can only say clock times.
VOICES = {
    "espeak-ng": ("en-us", "en-gb", "en-gb-scotland", "en-us+f3", "en-gb-x-rp", "en-029"),
    "flite": ("slt", "awb", "rms", "kal16", "kal"),
    "festival": ("kal_diphone", "cmu_us_slt_arctic_hts", "ked_diphone"),
}
ESPEAK_WPM = (135, 150, 165, 180)
STRETCHES = (0.9, 1.0, 1.1, 1.2)  # duration_stretch for flite and festival

# Sentences with no grammar words, reversed in time, make the babble.
BABBLE_TEXTS = (
    "the weather has been rather cold this week and everyone stayed inside",
    "she told me that the train would leave at seven from the other platform",
    "we should paint the kitchen before the guests arrive on saturday morning",
    "my neighbour grows tomatoes and gives them away every summer",
    "after the meeting they walked down to the river and talked for hours",
    "please remember to send the letter before the post office closes",
)
BABBLE_VOICES = (
    ("espeak-ng", "en-us"), ("flite", "slt"), ("espeak-ng", "en-gb"),
    ("flite", "rms"), ("espeak-ng", "en-us+f3"), ("flite", "awb"),
)


# ----------------------------------------------------------------------------
# Grammar: a small JSGF expander of our own.
# ----------------------------------------------------------------------------
_TOKEN = re.compile(r"<[^>]+>|\{[^}]*\}|[()\[\]|]|[^\s()\[\]|<>{};]+")


def _strip_comments(text: str) -> str:
    text = re.sub(r"/\*.*?\*/", " ", text, flags=re.S)
    return re.sub(r"//[^\n]*", " ", text)


def read_rules(path: Path) -> dict[str, list[str]]:
    """Rule name -> its body as tokens (the header and `grammar` line dropped)."""
    text = _strip_comments(path.read_text(encoding="utf-8"))
    rules: dict[str, list[str]] = {}
    for statement in text.split(";"):
        statement = statement.strip()
        match = re.match(r"(?:public\s+)?<([^>]+)>\s*=(.*)", statement, flags=re.S)
        if match:
            rules[match.group(1)] = _TOKEN.findall(match.group(2))
    return rules


def read_objects(path: Path) -> list[str]:
    names = []
    for line in path.read_text(encoding="utf-8").splitlines():
        line = line.strip()
        if line and not line.startswith("#"):
            names.append(line)
    return names


def read_relations(path: Path) -> list[str]:
    with path.open(encoding="utf-8", newline="") as handle:
        rows = list(csv.reader(handle, delimiter="\t"))
    return [row[0].strip() for row in rows[1:] if row and row[0].strip()]


class Expander:
    """Every word sequence a rule can produce (tags ignored)."""

    def __init__(self, rules: dict[str, list[str]], filled: dict[str, list[str]]):
        self.rules = rules
        self.filled = {name: {tuple(v.split()) for v in values} for name, values in filled.items()}
        self.cache: dict[str, set[tuple[str, ...]]] = {}

    def rule(self, name: str) -> set[tuple[str, ...]]:
        if name in self.filled:
            return self.filled[name]
        if name not in self.cache:
            tokens = self.rules[name]
            result, end = self._alternatives(tokens, 0)
            if end != len(tokens):
                raise ValueError(f"rule <{name}> has an unbalanced bracket near token {end}")
            self.cache[name] = result
        return self.cache[name]

    def _alternatives(self, tokens, pos):
        result: set[tuple[str, ...]] = set()
        while True:
            seq, pos = self._sequence(tokens, pos)
            result |= seq
            if pos < len(tokens) and tokens[pos] == "|":
                pos += 1
                continue
            return result, pos

    def _sequence(self, tokens, pos):
        seqs: set[tuple[str, ...]] = {()}
        while pos < len(tokens) and tokens[pos] not in ("|", ")", "]"):
            token = tokens[pos]
            if token.startswith("{"):
                pos += 1
                continue
            if token in ("(", "["):
                inner, pos = self._alternatives(tokens, pos + 1)
                closer = ")" if token == "(" else "]"
                if pos >= len(tokens) or tokens[pos] != closer:
                    raise ValueError(f"expected {closer!r} at token {pos}")
                pos += 1
                if token == "[":
                    inner = inner | {()}
            elif token.startswith("<"):
                inner = self.rule(token[1:-1])
                pos += 1
            else:
                inner = {(token,)}
                pos += 1
            seqs = {a + b for a in seqs for b in inner}
        return seqs, pos


def grammar_sentences() -> dict[str, str]:
    """Every sentence of the grammar -> its intent (from the tags of <command>)."""
    rules = read_rules(GRAMMAR)
    expander = Expander(rules, {"object": read_objects(OBJECTS), "relation": read_relations(RELATIONS)})
    tokens = rules["command"]
    sentences: dict[str, str] = {}
    alternative: list[str] = []
    for token in tokens + ["|"]:
        if token != "|":
            alternative.append(token)
            continue
        refs = [t for t in alternative if t.startswith("<")]
        intents = [t[len("{intent="):-1] for t in alternative if t.startswith("{intent=")]
        if len(refs) != 1 or len(intents) != 1:
            raise ValueError(f"<command> alternative {' '.join(alternative)!r} is not '<rule> {{intent=...}}'")
        for words in expander.rule(refs[0][1:-1]):
            sentences.setdefault(" ".join(words), intents[0])
        alternative = []
    return sentences


# ----------------------------------------------------------------------------
# Audio helpers
# ----------------------------------------------------------------------------
def read_wav(path: Path) -> tuple[np.ndarray, int]:
    with wave.open(str(path), "rb") as handle:
        if handle.getsampwidth() != 2:
            raise ValueError(f"{path} is not 16-bit")
        rate = handle.getframerate()
        channels = handle.getnchannels()
        data = np.frombuffer(handle.readframes(handle.getnframes()), dtype="<i2").astype(np.float64)
    if channels > 1:
        data = data.reshape(-1, channels).mean(axis=1)
    return data / 32768.0, rate


def to_16k(samples: np.ndarray, rate: int) -> np.ndarray:
    if rate == RATE:
        return samples
    g = math.gcd(RATE, rate)
    return resample_poly(samples, RATE // g, rate // g)


def frame_rms_db(samples: np.ndarray, frame: int) -> np.ndarray:
    count = len(samples) // frame
    if count == 0:
        return np.full(1, -200.0)
    frames = samples[: count * frame].reshape(count, frame)
    return 10 * np.log10(np.mean(frames**2, axis=1) + 1e-20)


def trim_silence(samples: np.ndarray, reference_db: float) -> np.ndarray:
    """Cut leading and trailing quiet by energy, then fade the edges.

    Speech runs from the first to the last 5 ms frame whose RMS is within
    TRIM_BELOW_PEAK_DB of reference_db, the loudest 5 ms frame of the clip's two pieces
    (one reference for both, so a quiet "the" is cut at the level a loud "book" is).
    """
    frame = int(TRIM_FRAME_S * RATE)
    db = frame_rms_db(samples, frame)
    active = np.flatnonzero(db > reference_db - TRIM_BELOW_PEAK_DB)
    if len(active) == 0:
        raise ValueError("a synthesised piece is silent")
    return fade_edges(samples[active[0] * frame : (active[-1] + 1) * frame])


def peak_frame_db(*pieces: np.ndarray) -> float:
    frame = int(TRIM_FRAME_S * RATE)
    return max(float(frame_rms_db(piece, frame).max()) for piece in pieces)


def trim_to_phones(samples: np.ndarray, speech_start_s: float, speech_end_s: float) -> np.ndarray:
    """Cut a flite / festival piece to its own phone labels, keeping the decay tail.

    These synthesizers leave a low hiss or buzz (30-60 dB under the peak) in their
    leading and trailing "pau" segments, so an energy threshold cannot find where the
    words stop. The cut is at the end of the leading pau and the start of the trailing
    pau, widened by the 5 ms frames next to it that are still within
    TAIL_BELOW_PEAK_DB of the piece's loudest frame (a vowel's decay runs past its label).
    """
    frame = int(TRIM_FRAME_S * RATE)
    db = frame_rms_db(samples, frame)
    loud = db > db.max() - TAIL_BELOW_PEAK_DB
    first = min(int(speech_start_s * RATE) // frame, len(db) - 1)
    last = min(int(math.ceil(speech_end_s * RATE / frame)) - 1, len(db) - 1)
    if last < first:
        raise ValueError("a synthesised piece has no phones")
    while first > 0 and loud[first - 1]:
        first -= 1
    while last + 1 < len(db) and loud[last + 1]:
        last += 1
    return samples[first * frame : (last + 1) * frame]


def fade_edges(samples: np.ndarray) -> np.ndarray:
    """5 ms half-cosine fade in and out, so a cut never clicks."""
    # Exact zeros at the edges would count as pause, not as speech.
    nonzero = np.flatnonzero(samples != 0)
    samples = samples[nonzero[0] : nonzero[-1] + 1]
    n = min(int(FADE_S * RATE), len(samples) // 2)
    # The ramp leaves out its end points, so the first and last samples stay non-zero.
    ramp = 0.5 - 0.5 * np.cos(np.linspace(0.0, np.pi, n + 2)[1:-1])
    out = samples.copy()
    out[:n] *= ramp
    out[len(out) - n :] *= ramp[::-1]
    return out


def run(cmd: list[str]) -> str:
    done = subprocess.run(cmd, capture_output=True, text=True)
    if done.returncode != 0:
        raise RuntimeError(f"{' '.join(cmd[:3])} failed: {done.stderr.strip()[:300]}")
    return done.stdout


def synth_espeak(text: str, voice: str, wpm: int, tmp: Path) -> np.ndarray:
    out = tmp / "espeak.wav"
    run(["espeak-ng", "-m", "-v", voice, "-s", str(wpm), "-w", str(out), text])
    samples, rate = read_wav(out)
    return to_16k(samples, rate)


def speech_span(segments: list[tuple[str, float]]) -> tuple[float, float]:
    """(end of the leading pause, end of the last phone) from (phone, end time) pairs."""
    phones = [(i, name) for i, (name, _) in enumerate(segments) if name not in ("pau", "h#", "sil")]
    if not phones:
        raise ValueError("the synthesizer produced no phones")
    first, last = phones[0][0], phones[-1][0]
    start = segments[first - 1][1] if first > 0 else 0.0
    return start, segments[last][1]


def _samples_and_span(wav: Path, printed: str) -> tuple[np.ndarray, float, float]:
    """The synthesised WAV at 16 kHz and the span of its phones, from printed
    "phone:end" pairs (flite -psdur, or the festival script's Segment list)."""
    segments = []
    for pair in printed.split():
        name, _, end = pair.rpartition(":")
        segments.append((name, float(end)))
    samples, rate = read_wav(wav)
    return (to_16k(samples, rate), *speech_span(segments))


def synth_flite(text: str, voice: str, stretch: float, tmp: Path) -> tuple[np.ndarray, float, float]:
    """16 kHz samples and the span of the phones, from flite -psdur ("phone:end" pairs)."""
    out = tmp / "flite.wav"
    printed = run(["flite", "-voice", voice, "--setf", f"duration_stretch={stretch}", "-psdur",
                   "-t", text, "-o", str(out)])
    return _samples_and_span(out, printed)


def synth_festival(text: str, voice: str, stretch: float, tmp: Path) -> tuple[np.ndarray, float, float]:
    """16 kHz samples and the span of the phones, from festival's Segment relation.

    festival -b runs the same utt.synth that text2wave runs, and can also print the
    segment end times.
    """
    out = tmp / "festival.wav"
    if voice.endswith("_hts"):
        # HTS voices ignore Duration_Stretch; hts_engine's -r is a speed (1/stretch),
        # and the Segment times follow it.
        speed = f'(set! hts_engine_params (append hts_engine_params (list (list "-r" {1.0 / stretch:.4f}))))'
    else:
        speed = f"(Parameter.set 'Duration_Stretch {stretch})"
    script = tmp / "festival.scm"
    script.write_text("\n".join([
        f"(voice_{voice})",
        speed,
        f'(set! paused_utt (utt.synth (Utterance Text "{text}")))',
        f'(utt.save.wave paused_utt "{out}" \'riff)',
        "(mapcar (lambda (s) (format t \"%s:%f\\n\" (item.name s) (item.feat s \"end\"))) "
        "(utt.relation.items paused_utt 'Segment))",
    ]) + "\n", encoding="utf-8")
    printed = run(["festival", "-b", str(script)])
    return _samples_and_span(out, printed)


def split_espeak_at_break(samples: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Cut espeak's output in the middle of the longest interior silence (the marker break)."""
    frame = int(0.01 * RATE)
    db = frame_rms_db(samples, frame)
    quiet = db < db.max() - ESPEAK_BREAK_BELOW_PEAK_DB
    loud = np.flatnonzero(~quiet)
    best_len, best_mid = 0, None
    start = None
    for i in range(loud[0], loud[-1] + 1):
        if quiet[i] and start is None:
            start = i
        elif not quiet[i] and start is not None:
            if i - start > best_len:
                best_len, best_mid = i - start, (start + i) // 2
            start = None
    if best_mid is None or best_len * 10 < ESPEAK_MARKER_BREAK_MS * 0.8:
        raise RuntimeError("espeak-ng output has no break where one was asked for")
    cut = best_mid * frame
    return samples[:cut], samples[cut:]


_BABBLE_CACHE: dict[str, np.ndarray] = {}


def babble_bed(tmp: Path) -> np.ndarray:
    """Six time-reversed talkers summed: speech-shaped, speech-modulated, no words."""
    if "bed" in _BABBLE_CACHE:
        return _BABBLE_CACHE["bed"]
    rng = np.random.default_rng(BASE_SEED + 1)
    talkers = []
    for (family, voice), text in zip(BABBLE_VOICES, BABBLE_TEXTS):
        if family == "espeak-ng":
            samples = synth_espeak(text, voice, 160, tmp)
        else:
            samples = trim_to_phones(*synth_flite(text, voice, 1.0, tmp))
        samples = trim_silence(samples, peak_frame_db(samples))
        samples = np.tile(samples[::-1], 4)
        samples = np.roll(samples, int(rng.integers(0, len(samples) // 4)))
        talkers.append(samples / (np.sqrt(np.mean(samples**2)) + 1e-12))
    length = min(len(t) for t in talkers)
    bed = np.sum([t[:length] for t in talkers], axis=0)
    _BABBLE_CACHE["bed"] = bed / np.sqrt(np.mean(bed**2))
    return _BABBLE_CACHE["bed"]


def active_rms(speech: np.ndarray) -> float:
    """RMS over the 10 ms frames within 40 dB of the loudest one (the speech, not the quiet)."""
    frame = int(0.01 * RATE)
    count = len(speech) // frame
    frames = speech[: count * frame].reshape(count, frame)
    energy = np.mean(frames**2, axis=1)
    active = energy[10 * np.log10(energy + 1e-20) > 10 * np.log10(energy.max()) - 40]
    return float(np.sqrt(np.mean(active)))


def measure_pause_ms(speech: np.ndarray) -> float:
    """The longest run of exact zeros inside the speech track (between first and last word), ms.

    The speech track is the clip before any noise, so this re-measures the quiet that
    was put between the two trimmed pieces.
    """
    nonzero = np.flatnonzero(speech != 0)
    inner = speech[nonzero[0] : nonzero[-1] + 1]
    return _longest_zero_run(inner) * 1000.0 / RATE


def longest_interior_quiet_ms(samples: np.ndarray, frame_s: float, below_dbfs: float) -> float:
    """Longest run of frames with energy under below_dbfs between the first and last louder one, ms.

    This is the check on a written clip: it sees the clip as a frame-energy endpointer would.
    """
    frame = int(round(frame_s * RATE))
    quiet = frame_rms_db(samples, frame) < below_dbfs
    loud = np.flatnonzero(~quiet)
    longest = current = 0
    for i in range(loud[0], loud[-1] + 1):
        current = current + 1 if quiet[i] else 0
        longest = max(longest, current)
    return longest * frame_s * 1000.0


def read_pcm(path: Path) -> bytes:
    with wave.open(str(path), "rb") as handle:
        return handle.readframes(handle.getnframes())


def write_wav(path: Path, samples: np.ndarray) -> None:
    pcm = np.clip(np.round(samples * 32768.0), -32768, 32767).astype("<i2")
    with wave.open(str(path), "wb") as handle:
        handle.setnchannels(1)
        handle.setsampwidth(2)
        handle.setframerate(RATE)
        handle.writeframes(pcm.tobytes())


# ----------------------------------------------------------------------------
# The plan
# ----------------------------------------------------------------------------
@dataclass
class Clip:
    index: int
    family: str
    voice: str
    before: str
    after: str
    kind: str
    pause_ms: int
    noise: str
    wpm: int | None
    stretch: float | None

    @property
    def text(self) -> str:
        return f"{self.before} {self.after}"

    @property
    def file(self) -> str:
        slug = re.sub(r"[^a-z0-9]+", "_", self.text)[:32].strip("_")
        voice = self.voice.replace("+", "-")
        return f"{self.index:03d}-{self.family}-{voice}-{self.noise}-p{self.pause_ms}-{slug}.wav"


def plan() -> list[Clip]:
    clips: list[Clip] = []
    seen = {family: 0 for family in FAMILIES}
    for k, (marked, kind) in enumerate(ITEMS):
        before, after = (part.strip() for part in marked.split("|"))
        for family in FAMILY_PAIRS[k % len(FAMILY_PAIRS)]:
            j = seen[family]
            seen[family] += 1
            voices = VOICES[family]
            # Pause cycles with period 4 and noise with period 3 inside each family, so
            # every family has 6 clips of each pause and the noisy clips cover every pause.
            pause = PAUSES_MS[j % 4]
            # Of the 8 noisy clips of a family (j = 2, 5, ..., 23) these four are white and
            # the other four babble, so each noise kind meets every pause once and is spread
            # over the sentence list instead of taking its first or second half.
            if j % 3 == 2:
                noise = "white" if j // 3 in (0, 2, 5, 7) else "babble"
            else:
                noise = "none"
            # The //6 shift keeps each voice from lining up with one pause or noise.
            voice = voices[(j + j // 6) % len(voices)]
            clips.append(Clip(
                index=len(clips), family=family, voice=voice, before=before, after=after,
                kind=kind, pause_ms=pause, noise=noise,
                wpm=ESPEAK_WPM[(j // 2) % 4] if family == "espeak-ng" else None,
                stretch=None if family == "espeak-ng" else STRETCHES[(j // 2) % 4],
            ))
    return clips


def speak(clip: Clip, tmp: Path) -> tuple[np.ndarray, np.ndarray]:
    """The two trimmed pieces, words before and after the pause, at 16 kHz."""
    if clip.family == "espeak-ng":
        ssml = f'<speak>{clip.before} <break time="{ESPEAK_MARKER_BREAK_MS}ms"/> {clip.after}</speak>'
        first, second = split_espeak_at_break(synth_espeak(ssml, clip.voice, clip.wpm, tmp))
    else:
        synth = synth_flite if clip.family == "flite" else synth_festival
        first = trim_to_phones(*synth(clip.before, clip.voice, clip.stretch, tmp))
        second = trim_to_phones(*synth(clip.after, clip.voice, clip.stretch, tmp))
    reference = peak_frame_db(first, second)
    return trim_silence(first, reference), trim_silence(second, reference)


def render(clip: Clip, tmp: Path) -> tuple[np.ndarray, np.ndarray]:
    """(the clip as written, its speech track without noise)."""
    first, second = speak(clip, tmp)
    # Both pieces at the same scale: each synthesizer's own level is kept between them.
    gap = np.zeros(int(round(clip.pause_ms * RATE / 1000)))
    speech = np.concatenate([np.zeros(int(LEAD_IN_S * RATE)), first, gap, second, np.zeros(int(TAIL_S * RATE))])
    speech *= 10 ** (SPEECH_RMS_DBFS / 20) / active_rms(speech)
    if np.abs(speech).max() > PEAK_CAP:
        speech *= PEAK_CAP / np.abs(speech).max()
    rng = np.random.default_rng(BASE_SEED + 100 + clip.index)
    mix = speech.copy()
    if clip.noise != "none":
        if clip.noise == "white":
            noise = rng.standard_normal(len(speech))
        else:
            bed = babble_bed(tmp)
            start = int(rng.integers(0, len(bed) - len(speech)))
            noise = bed[start : start + len(speech)].copy()
        noise *= active_rms(speech) / 10 ** (NOISY[clip.noise] / 20) / np.sqrt(np.mean(noise**2))
        mix = speech + noise
        if np.abs(mix).max() > PEAK_CAP:
            scale = PEAK_CAP / np.abs(mix).max()
            mix *= scale
            speech = speech * scale
    mix = mix + rng.standard_normal(len(mix)) * 10 ** (FLOOR_DBFS / 20)
    return mix, speech


def check_texts(clips: list[Clip], sentences: dict[str, str]) -> None:
    bad = [c.text for c in clips if c.text not in sentences]
    if bad:
        raise SystemExit(f"not sentences of the grammar: {sorted(set(bad))}")


def check_files(rows: list[dict], folder: Path = OUT_DIR) -> None:
    for row in rows:
        path = folder / row["file"]
        if not path.is_file():
            raise SystemExit(f"{path} is missing")
        with wave.open(str(path), "rb") as handle:
            fmt = (handle.getframerate(), handle.getsampwidth() * 8, handle.getnchannels())
            frames = handle.readframes(handle.getnframes())
            duration = handle.getnframes() / handle.getframerate()
        if fmt != (row["rate"], row["bits"], row["channels"]):
            raise SystemExit(f"{path} is {fmt}, the manifest says {(row['rate'], row['bits'], row['channels'])}")
        if abs(duration - row["duration_s"]) > 0.001:
            raise SystemExit(f"{path} lasts {duration:.3f} s, the manifest says {row['duration_s']}")
        pcm = np.frombuffer(frames, dtype="<i2")
        if _longest_zero_run(pcm) > RATE // 100:
            raise SystemExit(f"{path} has more than 10 ms of digital zero")
        if row["noise"] == "none":
            heard = file_pause_ms(pcm)
            if abs(heard - row["pause_ms"]) > CHECK_FRAME_S * 1000 + 0.5 or heard != row["measured_pause_ms"]:
                raise SystemExit(f"{path}: the pause measures {heard:.0f} ms in 10 ms frames, "
                                 f"the manifest says {row['pause_ms']} (measured {row['measured_pause_ms']})")


def file_pause_ms(pcm: np.ndarray) -> float:
    """The pause of a written clean clip as a frame-energy endpointer sees it.

    10 ms frames laid from the file's first sample; quiet = frame RMS under
    CHECK_QUIET_DBFS (10 dB over the noise floor). Rounded to whole frames.
    """
    samples = pcm.astype(np.float64) / 32768.0
    return round(longest_interior_quiet_ms(samples, CHECK_FRAME_S, CHECK_QUIET_DBFS))


def _longest_zero_run(pcm: np.ndarray) -> int:
    """Length in samples of the longest run of exact zeros."""
    edges = np.diff(np.r_[0, (pcm == 0).astype(np.int8), 0])
    starts, ends = np.flatnonzero(edges == 1), np.flatnonzero(edges == -1)
    return int((ends - starts).max()) if len(starts) else 0


COLUMNS = ("file", "family", "voice", "text", "intent", "pause_ms", "pause_after", "pause_kind",
           "prefix_is_sentence", "method", "wpm", "duration_stretch", "noise", "snr_db",
           "format", "rate", "bits", "channels", "duration_s", "measured_pause_ms")


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--check", action="store_true",
                        help="only check the texts against the grammar and the written files against the manifest")
    args = parser.parse_args(argv)

    sentences = grammar_sentences()
    clips = plan()
    check_texts(clips, sentences)
    if args.check:
        manifest = OUT_DIR / "manifest.json"
        if not manifest.is_file():
            raise SystemExit(f"{manifest} does not exist; build the set first (without --check)")
        rows = json.loads(manifest.read_text(encoding="utf-8"))
        for row in rows:
            if row["text"] not in sentences:
                raise SystemExit(f"{row['file']}: {row['text']!r} is not a sentence of the grammar")
            if row["intent"] != sentences[row["text"]]:
                raise SystemExit(f"{row['file']}: intent {row['intent']!r}, the grammar says {sentences[row['text']]!r}")
            if not row["text"].startswith(row["pause_after"] + " "):
                raise SystemExit(f"{row['file']}: pause_after {row['pause_after']!r} does not start the text")
            if row["prefix_is_sentence"] != (row["pause_after"] in sentences):
                raise SystemExit(f"{row['file']}: prefix_is_sentence is wrong")
        check_files(rows)
        print(f"{len(rows)} clips: texts are sentences of the grammar, files match the manifest")
        return 0

    for tool in ("espeak-ng", "flite", "festival"):
        if shutil.which(tool) is None:
            raise SystemExit(f"{tool} is not installed; the set needs espeak-ng, flite and festival")

    staging = OUT_DIR.with_name("paused.building")
    if staging.exists():
        shutil.rmtree(staging)
    staging.mkdir()
    try:
        rows = build(clips, sentences, staging)
    except BaseException:
        # A failed build leaves the committed set as it was and no half-built folder.
        shutil.rmtree(staging, ignore_errors=True)
        raise
    readme = OUT_DIR / "README.md"
    if readme.exists():
        shutil.copy(readme, staging / "README.md")
    if OUT_DIR.exists():
        shutil.rmtree(OUT_DIR)
    staging.rename(OUT_DIR)
    print(f"{len(rows)} clips written to {OUT_DIR}")
    return 0


def build(clips: list[Clip], sentences: dict[str, str], staging: Path) -> list[dict]:
    """Render every clip into staging with both manifests; check them there."""
    rows = []
    with tempfile.TemporaryDirectory() as tmp_name:
        tmp = Path(tmp_name)
        for clip in clips:
            mix, speech = render(clip, tmp)
            measured = measure_pause_ms(speech)
            if abs(measured - clip.pause_ms) > 1000.0 / RATE:
                raise SystemExit(f"{clip.file}: pause measures {measured} ms, planned {clip.pause_ms} ms")
            write_wav(staging / clip.file, mix)
            rows.append({
                "file": clip.file,
                "family": clip.family,
                "voice": clip.voice,
                "text": clip.text,
                "intent": sentences[clip.text],
                "pause_ms": clip.pause_ms,
                "pause_after": clip.before,
                "pause_kind": clip.kind,
                "prefix_is_sentence": clip.before in sentences,
                "method": "ssml_break_cut" if clip.family == "espeak-ng" else "split_synthesis",
                "wpm": clip.wpm,
                "duration_stretch": clip.stretch,
                "noise": clip.noise,
                "snr_db": NOISY.get(clip.noise),
                "format": "16k_mono_s16",
                "rate": RATE,
                "bits": 16,
                "channels": 1,
                "duration_s": round(len(mix) / RATE, 3),
                "measured_pause_ms": None,
            })
            if clip.noise == "none":
                rows[-1]["measured_pause_ms"] = file_pause_ms(
                    np.frombuffer(read_pcm(staging / clip.file), dtype="<i2"))
            print(f"{clip.file}  pause {clip.pause_ms} ms, measured {measured:.0f} ms", flush=True)
    (staging / "manifest.json").write_text(json.dumps(rows, indent=1) + "\n", encoding="utf-8")
    with (staging / "manifest.tsv").open("w", encoding="utf-8", newline="") as handle:
        writer = csv.writer(handle, delimiter="\t", lineterminator="\n")
        writer.writerow(COLUMNS)
        for row in rows:
            writer.writerow(["" if row[c] is None else row[c] for c in COLUMNS])
    check_files(rows, staging)
    return rows


if __name__ == "__main__":
    sys.exit(main())
