"""Render spelled names ("K, E, double T, L, E") in three synthesizer families (issue 12 A).

Rerun with ``python audio_fixtures/make_spelled.py`` (from the checkout); it rewrites
audio_fixtures/voices/spelled/ (WAVs, manifest.json) deterministically. With ``--check`` it
renders every clip again into memory and compares it byte for byte with the tree's.

What is said. The 16 one-word new names of audio_fixtures/voices/new_names/ (none of them in
grammars/objects.txt), each spelled once per family (flite, festival, espeak-ng), with the
voices, rates, noise and level of make_voice_families.py (imported from it, not copied).
A name is clean in some families and noisy (white 15 dB or babble 12 dB) in the others, so
each family has 8 clean and 8 noisy clips. The way it is spelled rotates, as tutors differ:
the letters alone, "spelled ..." or "it is spelled ..." before them, and a doubled letter
said as "double t" or as the letter twice. The synthesizers read capital letters between
commas as letter names (checked with ``flite -ps``, festival's Segment relation and
``espeak-ng -x``); espeak-ng's English says "zed".

Each row of the manifest names its ``learn_clip``: the new_names clip of the same name and
family ("this is a kettle"), of the same noise when there is one, for ``bench spelling``'s
whole lesson. Kept small: 48 clips of 16 kHz mono 16-bit.

``--set heldout`` writes audio_fixtures/voices/spelled_heldout/ instead: 48 other names
(spelled_heldout_names.txt, written blind by a helper session that read nothing of the
repository), each in one family (in turn), with its own learn clip ("here is a whisk") in
the same voice and noise. The way of spelling and the noise are rotated apart, so that a
carrier is said in clean and in noisy clips alike. For scoring what was chosen on the 16
names above (``bench spelling --set heldout``), never for choosing.
"""

from __future__ import annotations

import argparse
import json
import re
import sys
import tempfile
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))
sys.path.insert(0, str(HERE.parent))

import make_voice_families as voices  # noqa: E402
from kille_voice.audio.wavio import write_wav  # noqa: E402

OUT = voices.VOICES_DIR / "spelled"
OUT_HELDOUT = voices.VOICES_DIR / "spelled_heldout"
HELDOUT_NAMES = HERE / "spelled_heldout_names.txt"
FAMILY_ORDER = ("flite", "festival", "espeak")
# One-word names of make_voice_families.NEW_NAMES (a spelled name is one word here).
NAMES = ("kettle", "stapler", "lamp", "spoon", "pencil", "wallet", "toaster", "candle",
         "hammer", "umbrella", "headphones", "screwdriver", "laptop", "orange", "jar", "pear")
# (carrier said before the letters, a doubled letter said as "double X")
FORMS = (("", False), ("spelled", True), ("", True), ("it is spelled", False))
NOISY = (voices.WHITE, voices.BABBLE)


def spoken_letters(name: str, double: bool) -> list[str]:
    """The letter names as said: ["K", "E", "double T", "L", "E"] (or T, T)."""
    out: list[str] = []
    i = 0
    while i < len(name):
        letter = name[i].upper()
        if double and i + 1 < len(name) and name[i + 1] == name[i]:
            out.append(f"double {letter}")
            i += 2
        else:
            out.append(letter)
            i += 1
    return out


def spelled_text(name: str, carrier: str, double: bool) -> str:
    text = ", ".join(spoken_letters(name, double))
    return f"{carrier} {text}" if carrier else text


def _checked(text: str) -> str:
    if not re.fullmatch(r"(?:(?:it is )?spelled )?(?:double )?[A-Z](?:, (?:double )?[A-Z])*",
                        text):
        raise ValueError(f"not a spelled name: {text!r}")
    return text


def spelled_row(file: str, set_name: str, family: str, k: int, name: str,
                form: tuple[str, bool], noise: tuple) -> dict:
    """One manifest row: ``name`` spelled in ``family``'s ``k``-th voice, said in ``form``
    (carrier, doubled letter said as "double"), in ``noise``."""
    voice, speaker, stretch = voices._voice_cycle(family, k)
    carrier, double = form
    return {"file": file, "set": set_name, "family": family, "voice": voice,
            "speaker": speaker, "stretch": stretch, "text": spelled_text(name, carrier, double),
            "name": name, "letters": name, "carrier": carrier or None,
            "double_said": double and re.search(r"(.)\1", name) is not None,
            "noise": noise[0], "snr_db": noise[1]}


def plan() -> list[dict]:
    rows = []
    for i, name in enumerate(NAMES):
        for j, family in enumerate(FAMILY_ORDER):
            voice, _, _ = voices._voice_cycle(family, i)
            noise = voices.CLEAN if (i + j) % 2 == 0 else NOISY[(i // 2 + j) % 2]
            file = (f"spelled/{len(rows):03d}-{family}-{voices.slug(voice)}-{noise[0]}-"
                    f"{name}.wav")
            rows.append(spelled_row(file, "spelled", family, i, name,
                                    FORMS[(i + j) % len(FORMS)], noise))
    return rows


def heldout_names() -> tuple[str, ...]:
    """The blind names of spelled_heldout_names.txt, in order (# lines are notes)."""
    names = [line.strip() for line in HELDOUT_NAMES.read_text(encoding="utf-8").splitlines()
             if line.strip() and not line.lstrip().startswith("#")]
    bad = [n for n in names if not re.fullmatch(r"[a-z]+", n)]
    if bad:
        raise SystemExit(f"{HELDOUT_NAMES}: not one plain lower-case word: {bad[0]!r}")
    return tuple(names)


def plan_heldout() -> list[dict]:
    """One clip per blind name, the families in turn; each with a learn clip of its own."""
    rows = []
    for i, name in enumerate(heldout_names()):
        family = FAMILY_ORDER[i % len(FAMILY_ORDER)]
        k = i // len(FAMILY_ORDER)              # the family's own counter
        voice, _, _ = voices._voice_cycle(family, k)
        noise = voices.CLEAN if k % 2 == 0 else NOISY[(k // 2) % 2]
        stem = f"{i:03d}-{family}-{voices.slug(voice)}-{noise[0]}"
        learn = voices.LEARN_FRAMES[i % len(voices.LEARN_FRAMES)].format(
            a=voices.article(name), n=name)
        row = spelled_row(f"spelled_heldout/{stem}-{name}.wav", "spelled_heldout", family, k,
                          name, FORMS[(k // 2) % len(FORMS)], noise)
        row.update(learn_clip=f"spelled_heldout/learn-{stem}-{voices.slug(learn)}.wav",
                   learn_text=learn)
        rows.append(row)
    return rows


def learn_clip(name: str, family: str, noise: str, manifest: list[dict]) -> str:
    """The new_names clip teaching ``name`` in ``family``: same noise when there is one."""
    ours = [r for r in manifest if r["set"] == "new_names" and r.get("name") == name
            and r["family"] == family and r["intent"] == "learn"]
    if not ours:
        raise SystemExit(f"no learn clip of {name!r} in {family} in voices/manifest.json")
    same = [r for r in ours if r["noise"] == noise]
    return (same or ours)[0]["file"]


def synthesize(rows: list[dict]) -> dict[str, "object"]:
    """file -> speech at 16 kHz as float (make_voice_families' programs and reading)."""
    request = {row["file"]: (row["family"], row["voice"], row["stretch"], row["text"])
               for row in rows}
    speech = voices.synthesize(list(request.values()), checked_text=_checked)
    return {file: speech[req] for file, req in request.items()}


def render(rows: list[dict]) -> dict[str, "object"]:
    """file -> samples of every spelled clip, and of each row's own learn clip if it has
    one (the held-out set: ``learn_text``)."""
    speech = synthesize(rows)
    learn_rows = [r for r in rows if "learn_text" in r]
    requests = {r["learn_clip"]: (r["family"], r["voice"], r["stretch"], r["learn_text"])
                for r in learn_rows}
    learned = voices.synthesize(list(requests.values())) if requests else {}
    out = {}
    for row in rows:
        clip = voices.Clip(row["file"], "spelled", row["family"], row["voice"], row["speaker"],
                           row["stretch"], row["text"], row["noise"], row["snr_db"])
        out[row["file"]] = voices.mix(speech[row["file"]], clip)
    for row in learn_rows:
        clip = voices.Clip(row["learn_clip"], "spelled", row["family"], row["voice"],
                           row["speaker"], row["stretch"], row["learn_text"], row["noise"],
                           row["snr_db"])
        out[row["learn_clip"]] = voices.mix(learned[requests[row["learn_clip"]]], clip)
    return out


def generate(out: Path, rows: list[dict]) -> int:
    manifest = json.loads((voices.VOICES_DIR / "manifest.json").read_text())
    audio = render(rows)
    out.mkdir(parents=True, exist_ok=True)
    for old in out.glob("*.wav"):
        old.unlink()
    for row in rows:
        if "learn_text" in row:
            write_wav(out / Path(row["learn_clip"]).name, audio[row["learn_clip"]],
                      voices.RATE, bits=16)
        samples = audio[row["file"]]
        write_wav(out / Path(row["file"]).name, samples, voices.RATE, bits=16)
        if "learn_text" not in row:
            row["learn_clip"] = learn_clip(row["name"], row["family"], row["noise"], manifest)
        row.update(rate=voices.RATE, bits=16, channels=1,
                   duration_s=round(len(samples) / voices.RATE, 3))
    (out / "manifest.json").write_text(json.dumps(rows, indent=1) + "\n")
    size = sum(p.stat().st_size for p in out.glob("*.wav"))
    print(f"wrote {len(rows)} clips ({size / 1e6:.1f} MB) to {out}")
    return 0


def check(out: Path, rows: list[dict]) -> int:
    audio = render(rows)
    differ = []
    with tempfile.TemporaryDirectory() as tmp:
        for file, samples in audio.items():
            fresh = write_wav(Path(tmp) / "x.wav", samples, voices.RATE, bits=16).read_bytes()
            committed = out / Path(file).name
            if not committed.exists() or committed.read_bytes() != fresh:
                differ.append(file)
    for f in differ:
        print(f"differs: {f}", file=sys.stderr)
    print(f"checked {len(audio)} clips: {len(audio) - len(differ)} identical")
    return 1 if differ else 0


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--set", choices=("spelled", "heldout"), default="spelled",
                        help="the 16 names (default) or the 48 held-out names")
    parser.add_argument("--out", type=Path, default=None)
    parser.add_argument("--check", action="store_true",
                        help="render every clip again and compare it with the tree's")
    args = parser.parse_args(argv)
    rows = plan_heldout() if args.set == "heldout" else plan()
    out = args.out or (OUT_HELDOUT if args.set == "heldout" else OUT)
    missing = voices.missing_programs()
    if missing:
        print(f"{', '.join(missing)} not installed: apt-get install "
              f"{' '.join(voices.DEBIAN_PACKAGES)}", file=sys.stderr)
        return 2
    return check(out, rows) if args.check else generate(out, rows)


if __name__ == "__main__":
    sys.exit(main())
