"""Render speech from several synthesizer families (espeak-ng, flite, festival) for issues 12/13.

Rerun with ``python audio_fixtures/make_voice_families.py`` (from the checkout); it rewrites
audio_fixtures/voices/ (WAVs, manifest.json, manifest.tsv) deterministically. With ``--check``
it renders a sample of the files again into a temporary folder and compares them byte for
byte with the ones in the tree (exit status 1 on a difference). ``--human`` copies the human
recordings of Debian's pocketsphinx-testdata into audio_fixtures/human/ with their grammars.

Why these families. The project's own fixtures (make_fixtures.py) are espeak-ng only, and
the recogniser's gate was tuned on them; issue 13 asks for calibration on some voice
families and scoring on held-out ones, issue 12 for new names spoken by at least two
families other than espeak-ng. Debian (bookworm, main) carries these English synthesizers:

- ``flite``: voices kal16 (diphone), awb, rms, slt (clustergen, CMU ARCTIC speakers);
- ``festival`` with ``festvox-kallpc16k`` (kal_diphone), ``festvox-kdlpc16k`` (ked_diphone)
  and ``festvox-us-slt-hts`` (cmu_us_slt_arctic_hts, an HMM voice at 32 kHz);
- ``espeak-ng`` (formant synthesis), here only with voices and rates make_fixtures.py does
  not use.

Tried and dropped: mbrola (espeak-ng's mb-us1..3 voices) and SVOX pico (libttspico-utils)
are not in Debian main, so apt has no candidate; freetts's kevin16 is the same diphone
inventory as kal16 again. Two speakers are shared across families (kal: flite kal16 and
festival kal_diphone; slt: flite slt and festival's HTS slt): the ``speaker`` field says so,
so a held-out split can leave out a speaker as well as a family.

Every clip is 16 kHz mono 16-bit except the few in known_44k1_stereo/ (``format``
"44k1_stereo_s16"). Noise is added with a generator seeded from the file's name
(crc32), so any single file can be rendered again on its own (``--check``). Expected intent
and slots come from ``Grammar.match`` on the expected text, with the new name added to the
vocabulary for the new-name clips: the manifest cannot drift from the grammar.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import re
import shutil
import subprocess
import sys
import tempfile
import zlib
from functools import lru_cache
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent))

from kille_voice.audio.wavio import read_wav_native, resample, write_wav  # noqa: E402

VOICES_DIR = HERE / "voices"
HUMAN_DIR = HERE / "human"
RATE = 16000
PAD_S = 0.2                      # quiet lead-in and tail, as from a microphone
FLOOR_DB = -70.0                 # a faint floor even on clean takes: no digital zeros
PEAK = 0.7

# family -> voices as (voice, speaker, duration stretches to rotate). Voice names are the
# synthesizer's own. espeak-ng's voices and rates are ones make_fixtures.py does not use
# (it uses en-us, en, en+f3, en+m3, en-us+f2, en-gb-scotland at 150/175/200 wpm).
FAMILIES: dict[str, tuple[tuple[str, str, tuple], ...]] = {
    "espeak": (("en-gb-x-rp", "espeak-rp", (130, 160, 185)),
               ("en-us+f4", "espeak-f4", (160, 185, 130)),
               ("en-029+m2", "espeak-029", (185, 130, 160)),
               ("en-gb-x-gbclan+klatt", "espeak-klatt", (160, 130, 185))),
    "flite": (("kal16", "kal", (1.0, 0.9, 1.15)),
              ("awb", "awb", (1.0, 1.15, 0.9)),
              ("rms", "rms", (0.9, 1.0, 1.15)),
              ("slt", "slt", (1.15, 1.0, 0.9))),
    "festival": (("kal_diphone", "kal", (1.0, 0.9, 1.15)),
                 ("ked_diphone", "ked", (1.15, 1.0, 0.9)),
                 # The HTS voice ignores Duration_Stretch: one rate.
                 ("cmu_us_slt_arctic_hts", "slt", (None,))),
}
PROGRAMS = {"espeak": "espeak-ng", "flite": "flite", "festival": "festival"}
DEBIAN_PACKAGES = ("espeak-ng", "flite", "festival", "festvox-kallpc16k", "festvox-kdlpc16k",
                   "festvox-us-slt-hts")

# Noise conditions: (noise label, SNR dB); "none" is clean.
CLEAN = ("none", None)
WHITE = ("white", 15.0)
BABBLE = ("babble", 12.0)
PINK = ("pink", 10.0)

# --- what is said -------------------------------------------------------------------------

# Names that are not in grammars/objects.txt; near_known: the known name it sounds close to.
NEW_NAMES: tuple[tuple[str, str | None], ...] = (
    ("kettle", None), ("stapler", None), ("teddy bear", "bear"), ("lamp", None),
    ("spoon", None), ("pencil", None), ("remote control", None), ("wallet", None),
    ("toaster", None), ("candle", None), ("hammer", None), ("coffee mug", None),
    ("tennis ball", None), ("umbrella", None), ("headphones", None), ("screwdriver", None),
    ("rubber duck", None), ("laptop", None), ("orange", None), ("boss", "box"),
    ("cab", "cap"), ("cop", "cup"), ("jar", "car"), ("pear", "bear"), ("cub", "cup"),
    ("paint brush", "paint can"),
)
LEARN_FRAMES = ("this is {a} {n}", "here is {a} {n}", "that is {a} {n}", "this is called {a} {n}",
                "it is {a} {n}", "this one is {a} {n}")
# Other frames with a new name: relabel and forget (the brief), where and relation (issue 12's
# list of command frames).
NEW_NAME_OTHER = (
    ("i said a kettle", "kettle"), ("no i meant a stapler", "stapler"),
    ("i said the lamp", "lamp"), ("i meant an umbrella", "umbrella"),
    ("forget the kettle", "kettle"), ("forget about the stapler", "stapler"),
    ("forget everything about the teddy bear", "teddy bear"),
    ("where is the wallet", "wallet"), ("where is the coffee mug", "coffee mug"),
    ("the kettle is to the left of the book", "kettle"),
)
# Sentences with known names, by intent. Sampled once (2026-12-16) from the sentences of
# grammars/kille.jsgf, a few per intent with a fixed seed, leaving out make_fixtures.py's
# sentences and the ones a speaker would hardly say ("this is a apple", "forget all cap",
# "where is apple"). Kept as a literal list rather than sampled on each run: the grammar
# grows (issue 12 adds sentences), and a resample would rename every file.
KNOWN = (
    "call it an apple", "call this the cup", "that is a shoebox", "that is called a book",
    "this one is called the box",
    "do you know what it is", "what is it", "what is that",
    "it is correct", "yes that is correct", "yes that is right",
    "it is not correct", "it is not right",
    "no that is not what i said",
    "i meant a box", "i meant a cap", "i meant bear", "no i meant the apple",
    "forget about book", "forget everything about bear", "forget everything about the banana",
    "forget gnome",
    "when i said a car i meant a banana", "when i said bear i meant a shoe",
    "when i said paint can i meant a gnome",
    "call the banana a gnome", "call the book a shoebox", "rename the shoebox to bottle",
    "the banana is to the right of the box", "the cap is behind the apple",
    "the car is behind the shoebox", "the paint can is to the right of the bottle",
    "the shoebox is behind the banana",
    "where are the objects", "where are these things",
    "where is the banana", "where is the box", "where is the cap",
    "what objects do you know",
    "good bye", "thank you goodbye",
)
OFF_GRAMMAR = (
    "switch off the radio", "i like pizza", "this soup is too hot",
    "the bus was late again this morning", "could you water the plants",
    "my phone battery is almost empty", "we are out of milk", "is it going to rain later",
    "the meeting starts at nine", "turn the music up a bit", "i cannot find my glasses",
    "what a lovely garden",
)
# Other talkers for the babble noise: espeak-ng voices reading sentences nobody is tested on.
BABBLE_TALKERS = (("en-us+m7", 170), ("en+f5", 160), ("en-gb-x-gbcwmd", 180),
                  ("en-us+m4", 150), ("en+f1", 175), ("en-gb-x-rp+m6", 165))
BABBLE_TEXT = ("the committee will publish its findings in the spring after a long review "
               "and several meetings with residents who live near the old railway station")
FORMAT_16K = "16k_mono_s16"
FORMAT_44K = "44k1_stereo_s16"
K44_PER_FAMILY = 2


@dataclasses.dataclass(frozen=True)
class Clip:
    file: str                 # relative to voices/
    set: str
    family: str | None
    voice: str | None
    speaker: str | None
    stretch: float | int | None   # wpm for espeak, duration stretch for flite/festival
    text: str
    noise: str
    snr_db: float | None
    format: str = FORMAT_16K
    new_name: str | None = None
    near_known: str | None = None


def article(name: str) -> str:
    return "an" if name[0] in "aeiou" else "a"


def slug(text: str) -> str:
    return re.sub(r"[^a-z0-9]+", "_", text.lower()).strip("_")[:36]


def _voice_cycle(family: str, k: int) -> tuple[str, str, float | int | None]:
    voices = FAMILIES[family]
    voice, speaker, stretches = voices[k % len(voices)]
    return voice, speaker, stretches[(k // len(voices)) % len(stretches)]


def plan() -> list[Clip]:
    """Every clip, in order; building it synthesizes nothing."""
    clips: list[Clip] = []
    counters = {f: 0 for f in FAMILIES}

    def add(set_name: str, family: str, text: str, cond: tuple, fmt: str = FORMAT_16K,
            **extra) -> None:
        voice, speaker, stretch = _voice_cycle(family, counters[family])
        counters[family] += 1
        sub = set_name if fmt == FORMAT_16K else "known_44k1_stereo"
        name = f"{sub}/{len(clips):03d}-{family}-{slug(voice)}-{cond[0]}-{slug(text)}.wav"
        clips.append(Clip(name, set_name, family, voice, speaker, stretch, text, cond[0],
                          cond[1], fmt, **extra))

    for i, (name, near) in enumerate(NEW_NAMES):
        text = LEARN_FRAMES[i % len(LEARN_FRAMES)].format(a=article(name), n=name)
        for family in ("flite", "festival"):
            for cond in (CLEAN, WHITE, BABBLE):
                add("new_names", family, text, cond, new_name=name, near_known=near)
        add("new_names", "espeak", text, CLEAN, new_name=name, near_known=near)
    for i, (text, name) in enumerate(NEW_NAME_OTHER):
        near = dict(NEW_NAMES)[name]
        for family in ("flite", "festival"):
            for cond in (CLEAN, (WHITE, BABBLE)[(i + (family == "festival")) % 2]):
                add("new_names", family, text, cond, new_name=name, near_known=near)
    noisy = (WHITE, BABBLE, PINK)
    for i, text in enumerate(KNOWN):
        for j, family in enumerate(FAMILIES):
            add("known", family, text, CLEAN)
            if (i + j) % 2 == 0:
                add("known", family, text, noisy[(i // 2 + j) % len(noisy)])
    for j, family in enumerate(FAMILIES):
        for i, text in enumerate(OFF_GRAMMAR):
            add("offgrammar", family, text, (CLEAN, WHITE, BABBLE)[(i + j) % 3])
    # A few known sentences again at 44.1 kHz stereo, clean and noisy, per family.
    sample = KNOWN[::9]
    for j, family in enumerate(FAMILIES):
        for k in range(K44_PER_FAMILY):
            add("known", family, sample[(j * K44_PER_FAMILY + k) % len(sample)],
                (CLEAN, WHITE)[k % 2], fmt=FORMAT_44K)
    for label in NON_SPEECH:
        clips.append(Clip(f"nonspeech/{len(clips):03d}-{label}.wav", "nonspeech", None, None,
                          None, None, "", label, None))
    return clips


# --- synthesis ------------------------------------------------------------------------------

def _read_mono(path: Path) -> np.ndarray:
    samples, rate = read_wav_native(path)
    x = samples[:, 0].astype(np.float64)
    if np.issubdtype(samples.dtype, np.integer):
        x /= float(np.iinfo(samples.dtype).max) + 1.0
    return resample(x, rate, RATE) if rate != RATE else x


def _checked_text(text: str) -> str:
    if not re.fullmatch(r"[a-z]+( [a-z]+)*", text):
        raise ValueError(f"a fixture sentence is lower-case words only: {text!r}")
    return text


def synthesize(requests: list[tuple[str, str, float | int | None, str]],
               checked_text=_checked_text) -> dict:
    """Speech for (family, voice, stretch, text) requests at 16 kHz, as float in [-1, 1].

    Festival starts slowly (about 1 s), so its requests are rendered in one batch per run.
    ``checked_text`` refuses a text the set does not allow (make_spelled.py passes its own:
    letters with commas and capitals).
    """
    out: dict = {}
    with tempfile.TemporaryDirectory() as tmp:
        tmpdir = Path(tmp)
        scheme: list[str] = []
        festival_files: list[tuple[tuple, Path]] = []
        for n, req in enumerate(dict.fromkeys(requests)):
            family, voice, stretch, text = req
            wav = tmpdir / f"{n}.wav"
            text = checked_text(text)
            if family == "espeak":
                subprocess.run(["espeak-ng", "-v", voice, "-s", str(stretch), "-w", str(wav),
                                "--", text], check=True, capture_output=True)
                out[req] = _read_mono(wav)
            elif family == "flite":
                subprocess.run(["flite", "-voice", voice, "--setf",
                                f"duration_stretch={stretch}", "-t", text, "-o", str(wav)],
                               check=True, capture_output=True)
                out[req] = _read_mono(wav)
            elif family == "festival":
                scheme.append(f"(voice_{voice})")
                scheme.append(f"(Parameter.set 'Duration_Stretch {stretch or 1.0})")
                scheme.append(f'(utt.save.wave (utt.synth (Utterance Text "{text}")) '
                              f'"{wav}" \'riff)')
                festival_files.append((req, wav))
            else:
                raise ValueError(f"unknown family {family!r}")
        if scheme:
            script = tmpdir / "render.scm"
            script.write_text("\n".join(scheme) + "\n")
            subprocess.run(["festival", "--batch", str(script)], check=True,
                           capture_output=True)
            for req, wav in festival_files:
                out[req] = _read_mono(wav)
    return out


@lru_cache(maxsize=1)
def babble_bed() -> np.ndarray:
    """Six other talkers at once, each time-reversed (no intelligible words), 16 kHz."""
    rng = np.random.default_rng(7)
    talkers = []
    with tempfile.TemporaryDirectory() as tmp:
        for i, (voice, wpm) in enumerate(BABBLE_TALKERS):
            wav = Path(tmp) / f"b{i}.wav"
            subprocess.run(["espeak-ng", "-v", voice, "-s", str(wpm), "-w", str(wav), "--",
                            BABBLE_TEXT], check=True, capture_output=True)
            x = _read_mono(wav)[::-1]
            talkers.append(np.roll(x / (np.sqrt(np.mean(x ** 2)) or 1.0),
                                   int(rng.integers(0, len(x)))))
    n = min(len(t) for t in talkers)
    return np.sum([t[:n] for t in talkers], axis=0)


def noise_of(kind: str, n: int, rng: np.random.Generator) -> np.ndarray:
    if kind == "white":
        return rng.standard_normal(n)
    if kind == "pink":
        spectrum = np.fft.rfft(rng.standard_normal(n))
        f = np.arange(len(spectrum), dtype=np.float64)
        f[0] = 1.0
        return np.fft.irfft(spectrum / np.sqrt(f), n)
    if kind == "babble":
        bed = babble_bed()
        start = int(rng.integers(0, len(bed)))
        return np.resize(np.roll(bed, -start), n)
    raise ValueError(f"unknown noise {kind!r}")


def seed_of(clip: Clip) -> int:
    return zlib.crc32(clip.file.encode())


def mix(speech: np.ndarray, clip: Clip) -> np.ndarray:
    rng = np.random.default_rng(seed_of(clip))
    pad = np.zeros(int(PAD_S * RATE))
    x = np.concatenate([pad, speech, pad])
    x = x + rng.standard_normal(len(x)) * 10 ** (FLOOR_DB / 20)
    if clip.snr_db is not None:
        noise = noise_of(clip.noise, len(x), rng)
        noise *= np.sqrt(np.mean(speech ** 2) / np.mean(noise ** 2) / 10 ** (clip.snr_db / 10))
        x = x + noise
    return x * (PEAK / (float(np.max(np.abs(x))) or 1.0))


# --- non-speech -----------------------------------------------------------------------------

def _decay(n: int, tau_s: float, attack_s: float = 0.0005) -> np.ndarray:
    t = np.arange(n) / RATE
    return np.exp(-t / tau_s) * (1 - np.exp(-t / attack_s))


def _door_knock(rng):
    """Three and then two knocks: damped low resonances (a wooden door) with a sharp onset."""
    x = np.zeros(int(2.5 * RATE))
    times = [0.3, 0.55, 0.8, 1.6, 1.85]
    for t0 in times:
        n = int(0.15 * RATE)
        t = np.arange(n) / RATE
        f = rng.uniform(150, 220)
        knock = (np.sin(2 * np.pi * f * t) + 0.5 * np.sin(2 * np.pi * 2.7 * f * t)
                 + 0.3 * rng.standard_normal(n) * _decay(n, 0.004)) * _decay(n, 0.03)
        i = int((t0 + rng.uniform(-0.02, 0.02)) * RATE)
        x[i:i + n] += knock
    return x


def _fan(rng):
    """A desk fan: low-passed noise with blade-rate amplitude modulation and motor hum."""
    n = int(2.5 * RATE)
    t = np.arange(n) / RATE
    brown = np.cumsum(rng.standard_normal(n))
    brown -= np.convolve(brown, np.ones(801) / 801, "same")     # no drift below ~20 Hz
    am = 1 + 0.3 * np.sin(2 * np.pi * 23 * t)
    hum = 0.2 * np.sin(2 * np.pi * 100 * t) + 0.1 * np.sin(2 * np.pi * 200 * t)
    return brown / np.std(brown) * am + hum


def _whistle(rng):
    """A person whistling: a pure tone gliding up and down with vibrato and breath noise."""
    n = int(2.0 * RATE)
    t = np.arange(n) / RATE
    f = 1400 + 500 * np.sin(2 * np.pi * 0.7 * t) + 15 * np.sin(2 * np.pi * 6 * t)
    phase = 2 * np.pi * np.cumsum(f) / RATE
    env = np.minimum(1, t / 0.1) * np.minimum(1, (t[-1] - t) / 0.1)
    return env * (np.sin(phase) + 0.05 * rng.standard_normal(n))


def _typing(rng):
    """Keyboard typing: short high-passed clicks at irregular intervals, in bursts."""
    x = np.zeros(int(2.5 * RATE))
    t = 0.15
    while t < 2.3:
        n = int(0.012 * RATE)
        click = np.diff(rng.standard_normal(n + 1)) * _decay(n, 0.002)
        i = int(t * RATE)
        x[i:i + n] += click * rng.uniform(0.5, 1.0)
        t += rng.uniform(0.06, 0.2) + (0.4 if rng.random() < 0.1 else 0.0)
    return x


def _cough(rng):
    """A cough: a plosive burst, then a breathy noise shaped by two vocal-tract resonances."""
    from scipy.signal import lfilter

    x = np.zeros(int(2.0 * RATE))
    for t0 in (0.3, 1.1):
        n = int(0.35 * RATE)
        src = rng.standard_normal(n) * (_decay(n, 0.012) + 0.4 * _decay(n, 0.12, 0.01))
        y = src
        for f, bw in ((600, 200), (1700, 300)):
            r = np.exp(-np.pi * bw / RATE)
            a = [1, -2 * r * np.cos(2 * np.pi * f / RATE), r * r]
            y = y + lfilter([1 - r], a, src)
        i = int(t0 * RATE)
        x[i:i + n] += y
    return x


NON_SPEECH = {"door-knock": _door_knock, "fan": _fan, "whistle": _whistle,
              "typing": _typing, "cough-burst": _cough}


# --- writing --------------------------------------------------------------------------------

def render(clips: list[Clip]) -> dict[str, tuple[np.ndarray, int, int]]:
    """file -> (samples, rate, channels) as written."""
    requests = [(c.family, c.voice, c.stretch, c.text) for c in clips if c.family]
    speech = synthesize(requests) if requests else {}
    out = {}
    for c in clips:
        if c.family is None:
            x = NON_SPEECH[c.noise](np.random.default_rng(seed_of(c)))
            x = x * (PEAK / float(np.max(np.abs(x))))
        else:
            x = mix(speech[(c.family, c.voice, c.stretch, c.text)], c)
        if c.format == FORMAT_44K:   # a slightly different right channel, as from a stereo mic
            y = resample(x, RATE, 44100)
            out[c.file] = (np.stack([y, 0.8 * y], axis=1), 44100, 2)
        else:
            out[c.file] = (x, RATE, 1)
    return out


def expected(clip: Clip, grammar) -> dict:
    if clip.set in ("offgrammar", "nonspeech"):
        return {"intent": None, "slots": {}}
    g = grammar.with_vocabulary([clip.new_name]) if clip.new_name else grammar
    intent = g.match(clip.text)
    if intent is None:
        raise SystemExit(f"not a sentence of the grammar: {clip.text!r}")
    return {"intent": intent.name, "slots": dict(intent.slots)}


KIND = {"new_names": "in_grammar", "known": "in_grammar", "offgrammar": "off_grammar",
        "nonspeech": "non_speech"}


def manifest_row(clip: Clip, grammar, samples: np.ndarray, rate: int, channels: int) -> dict:
    row = {"file": clip.file, "set": clip.set, "kind": KIND[clip.set], "family": clip.family,
           "voice": clip.voice, "speaker": clip.speaker, "text": clip.text,
           **expected(clip, grammar),
           "wpm": clip.stretch if clip.family == "espeak" else None,
           "duration_stretch": clip.stretch if clip.family in ("flite", "festival") else None,
           "noise": clip.noise, "snr_db": clip.snr_db, "format": clip.format,
           "rate": rate, "bits": 16, "channels": channels,
           "duration_s": round(len(samples) / rate, 3)}
    if clip.new_name:
        row["new_name"] = True
        row["name"] = clip.new_name
        if clip.near_known:
            row["near_known"] = clip.near_known
    return row


TSV_FIELDS = ("file", "set", "kind", "family", "voice", "speaker", "text", "intent", "slots",
              "new_name", "name", "near_known", "wpm", "duration_stretch", "noise", "snr_db",
              "format", "rate", "bits", "channels", "duration_s")


def write_tsv(path: Path, rows: list[dict]) -> None:
    with open(path, "w") as f:
        f.write("\t".join(TSV_FIELDS) + "\n")
        for r in rows:
            cells = []
            for k in TSV_FIELDS:
                v = r.get(k)
                if k == "slots":
                    v = ",".join(f"{a}={b}" for a, b in sorted(v.items()))
                cells.append("" if v is None else str(v))
            f.write("\t".join(cells) + "\n")


def missing_programs() -> list[str]:
    return [p for p in PROGRAMS.values() if shutil.which(p) is None]


def generate(out: Path, grammar) -> int:
    clips = plan()
    audio = render(clips)
    if out.exists():
        for old in out.rglob("*.wav"):
            old.unlink()
    rows = []
    for c in clips:
        path = out / c.file
        path.parent.mkdir(parents=True, exist_ok=True)
        samples, rate, channels = audio[c.file]
        write_wav(path, samples, rate, bits=16)
        rows.append(manifest_row(c, grammar, samples, rate, channels))
    (out / "manifest.json").write_text(json.dumps(rows, indent=1) + "\n")
    write_tsv(out / "manifest.tsv", rows)
    size = sum(p.stat().st_size for p in out.rglob("*.wav"))
    print(f"wrote {len(rows)} clips ({size / 1e6:.1f} MB) to {out}")
    return 0


def check_sample(clips: list[Clip]) -> list[Clip]:
    """One clip per (set, family, noise, format): every code path, a few dozen files."""
    seen, out = set(), []
    for c in clips:
        key = (c.set, c.family, c.noise, c.format)
        if key not in seen:
            seen.add(key)
            out.append(c)
    return out


def check(out: Path, files: list[str]) -> int:
    missing = missing_programs()
    if missing:
        print(f"cannot check: {', '.join(missing)} not installed (apt-get install "
              f"{' '.join(DEBIAN_PACKAGES)})", file=sys.stderr)
        return 2
    clips = plan()
    if files:
        by_file = {c.file: c for c in clips}
        unknown = [f for f in files if f not in by_file]
        if unknown:
            print(f"not a file of the manifest: {unknown[0]}", file=sys.stderr)
            return 2
        chosen = [by_file[f] for f in files]
    else:
        chosen = check_sample(clips)
    audio = render(chosen)
    differ = []
    with tempfile.TemporaryDirectory() as tmp:
        for c in chosen:
            samples, rate, _ = audio[c.file]
            fresh = write_wav(Path(tmp) / "x.wav", samples, rate, bits=16).read_bytes()
            committed = out / c.file
            if not committed.exists() or committed.read_bytes() != fresh:
                differ.append(c.file)
    for f in differ:
        print(f"differs: {f}", file=sys.stderr)
    print(f"checked {len(chosen)} clips: {len(chosen) - len(differ)} identical")
    return 1 if differ else 0


# --- human recordings -----------------------------------------------------------------------

TESTDATA = Path("/usr/share/pocketsphinx/test/data")
HUMAN_PACKAGE = "pocketsphinx-testdata"


def _transcripts(path: Path) -> dict[str, str]:
    """sphinx transcription lines: "<s> words </s> (id)"."""
    out = {}
    for line in path.read_text().splitlines():
        m = re.fullmatch(r"\s*(?:<s>)?\s*(.*?)\s*(?:</s>)?\s*\((\S+)\)\s*", line)
        if m:
            out[m.group(2)] = " ".join(m.group(1).split())
    return out


def copy_human(out: Path) -> int:
    """Copy pocketsphinx-testdata's human recordings (BSD-2, CMU) and their grammars.

    cards/: five speakers' card names with cards.gram (the JSGF whose lower-case "v" header
    issue 13 is about); goforward/: one raw 16 kHz 16-bit mono recording and goforward.gram;
    librivox/: five read sentences with no grammar (for free-vocabulary decoding).
    """
    if not TESTDATA.is_dir():
        print(f"{TESTDATA} is missing: apt-get install {HUMAN_PACKAGE}", file=sys.stderr)
        return 2
    rows = []
    cards = out / "cards"
    cards.mkdir(parents=True, exist_ok=True)
    shutil.copyfile(TESTDATA / "cards" / "cards.gram", cards / "cards.gram")
    shutil.copyfile(TESTDATA / "cards" / "cards.transcription", cards / "cards.transcription")
    for fid, text in sorted(_transcripts(TESTDATA / "cards" / "cards.transcription").items()):
        shutil.copyfile(TESTDATA / "cards" / f"{fid}.wav", cards / f"{fid}.wav")
        rows.append({"file": f"cards/{fid}.wav", "set": "cards", "grammar": "cards/cards.gram",
                     "text": text, "source": f"{TESTDATA}/cards/{fid}.wav"})
    forward = out / "goforward"
    forward.mkdir(parents=True, exist_ok=True)
    shutil.copyfile(TESTDATA / "goforward.gram", forward / "goforward.gram")
    raw = np.frombuffer((TESTDATA / "goforward.raw").read_bytes(), dtype="<i2")
    write_wav(forward / "goforward.wav", raw, 16000, bits=16)
    # The text is the one pocketsphinx's own test expects for this file (test_fsg, test_jsgf).
    rows.append({"file": "goforward/goforward.wav", "set": "goforward",
                 "grammar": "goforward/goforward.gram", "text": "go forward ten meters",
                 "source": f"{TESTDATA}/goforward.raw (raw 16 kHz 16-bit mono, wrapped as WAV)"})
    libri = out / "librivox"
    libri.mkdir(parents=True, exist_ok=True)
    shutil.copyfile(TESTDATA / "librivox" / "transcription", libri / "transcription")
    for fid, text in sorted(_transcripts(TESTDATA / "librivox" / "transcription").items()):
        shutil.copyfile(TESTDATA / "librivox" / f"{fid}.wav", libri / f"{fid}.wav")
        rows.append({"file": f"librivox/{fid}.wav", "set": "librivox", "grammar": None,
                     "text": text, "source": f"{TESTDATA}/librivox/{fid}.wav"})
    for r in rows:
        samples, rate = read_wav_native(out / r["file"])
        r.update({"package": HUMAN_PACKAGE, "rate": rate, "bits": 16,
                  "channels": samples.shape[1], "duration_s": round(len(samples) / rate, 3)})
    (out / "manifest.json").write_text(json.dumps(rows, indent=1) + "\n")
    shutil.copyfile(Path("/usr/share/doc") / HUMAN_PACKAGE / "copyright", out / "COPYRIGHT")
    print(f"copied {len(rows)} human recordings to {out}")
    return 0


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=VOICES_DIR)
    parser.add_argument("--check", nargs="*", metavar="FILE", default=None,
                        help="render these manifest files (default: a sample) again and "
                             "compare them byte for byte with the tree's")
    parser.add_argument("--human", action="store_true",
                        help=f"copy the human recordings of {HUMAN_PACKAGE} to {HUMAN_DIR}")
    args = parser.parse_args(argv)
    if args.human:
        return copy_human(HUMAN_DIR)
    if args.check is not None:
        return check(args.out, args.check)
    from kille_voice.language.grammar import Grammar

    grammar = Grammar.load()
    missing = missing_programs()
    if missing:
        print(f"{', '.join(missing)} not installed: apt-get install "
              f"{' '.join(DEBIAN_PACKAGES)}", file=sys.stderr)
        return 2
    return generate(args.out, grammar)


if __name__ == "__main__":
    sys.exit(main())
