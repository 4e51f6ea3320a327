"""Speaker adaptation: PocketSphinx's acoustic model fitted to one tutor's voice.

The bundled US-English model was trained on other voices; on the fixtures' voices it hears
"cup" for "cap" and "bottle" for "apple" (``kille-voice bench asr``: 83% of commands right).
CMU Sphinx's documented remedy is MAP adaptation on a few minutes of the speaker reading
known sentences, and that is what this module runs, with CMU's own tools from Debian:
``sphinx_fe`` (sphinxbase-utils) computes the model's features, ``bw`` (sphinxtrain) collects
the statistics along the known words, ``map_adapt`` moves the Gaussians toward the speaker.
Each take is also used with room noise added (brown noise at 20 and 10 dB), so the adapted
model keeps working in a louder room than the one the tutor read in.

The result is a complete model directory (the base model's files with adapted means and
variances, plus ``adaptation.json``) that ``SphinxEngine`` loads with ``acoustic_model``.
"""

from __future__ import annotations

import json
import os
import re
import shutil
import struct
import subprocess
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from kille_voice import config
from kille_voice.audio.wavio import TARGET_RATE, is_silent, read_wav, write_wav
from kille_voice.errors import AudioError, ModelError
from kille_voice.language.pronunciation import espeak_pronunciations

MANIFEST = "adaptation.json"
PROMPTS_FILE = "prompts.tsv"
DEFAULT_NAME = "sphinx-adapted"
# The grammar-score gate's centre for an adapted model: adaptation raises the score of the
# tutor's commands (lowest correct one -21.6 per frame on the fixtures, against -31.3 before)
# far more than that of other speech forced onto the grammar (-30.4 and below, but one
# near-sentence), so the centre moves up; ``bench asr`` reports it cross-validated.
ADAPTED_CONFIDENCE_CENTRE = -26.0
# The decoder's word beam for an adapted model. Such a model fits music's steady tones
# about as well as any word, so under PocketSphinx's default (7e-29) the lattice of a
# chord grows until decoding takes 0.3-0.9 of real time; 1e-24 keeps every fixture's
# result and brings the benchmark's real-time factor to ~0.07. (The bundled model keeps
# the default: a narrower beam there lets three more off-grammar sentences through.)
ADAPTED_WORD_BEAM = 1e-24
# Files of the base model copied unchanged into the adapted one.
_COPIED = ("mdef", "feat.params", "noisedict", "sendump", "transition_matrices")
_TOOLS = {"sphinx_fe": "sphinxbase-utils", "bw": "sphinxtrain", "map_adapt": "sphinxtrain",
          "pocketsphinx_mdef_convert": "pocketsphinx"}
_TOOL_DIRS = ("/usr/lib/sphinxtrain", "/usr/libexec/sphinxtrain", "/usr/local/lib/sphinxtrain")
_MIXW_LOG_STEP = 1024 * np.log(1.0001)   # sendump's 8-bit units: -log base 1.0001, >> 10


@dataclass(frozen=True)
class AdaptationSettings:
    augment_snr_db: tuple[float, ...] = (20.0, 10.0)   # noisy copies of every take
    min_takes: int = 10            # fewer is too little speech to move the model safely
    min_voiced_seconds: float = 0.3
    seed: int = 0                  # the added noise is reproducible
    confidence_centre: float = ADAPTED_CONFIDENCE_CENTRE
    word_beam: float = ADAPTED_WORD_BEAM

    def __post_init__(self) -> None:
        if any(not -10.0 <= snr <= 60.0 for snr in self.augment_snr_db):
            raise ValueError("augment_snr_db values must be between -10 and 60 dB")
        if self.min_takes < 1:
            raise ValueError("min_takes must be at least 1")
        if self.min_voiced_seconds < 0:
            raise ValueError("min_voiced_seconds cannot be negative")
        if not 0.0 < self.word_beam < 1.0:
            raise ValueError("word_beam must be between 0 and 1")


@dataclass(frozen=True)
class EnrollmentTake:
    """One recording of the tutor and the sentence it holds."""
    wav: Path
    text: str


def load_prompts(path: str | Path | None = None) -> list[str]:
    """The sentences to read (grammars/enrollment.txt): one a line, ``#`` comments."""
    path = Path(path) if path is not None else config.grammars_dir() / "enrollment.txt"
    try:
        lines = path.read_text(encoding="utf-8").splitlines()
    except (OSError, UnicodeDecodeError) as exc:
        why = getattr(exc, "strerror", None) or "it is not UTF-8 text"
        raise ModelError(f"{path} cannot be read ({why}).") from None
    prompts = [_words(line.split("#", 1)[0]) for line in lines]
    return [p for p in prompts if p]


def _words(text: str) -> str:
    return " ".join(re.findall(r"[a-z']+", text.lower()))


def take_file_name(index: int) -> str:
    """The WAV file of the ``index``-th prompt in a listing made by ``prompt_listing``."""
    return f"{index:02d}.wav"


def prompt_listing(prompts: list[str]) -> str:
    """The ``prompts.tsv`` text for one take of each prompt, in order: what
    ``read_enrollment`` reads (``file<TAB>sentence`` a line, under a header)."""
    rows = [f"{take_file_name(i)}\t{p}\n" for i, p in enumerate(prompts)]
    return "file\ttext\n" + "".join(rows)


def read_enrollment(directory: str | Path) -> list[EnrollmentTake]:
    """The takes listed in ``directory/prompts.tsv`` (``file<TAB>sentence`` a line)."""
    directory = Path(directory)
    listing = directory / PROMPTS_FILE
    if not directory.is_dir():
        raise ModelError(f"{directory} is not a directory of enrollment recordings.")
    try:
        lines = listing.read_text(encoding="utf-8").splitlines()
    except OSError:
        raise ModelError(f"{listing} is missing: it lists each WAV file and the sentence "
                         "read in it, tab-separated.") from None
    except UnicodeDecodeError:
        raise ModelError(f"{listing} is not UTF-8 text.") from None
    takes = []
    for number, line in enumerate(lines, 1):
        if not line.strip() or line.startswith("#") or line.startswith("file\t"):
            continue
        name, _, text = line.partition("\t")
        if not text.strip() or "/" in name or name.startswith("."):
            raise ModelError(f"{listing}:{number}: expected a file name in this directory, "
                             "a tab, and the sentence read.")
        wav = directory / name.strip()
        if not wav.is_file():
            raise ModelError(f"{listing}:{number}: {wav.name} does not exist.")
        takes.append(EnrollmentTake(wav, _words(text)))
    return takes


def find_tools() -> dict[str, Path]:
    """The CMU Sphinx programs adaptation runs; ModelError names any that is missing."""
    found, missing = {}, []
    for tool, package in _TOOLS.items():
        path = shutil.which(tool) or next(
            (str(Path(d) / tool) for d in _TOOL_DIRS if (Path(d) / tool).is_file()), None)
        if path is None:
            missing.append((tool, package))
        else:
            found[tool] = Path(path)
    if missing:
        names = ", ".join(t for t, _ in missing)
        packages = " ".join(sorted({p for _, p in missing}))
        raise ModelError(f"Speaker adaptation needs {names}: apt-get install {packages}.")
    return found


def read_adaptation(model_dir: str | Path) -> dict | None:
    """The ``adaptation.json`` of an adapted model, or None for any other directory."""
    try:
        data = json.loads((Path(model_dir) / MANIFEST).read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None
    return data if isinstance(data, dict) else None


def default_model_dir() -> Path:
    return config.models_dir() / DEFAULT_NAME


class SpeakerAdapter:
    """``fit(takes, out_dir)`` writes a PocketSphinx model adapted to the takes' speaker."""

    def __init__(self, settings: AdaptationSettings = AdaptationSettings()):
        self.settings = settings

    def fit(self, takes: list[EnrollmentTake], out_dir: str | Path, speaker: str = "") -> Path:
        s = self.settings
        out_dir = Path(out_dir)
        if len(takes) < s.min_takes:
            raise ModelError(f"Adaptation needs at least {s.min_takes} recorded sentences; "
                             f"got {len(takes)}.")
        if out_dir.exists() and read_adaptation(out_dir) is None:
            raise ModelError(f"{out_dir} exists and is not an adapted model; choose another "
                             "--out or remove it.")
        audio = [self._checked(take) for take in takes]
        tools = find_tools()
        import pocketsphinx  # lazy: heavy (the decoder's C library)

        base = Path(pocketsphinx.get_model_path("en-us/en-us"))
        dictionary = Path(pocketsphinx.get_model_path("en-us/cmudict-en-us.dict"))
        started = time.monotonic()
        with tempfile.TemporaryDirectory(prefix="kille-adapt-") as tmp:
            work = Path(tmp)
            _write_dictionary(work / "words.dict", dictionary,
                              {w for t in takes for w in t.text.split()})
            _check_listing(takes, audio, work / "words.dict")
            out_dir.parent.mkdir(parents=True, exist_ok=True)
            ids = self._write_takes(work, takes, audio)
            _accumulate(tools, base, work, len(ids))
            staging = Path(tempfile.mkdtemp(prefix=f".{out_dir.name}.", dir=out_dir.parent))
            staging.chmod(0o755)
            try:
                _adapt_into(tools, base, work, staging)
                manifest = {
                    "kind": "kille-voice speaker adaptation", "version": 1,
                    "speaker": speaker, "takes": len(takes), "utterances_used": len(ids),
                    "speech_seconds": round(sum(len(a) for a in audio) / TARGET_RATE, 1),
                    "augment_snr_db": list(s.augment_snr_db), "method": "MAP (sphinxtrain)",
                    "base_model": str(base), "confidence_centre": s.confidence_centre,
                    "word_beam": s.word_beam,
                    "created": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
                    "seconds": round(time.monotonic() - started, 1)}
                (staging / MANIFEST).write_text(json.dumps(manifest, indent=1) + "\n")
                _replace_dir(staging, out_dir)
            except BaseException:
                shutil.rmtree(staging, ignore_errors=True)
                raise
        return out_dir

    def _checked(self, take: EnrollmentTake) -> np.ndarray:
        pcm = read_wav(take.wav)
        if not take.text:
            raise ModelError(f"{take.wav.name} has no sentence to go with it.")
        if is_silent(pcm, min_voiced_s=self.settings.min_voiced_seconds):
            raise AudioError(f"{take.wav.name} holds no speech; record that sentence again.")
        return pcm

    def _write_takes(self, work: Path, takes, audio) -> list[str]:
        rng = np.random.default_rng(self.settings.seed)
        ids, lines = [], []
        for i, (take, pcm) in enumerate(zip(takes, audio)):
            x = pcm.astype(np.float64) / 32768
            versions = [("", x)] + [(f"n{k}", _with_brown_noise(x, snr, rng))
                                    for k, snr in enumerate(self.settings.augment_snr_db)]
            for tag, y in versions:
                name = f"t{i:03d}{tag}"
                write_wav(work / f"{name}.wav", y, TARGET_RATE, bits=16)
                ids.append(name)
                lines.append(f"<s> {take.text} </s> ({name})")
        (work / "ids").write_text("\n".join(ids) + "\n")
        (work / "trans").write_text("\n".join(lines) + "\n")
        return ids


def _accumulate(tools: dict[str, Path], base: Path, work: Path, utterances: int) -> None:
    """Features of every take (sphinx_fe), then the model's statistics along the known
    sentences (bw) in ``work/acc``."""
    _run([tools["pocketsphinx_mdef_convert"], "-text", base / "mdef", work / "mdef.txt"],
         "convert the model definition")
    write_mixture_weights(base / "sendump", work / "mixture_weights")
    _run([tools["sphinx_fe"], "-argfile", base / "feat.params", "-samprate", str(TARGET_RATE),
          "-c", work / "ids", "-di", work, "-do", work, "-ei", "wav", "-eo", "mfc",
          "-mswav", "yes"], "compute features")
    (work / "acc").mkdir()
    # The feature settings are the model's own (feat.params), as PocketSphinx decodes.
    log = _run([tools["bw"], "-hmmdir", base, "-moddeffn", work / "mdef.txt",
                "-mixwfn", work / "mixture_weights", "-ts2cbfn", ".ptm.", "-feat", "1s_c_d_dd",
                "-svspec", "0-12/13-25/26-38", "-cmn", "batch", "-agc", "none",
                "-dictfn", work / "words.dict", "-fdictfn", base / "noisedict",
                "-ctlfn", work / "ids", "-lsnfn", work / "trans", "-cepdir", work,
                "-accumdir", work / "acc"], "align the sentences")
    _check_alignment(log, utterances)


def _adapt_into(tools: dict[str, Path], base: Path, work: Path, staging: Path) -> None:
    """The adapted model's files in ``staging``: MAP means and variances, silence and the
    noise fillers put back to the base model's, everything else copied."""
    for name in _COPIED:
        shutil.copy2(base / name, staging / name)
    _run([tools["map_adapt"], "-moddeffn", work / "mdef.txt", "-ts2cbfn", ".ptm.",
          "-meanfn", base / "means", "-varfn", base / "variances",
          "-mixwfn", work / "mixture_weights", "-tmatfn", base / "transition_matrices",
          "-accumdir", work / "acc", "-mapmeanfn", staging / "means",
          "-mapvarfn", staging / "variances", "-mapmixwfn", work / "mixw.map",
          "-maptmatfn", work / "tmat.map"], "adapt the model")
    silent = _non_speech_codebooks(work / "mdef.txt")
    for name in ("means", "variances"):
        restore_codebooks(base / name, staging / name, silent)


def _with_brown_noise(x: np.ndarray, snr_db: float, rng: np.random.Generator) -> np.ndarray:
    # Brown (1/f^2) noise with the rumble under ~40 Hz taken out: a room's hum and fans, and
    # deliberately not the white and pink noise of the benchmark's fixtures.
    walk = np.cumsum(rng.standard_normal(len(x)))
    noise = walk - np.convolve(walk, np.ones(400) / 400, mode="same")
    noise *= np.sqrt(np.mean(x ** 2) / max(np.mean(noise ** 2), 1e-12) / 10 ** (snr_db / 10))
    y = x + noise
    return y * min(1.0, 0.95 / max(float(np.max(np.abs(y))), 1e-9))


def restore_codebooks(base: Path, adapted: Path, codebooks: list[int]) -> None:
    """Put the base model's Gaussians of ``codebooks`` back into an adapted means or
    variances file (same layout; the trailing checksum is computed anew)."""
    old, new = base.read_bytes(), bytearray(adapted.read_bytes())
    start = new.index(b"endhdr\n") + len(b"endhdr\n")
    if old[:start] != new[:start] or len(old) != len(new):
        raise ModelError(f"{adapted} does not have the layout of {base}.")
    n_mgau, n_feat, n_density = struct.unpack_from("<iii", new, start + 4)
    lengths = struct.unpack_from(f"<{n_feat}i", new, start + 16)
    data = start + 16 + 4 * n_feat + 4          # after the lengths and the float count
    per_codebook = 4 * n_density * sum(lengths)
    for cb in codebooks:
        lo = data + cb * per_codebook
        new[lo:lo + per_codebook] = old[lo:lo + per_codebook]
    if b"chksum0" in new[:start]:
        words = np.frombuffer(bytes(new[start + 4:-4]), "<u4")
        total = 0
        for w in words.tolist():       # sphinxbase's checksum: rotate left 20, add
            total = (((total << 20) | (total >> 12)) + w) & 0xFFFFFFFF
        new[-4:] = struct.pack("<I", total)
    adapted.write_bytes(bytes(new))


def write_mixture_weights(sendump: Path, out: Path) -> None:
    """The mixture weights ``bw`` needs, from the 8-bit ``sendump`` PocketSphinx ships."""
    data = sendump.read_bytes()
    offset, feature_count = 0, 0
    while True:      # length-prefixed header strings, ended by a zero length
        (n,) = struct.unpack_from("<i", data, offset)
        offset += 4
        if n == 0:
            break
        text = data[offset:offset + n].rstrip(b"\0").decode("ascii", "replace")
        if text.startswith("feature_count "):
            feature_count = int(text.split()[1])
        elif text.startswith("cluster_count ") and int(text.split()[1]) != 0:
            raise ModelError(f"{sendump} uses clustered weights, which adaptation cannot read.")
        offset += n
    densities, senones = struct.unpack_from("<ii", data, offset)
    offset += 8
    size = feature_count * densities * senones
    if feature_count < 1 or len(data) < offset + size:
        raise ModelError(f"{sendump} is not a PocketSphinx senone dump.")
    q = np.frombuffer(data, np.uint8, size, offset).reshape(feature_count, densities, senones)
    weights = np.exp(-q.astype(np.float64) * _MIXW_LOG_STEP)
    weights /= weights.sum(axis=1, keepdims=True)
    array = np.ascontiguousarray(weights.transpose(2, 0, 1), dtype="<f4")  # senone, feat, comp
    with open(out, "wb") as f:
        f.write(b"s3\nversion 1.0\nendhdr\n" + struct.pack("<I", 0x11223344))
        f.write(struct.pack("<iiii", senones, feature_count, densities, array.size))
        f.write(array.tobytes())


def _non_speech_codebooks(mdef_text: Path) -> list[int]:
    """PTM codebook numbers of silence and the noise fillers (one codebook per base phone,
    numbered in the model definition's order)."""
    found, index = [], 0
    for line in mdef_text.read_text().splitlines():
        fields = line.split()
        if len(fields) < 7 or line.startswith("#") or fields[1:4] != ["-", "-", "-"]:
            continue
        if fields[0] == "SIL" or fields[0].startswith("+"):
            found.append(index)
        index += 1
    return found


def _write_dictionary(out: Path, dictionary: Path, words: set[str]) -> None:
    """Pronunciations of just the takes' words (bw reads the whole file it is given)."""
    lines, found = [], set()
    with open(dictionary, encoding="utf-8", errors="replace") as f:
        for line in f:
            head = line.split(" ", 1)[0]
            if head.split("(", 1)[0] in words:
                lines.append(line.rstrip("\n"))
                found.add(head.split("(", 1)[0])
    missing = sorted(words - found)
    generated = espeak_pronunciations(missing)
    unknown = [w for w in missing if w not in generated]
    if unknown:
        raise ModelError(f"No pronunciation for {', '.join(unknown)}; install espeak-ng or "
                         "leave those sentences out.")
    lines += [f"{w} {generated[w]}" for w in missing]
    out.write_text("\n".join(sorted(lines)) + "\n")


def _check_listing(takes, audio, dictionary: Path) -> None:
    """Refuse a listing whose sentences are not the ones in the recordings.

    Each take is decoded with a grammar of just the listed sentences: read as listed, the
    take comes out as its own sentence (all 30 of every fixture voice do), while in a
    listing shuffled against its files every take comes out as another one. Adapting on
    such a listing would teach the model wrong sounds, so a quarter wrong refuses it.
    """
    import pocketsphinx  # lazy: heavy (the decoder's C library)

    sentences = sorted({t.text for t in takes})
    if len(sentences) < 2:
        return
    decoder = pocketsphinx.Decoder(samprate=TARGET_RATE, loglevel="FATAL", lm=None,
                                   dict=str(dictionary))
    rules = " | ".join(f"( {s} )" for s in sentences)
    decoder.add_jsgf_string("listing", f"#JSGF V1.0;\ngrammar listing;\n"
                                       f"public <sentence> = {rules};\n")
    decoder.activate_search("listing")
    wrong = []
    for take, pcm in zip(takes, audio):
        decoder.start_utt()
        decoder.process_raw(pcm.tobytes(), full_utt=True)
        decoder.end_utt()
        hyp = decoder.hyp()
        if hyp is None or " ".join(hyp.hypstr.split()) != take.text:
            wrong.append(take.wav.name)
    if len(wrong) * 4 > len(takes):
        raise ModelError(f"{len(wrong)} of {len(takes)} recordings do not sound like the "
                         f"sentence listed for them (first: {wrong[0]}); check prompts.tsv.")


def _check_alignment(log: str, utterances: int) -> None:
    # bw skips ("ignored") a take whose words cannot be laid along its audio and goes on;
    # with the right sentences none is skipped on the fixtures. More than one in ten
    # skipped leaves too little of the speech to adapt on.
    failed = len(re.findall(r"^ERROR: .* ignored$", log, re.MULTILINE))
    if failed * 10 > utterances:
        raise ModelError(f"{failed} of {utterances} recordings could not be matched to their "
                         "sentences; check that each file holds the sentence listed for it.")


def _run(argv: list, what: str) -> str:
    argv = [str(a) for a in argv]
    try:
        done = subprocess.run(argv, capture_output=True, text=True, timeout=900)
    except (OSError, subprocess.SubprocessError) as exc:
        raise ModelError(f"Adaptation could not {what}: {Path(argv[0]).name} failed ({exc}).")
    if done.returncode != 0:
        last = next((line for line in reversed(done.stderr.splitlines())
                     if "ERROR" in line or "FATAL" in line), done.stderr.strip()[-200:])
        raise ModelError(f"Adaptation could not {what}: {Path(argv[0]).name} said "
                         f"{last.strip() or 'nothing'} (exit {done.returncode}).")
    return done.stdout + done.stderr


def _replace_dir(new: Path, target: Path) -> None:
    """Put ``new`` at ``target`` in one rename; an older adapted model is removed after."""
    old = None
    if target.exists():
        old = target.with_name(f".{target.name}.old-{os.getpid()}")
        os.replace(target, old)
    os.replace(new, target)
    if old is not None:
        shutil.rmtree(old, ignore_errors=True)
