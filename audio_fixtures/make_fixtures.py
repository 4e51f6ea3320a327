"""Render the speech fixtures: grammar sentences, off-grammar sentences and non-speech.

Rerun with ``python audio_fixtures/make_fixtures.py`` (from the checkout); it rewrites every
WAV and manifest.json / manifest.tsv deterministically (fixed seeds, espeak-ng voices).

Each in-grammar sentence is spoken by one of several espeak-ng voices at one of several
speaking rates, with a noise level and a sample format chosen in rotation, so the set is
small (a few MB) but covers the variations issue 3 asks for. Expected intent and slots come
from ``Grammar.match`` on the expected text: the manifest cannot drift from the grammar.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent))

from kille_voice.audio.wavio import read_wav_native, resample, write_wav  # noqa: E402

# Sentences of the grammar: every intent, every thesis object, every relation at least once.
IN_GRAMMAR = (
    "what is this", "do you know what this is", "this is a book", "this is an apple",
    "this is the banana", "this is a bear", "this is a bottle", "this is a box", "this is a cap",
    "this is a car", "this is a cup", "this is a gnome", "this is a paint can", "this is a shoe",
    "this is a shoebox", "that is correct", "correct", "that is not what i said",
    "i said a box", "i said a cup", "forget the book", "forget the paint can",
    "when i said shoe i meant shoebox", "when i said cap i meant cup",
    "call the car a box", "the bottle is to the left of the book",
    "the cup is to the right of the box", "the apple is in front of the bear",
    "the shoe is behind the car", "the gnome is near the banana", "the cap is close to the cup",
    "where are these", "where is the book", "where is the apple", "what do you know",
    "goodbye", "yes", "no", "what do you see", "i did not say that", "rename the box to a car",
    "forget everything about the gnome", "here is a cup", "what have you learned",
)

# Said to the agent but not commands: a good recogniser hears them and rejects them.
OFF_GRAMMAR = (
    "the weather is nice today", "please open the window", "i would like a cup of tea",
    "can you play some music", "my brother is coming home tomorrow",
    "how many people live in this city", "turn off the lights in the kitchen",
    "she sells sea shells by the sea shore", "i forgot my keys at the office",
    "what time does the train leave", "let us go for a walk", "this soup is too hot",
)

VOICES = ("en-us", "en", "en+f3", "en+m3", "en-us+f2", "en-gb-scotland")
RATES = (150, 175, 200)
SNR_DB = (None, 20.0, 12.0)           # None: clean
# (rate Hz, bits, channels): mostly 16 kHz mono to keep the set small, some of every kind.
FORMATS = ((16000, 16, 1), (16000, 16, 1), (22050, 16, 1), (16000, 16, 1), (16000, 8, 1),
           (16000, 16, 1), (44100, 16, 1), (16000, 16, 1), (16000, 16, 1), (48000, 24, 1),
           (16000, 16, 1), (22050, 8, 2), (16000, 16, 1), (16000, 16, 1), (16000, 16, 2),
           (16000, 16, 1), (32000, 32, 1), (16000, 16, 1))
TAKES_PER_SENTENCE = 2                # in-grammar sentences are spoken twice, differently
SPEECH_RATE = 22050                   # espeak-ng's native rate
LEAD_SILENCE_S = 0.2                  # recordings from a microphone start and end quietly


def speak(text: str, voice: str, wpm: int) -> np.ndarray:
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "s.wav"
        subprocess.run(["espeak-ng", "-v", voice, "-s", str(wpm), "-w", str(out), "--", text],
                       check=True, capture_output=True)
        samples, rate = read_wav_native(out)
    x = samples[:, 0].astype(np.float64)
    return resample(x, rate, SPEECH_RATE) if rate != SPEECH_RATE else x


def room_noise(n: int, rng: np.random.Generator, colour: str) -> np.ndarray:
    white = rng.standard_normal(n)
    if colour == "white":
        return white
    # pink-ish: 1/f amplitude shaping in the frequency domain
    spectrum = np.fft.rfft(white)
    f = np.arange(len(spectrum), dtype=np.float64)
    f[0] = 1.0
    return np.fft.irfft(spectrum / np.sqrt(f), n)


def with_noise(speech: np.ndarray, snr_db: float | None, rng: np.random.Generator,
               colour: str) -> np.ndarray:
    pad = np.zeros(int(LEAD_SILENCE_S * SPEECH_RATE))
    x = np.concatenate([pad, speech, pad])
    # A faint floor even on "clean" takes: digital zeros never come out of a microphone.
    floor = room_noise(len(x), rng, "white") * 10 ** (-70 / 20)
    if snr_db is None:
        return x + floor
    speech_power = np.mean(speech ** 2)
    noise = room_noise(len(x), rng, colour)
    noise *= np.sqrt(speech_power / np.mean(noise ** 2) / 10 ** (snr_db / 10))
    return x + noise + floor


def normalise(x: np.ndarray, peak: float = 0.7) -> np.ndarray:
    m = float(np.max(np.abs(x))) or 1.0
    return x * (peak / m)


def save(path: Path, x: np.ndarray, fmt: tuple[int, int, int]) -> dict:
    rate, bits, channels = fmt
    y = resample(x, SPEECH_RATE, rate) if rate != SPEECH_RATE else x
    if channels == 2:   # a slightly different right channel, as from a real stereo mic
        y = np.stack([y, 0.8 * y], axis=1)
    write_wav(path, y, rate, bits=bits)
    return {"rate": rate, "bits": bits, "channels": channels}


def non_speech(rng: np.random.Generator) -> list[tuple[str, np.ndarray]]:
    sr = SPEECH_RATE
    t = np.arange(int(2.0 * sr)) / sr
    out = [("noise-white", 0.2 * room_noise(len(t), rng, "white")),
           ("noise-pink", 0.3 * normalise(room_noise(len(t), rng, "pink")))]
    # Coughs: two or three short bursts of band-passed noise with a fast attack.
    for k in range(2):
        x = np.zeros(len(t))
        for start in rng.uniform(0.2, 1.4, size=2 + k):
            n = int(0.25 * sr)
            env = np.exp(-np.arange(n) / (0.05 * sr)) * (1 - np.exp(-np.arange(n) / (0.005 * sr)))
            burst = np.convolve(rng.standard_normal(n), np.hanning(9), "same") * env
            i = int(start * sr)
            x[i:i + n] += burst[: len(x) - i]
        out.append((f"cough-{k + 1}", normalise(x)))
    # Music-like: a melody of harmonic notes, and a sustained chord with vibrato.
    melody = np.zeros(len(t))
    notes = (261.6, 329.6, 392.0, 523.3, 392.0, 329.6, 293.7, 261.6)
    step = len(t) // len(notes)
    for i, f0 in enumerate(notes):
        seg = np.arange(step) / sr
        tone = sum(np.sin(2 * np.pi * f0 * h * seg) / h for h in (1, 2, 3, 4))
        melody[i * step:(i + 1) * step] = tone * np.exp(-seg * 3)
    out.append(("music-melody", normalise(melody)))
    vib = 1 + 0.01 * np.sin(2 * np.pi * 5 * t)
    chord = sum(np.sin(2 * np.pi * f * vib * t) for f in (220.0, 277.2, 329.6))
    out.append(("music-chord", normalise(chord)))
    out.append(("tone-beeps", normalise(np.sin(2 * np.pi * 1000 * t) * (np.sin(2 * np.pi * 3 * t) > 0.5))))
    out.append(("hum-50hz", 0.3 * np.sin(2 * np.pi * 50 * t) + 0.1 * np.sin(2 * np.pi * 150 * t)))
    clicks = np.zeros(len(t))
    clicks[rng.integers(0, len(t), 12)] = 0.9
    out.append(("clicks", np.convolve(clicks, np.hanning(30), "same")))
    out.append(("silence", room_noise(len(t), rng, "white") * 10 ** (-65 / 20)))
    return out


def expected(text: str, grammar) -> dict:
    intent = grammar.match(text) if grammar is not None else None
    return {"intent": intent.name if intent else None,
            "slots": dict(intent.slots) if intent else {}}


def enrollment(root: Path) -> None:
    """Each voice reading grammars/enrollment.txt once, clean, at the rates in rotation:
    what `kille-voice models adapt` and the benchmark's "sphinx-adapted" row learn from.
    None of these sentences is a command, so no test take is heard during adaptation."""
    from kille_voice.asr.adapt import PROMPTS_FILE, load_prompts, prompt_listing, take_file_name

    rng = np.random.default_rng(20261215)   # its own seed: the test takes stay as they were
    prompts = load_prompts()
    for voice in VOICES:
        d = root / voice
        d.mkdir(parents=True, exist_ok=True)
        for old in d.glob("*.wav"):
            old.unlink()
        for i, text in enumerate(prompts):
            x = normalise(with_noise(speak(text, voice, RATES[i % len(RATES)]), None, rng,
                                     "white"))
            save(d / take_file_name(i), x, (16000, 16, 1))
        (d / PROMPTS_FILE).write_text(prompt_listing(prompts))


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=HERE)
    args = parser.parse_args(argv)
    from kille_voice.language.grammar import Grammar

    grammar = Grammar.load()
    out: Path = args.out
    out.mkdir(parents=True, exist_ok=True)
    for old in out.glob("*.wav"):
        old.unlink()
    rng = np.random.default_rng(20261214)
    rows = []
    k = 0
    for i, text in enumerate(IN_GRAMMAR):
        exp = expected(text, grammar)
        if exp["intent"] is None:
            raise SystemExit(f"not a sentence of the grammar: {text!r}")
        for take in range(TAKES_PER_SENTENCE):
            voice, wpm = VOICES[k % len(VOICES)], RATES[(k // 2) % len(RATES)]
            snr, fmt = SNR_DB[k % len(SNR_DB)], FORMATS[k % len(FORMATS)]
            colour = "pink" if k % 2 else "white"
            x = normalise(with_noise(speak(text, voice, wpm), snr, rng, colour))
            name = f"in-{i:02d}{'ab'[take]}-{text.replace(' ', '_')[:32]}.wav"
            meta = save(out / name, x, fmt)
            rows.append({"file": name, "kind": "in_grammar", "text": text, **exp,
                         "voice": voice, "wpm": wpm,
                         "snr_db": snr, "noise": colour if snr is not None else "none", **meta})
            k += 1
    for i, text in enumerate(OFF_GRAMMAR):
        if grammar.match(text) is not None:
            raise SystemExit(f"meant to be off-grammar but the grammar accepts: {text!r}")
        voice, wpm, snr = VOICES[i % len(VOICES)], RATES[i % len(RATES)], SNR_DB[i % 2]
        x = normalise(with_noise(speak(text, voice, wpm), snr, rng, "white"))
        name = f"off-{i:02d}-{text.replace(' ', '_')[:32]}.wav"
        meta = save(out / name, x, FORMATS[i % len(FORMATS)])
        rows.append({"file": name, "kind": "off_grammar", "text": text, "intent": None,
                     "slots": {}, "voice": voice, "wpm": wpm, "snr_db": snr,
                     "noise": "white" if snr is not None else "none", **meta})
    for label, x in non_speech(rng):
        name = f"noise-{label}.wav"
        meta = save(out / name, x, (16000, 16, 1))
        rows.append({"file": name, "kind": "silence" if label == "silence" else "non_speech",
                     "text": "", "intent": None, "slots": {}, "voice": None, "wpm": None,
                     "snr_db": None, "noise": label, **meta})
    enrollment(out / "enrollment")
    (out / "manifest.json").write_text(json.dumps(rows, indent=1) + "\n")
    with open(out / "manifest.tsv", "w") as f:
        f.write("file\tkind\ttext\tintent\tslots\tvoice\twpm\tsnr_db\trate\tbits\tchannels\n")
        for r in rows:
            slots = ",".join(f"{k}={v}" for k, v in sorted(r["slots"].items()))
            f.write("\t".join(str(x) if x is not None else "" for x in (
                r["file"], r["kind"], r["text"], r["intent"], slots, r["voice"], r["wpm"],
                r["snr_db"], r["rate"], r["bits"], r["channels"])) + "\n")
    size = sum(p.stat().st_size for p in out.rglob("*.wav"))
    print(f"wrote {len(rows)} fixtures ({size / 1e6:.1f} MB) to {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
