"""Speech commands: ``transcribe``, ``models list|download|verify|prompts|adapt``,
``bench asr``."""

from __future__ import annotations

import json
import sys
import time
from pathlib import Path

from kille_voice.asr.adapt import (SpeakerAdapter, default_model_dir, find_tools, load_prompts,
                                   prompt_listing, read_enrollment)
from kille_voice.asr.engine import NO_SPEECH, SILENCE
from kille_voice.asr.enroll import record_enrollment
from kille_voice.asr.factory import find_vosk_model, open_engine
from kille_voice.asr.models import (DEFAULT_MODEL, MODEL_SITE, download_model, installed_models,
                                    verify_model)
from kille_voice.audio.capture import Microphone, find_input_device
from kille_voice.audio.wavio import NOTHING_HEARD, read_wav
from kille_voice.bench.asr import format_report, run_asr_bench
from kille_voice.errors import AudioError, KilleError, ModelError
from kille_voice.language.grammar import Grammar


def register(groups) -> None:
    p = groups.root.add_parser("transcribe", help="recognise WAV files (one line per file)")
    p.add_argument("wavs", nargs="+", metavar="WAV")
    p.add_argument("--engine", choices=("auto", "vosk", "sphinx"), default="auto")
    p.add_argument("--grammar", metavar="FILE", help="JSGF grammar (default grammars/kille.jsgf)")
    p.add_argument("--free", action="store_true",
                   help="free vocabulary: no grammar, any English words")
    p.add_argument("--vosk-model", metavar="DIR", help="an unpacked Vosk model")
    p.add_argument("--acoustic-model", metavar="DIR",
                   help="PocketSphinx model from `models adapt` (default models/sphinx-adapted "
                        "when present; 'bundled' for pocketsphinx's own)")
    p.add_argument("--json", action="store_true", help="one JSON object per file")
    p.set_defaults(func=transcribe_command)

    m = groups.root.add_parser("models", help="speech models: list, download, verify")
    msub = m.add_subparsers(dest="models_command", metavar="ACTION", required=True)
    ml = msub.add_parser("list", help="installed speech models")
    ml.set_defaults(func=models_list_command)
    md = msub.add_parser("download", help="download a Vosk model into models/")
    md.add_argument("name", nargs="?", default=DEFAULT_MODEL)
    md.add_argument("--dest", metavar="DIR", help="where to unpack (default models/)")
    md.add_argument("--site", default=None, help="model site (default the official Vosk site)")
    md.set_defaults(func=models_download_command)
    mv = msub.add_parser("verify", help="check a Vosk model directory's layout")
    mv.add_argument("path", nargs="?", metavar="DIR",
                    help="model directory (default: the model open_engine would use)")
    mv.set_defaults(func=models_verify_command)
    mp = msub.add_parser("prompts", help="the sentences to read for `models adapt` "
                                         "(a prompts.tsv to record them elsewhere)")
    mp.set_defaults(func=models_prompts_command)
    ma = msub.add_parser("adapt", help="adapt PocketSphinx to your voice from sentences you read")
    source = ma.add_mutually_exclusive_group(required=True)
    source.add_argument("--audio", metavar="DIR",
                        help="recordings listed in DIR/prompts.tsv (file, tab, sentence)")
    source.add_argument("--record", action="store_true",
                        help="read the sentences of `models prompts` into the microphone")
    ma.add_argument("--out", metavar="DIR",
                    help="the adapted model (default models/sphinx-adapted, which the agent "
                         "then uses by itself)")
    ma.add_argument("--speaker", default="", help="whose voice it is, for the record")
    ma.add_argument("--device", default=None, help="input device for --record")
    ma.set_defaults(func=models_adapt_command)

    b = groups.bench.add_parser("asr", help="recognition and rejection over audio_fixtures/")
    b.add_argument("--json", action="store_true")
    b.add_argument("--fixtures", metavar="DIR", help="fixture directory with manifest.json")
    b.add_argument("--engines", default="sphinx,sphinx-adapted,sphinx-plain,vosk",
                   help="comma-separated: sphinx, sphinx-adapted, sphinx-plain, vosk")
    b.add_argument("--vosk-model", metavar="DIR")
    b.set_defaults(func=bench_asr_command)


def _load_grammar(args):
    if args.free:
        return None
    return Grammar.load(args.grammar) if args.grammar else Grammar.load()


def transcribe_command(args) -> int:
    grammar = _load_grammar(args)
    failures = 0
    with open_engine(args.engine, grammar, vosk_model=args.vosk_model,
                     acoustic_model=args.acoustic_model) as engine:
        print(f"kille-voice: {engine.describe()}", file=sys.stderr)
        for name in args.wavs:
            record = {"file": name, "text": "", "confidence": 0.0, "engine": engine.name,
                      "seconds": 0.0}
            problem = None
            try:
                pcm = read_wav(name)
                t0 = time.perf_counter()
                utterance = engine.transcribe(pcm)
                record.update(text=utterance.text, confidence=round(utterance.confidence, 4),
                              seconds=round(utterance.seconds, 3),
                              decode_seconds=round(time.perf_counter() - t0, 3))
                if utterance.text:
                    record["unsure"] = bool(getattr(utterance, "unsure", False))
                    record["new_names"] = dict(getattr(utterance, "new_names", {}) or {})
                else:
                    problem = {SILENCE: NOTHING_HEARD,
                               NO_SPEECH: "that sounds like noise, not speech."}.get(
                        engine.last_rejection, "what was said is not a sentence of the grammar.")
                    record["rejected"] = engine.last_rejection
                    # The sentence the gate refused, and why: a user can see how close it was.
                    record["candidate"] = getattr(engine, "last_candidate", "") or ""
                    record["scores"] = {k: (round(v, 4) if isinstance(v, float) else v)
                                        for k, v in dict(getattr(engine, "last_scores", {})
                                                         or {}).items()}
            except KilleError as exc:
                failures += 1
                problem = str(exc)
                record["error"] = problem
            if args.json:
                print(json.dumps(record, ensure_ascii=False), flush=True)
            else:
                print(record["text"], flush=True)
            if problem and not args.json:
                print(f"kille-voice: {name}: {problem}", file=sys.stderr)
    return 2 if failures else 0


def models_list_command(args) -> int:
    try:
        chosen = find_vosk_model()
    except KilleError:
        chosen = None
    found = installed_models()
    for where, path in found:
        mark = "  (used by --engine auto)" if chosen is not None and path == chosen else ""
        print(f"{where:13s} {path}{mark}")
    if chosen is None:
        print("No English Vosk model is installed, so --engine auto uses PocketSphinx; "
              "`kille-voice models download` fetches one.")
    return 0


def models_download_command(args) -> int:
    path = download_model(args.name, dest=args.dest, site=args.site or MODEL_SITE)
    for line in verify_model(path).lines():
        print(line)
    return 0


def models_verify_command(args) -> int:
    path = Path(args.path) if args.path else find_vosk_model()
    if path is None:
        raise ModelError("No Vosk model is installed to verify; give its directory, e.g. "
                         "`kille-voice models verify models/vosk-model-small-en-us-0.15`.")
    report = verify_model(path)
    for line in report.lines():
        print(line)
    if not report.ok:
        print("Get a complete model with `kille-voice models download`.", file=sys.stderr)
        return 1
    return 0


def models_prompts_command(args) -> int:
    print(prompt_listing(load_prompts()), end="")
    return 0


def models_adapt_command(args) -> int:
    find_tools()            # before anyone reads thirty sentences for nothing
    out = Path(args.out) if args.out else default_model_dir()
    if args.record:
        takes = _record(args, out)
    else:
        takes = read_enrollment(args.audio)
    started = time.monotonic()
    model = SpeakerAdapter().fit(takes, out, speaker=args.speaker)
    print(f"Adapted PocketSphinx to {args.speaker or 'this voice'} from {len(takes)} sentences "
          f"in {time.monotonic() - started:.0f} s: {model}")
    if args.out is None:
        print("The agent uses it from now on; --acoustic-model bundled (or "
              "KILLE_SPHINX_MODEL=bundled) goes back to the bundled model.")
    else:
        print(f"Use it with --acoustic-model {model} or KILLE_SPHINX_MODEL={model}.")
    return 0


def _record(args, out: Path):
    try:
        find_input_device(args.device)
    except AudioError:
        raise AudioError("Recording needs a microphone and none was found; record the "
                         "sentences of `kille-voice models prompts` elsewhere and pass "
                         "--audio DIR.") from None
    takes_dir = out.with_name(out.name + "-recordings")
    with Microphone(args.device) as mic:
        print("Read each sentence when it appears, then pause; press Ctrl-C to stop.")
        return record_enrollment(load_prompts(), mic, mic.rate, takes_dir)


def bench_asr_command(args) -> int:
    engines = tuple(e.strip() for e in args.engines.split(",") if e.strip())
    report = run_asr_bench(engines, Path(args.fixtures) if args.fixtures else None,
                           vosk_model=args.vosk_model)
    print(json.dumps(report, indent=1) if args.json else format_report(report))
    return 0
