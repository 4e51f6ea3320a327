"""``kille-voice run`` (the live agent) and ``kille-voice bench turn``."""

from __future__ import annotations

import argparse


def register(groups) -> None:
    run = groups.root.add_parser(
        "run", help="the live agent: camera, microphone (or typing), spoken replies, live view",
        description="Start the camera, the recogniser and the speech output and talk to the "
                    "agent: push-to-talk (hold or tap space) or voice activity, and typing at "
                    "any moment. Without microphone, Kinect or speakers it says so and falls "
                    "back; with nobody typing it runs a short demo and exits.")
    run.add_argument("--camera", metavar="SOURCE",
                     help="kinect | webcam | recorded:PATH | synthetic | rosbag:FILE "
                          "(default: the best one found)")
    run.add_argument("--engine", choices=("auto", "vosk", "sphinx"), default="auto",
                     help="speech recogniser (default: Vosk if an English model is installed, "
                          "else PocketSphinx)")
    run.add_argument("--db", metavar="PATH", help="knowledge database")
    run.add_argument("--no-speech", action="store_true", help="print replies, do not speak them")
    run.add_argument("--listen", choices=("auto", "vad", "ptt"), default="auto",
                     help="ptt: push-to-talk with the space key; vad: voice activity "
                          "(default: ptt on a terminal, else vad)")
    run.add_argument("--port", type=int, default=8765,
                     help="live view port on 127.0.0.1 (0: any free port; default 8765)")
    run.add_argument("--no-web", action="store_true", help="do not start the live view")
    run.add_argument("--demo", choices=("auto", "always", "never"), default="auto",
                     help="the scripted demo: when nobody types (auto), now (always), or never")
    run.set_defaults(func=_run)

    turn = groups.bench.add_parser(
        "turn", help="end of speech to reply text, with 100 learned objects",
        description="Time spoken turns from the end of speech to the reply text: a WAV "
                    "fixture through the recogniser, parser and dialogue, with a rendered "
                    "scene in view and 100 learned objects; prints median and p95 ms.")
    turn.add_argument("--json", action="store_true", help="one JSON object")
    turn.add_argument("--objects", type=int, default=100, help="learned objects (default 100)")
    turn.add_argument("--turns", type=int, default=30, help="timed turns (default 30)")
    turn.add_argument("--engine", choices=("auto", "vosk", "sphinx"), default="auto")
    turn.add_argument("--wav", metavar="FILE", help="the spoken turn (default: the "
                      "'what is this' fixture of audio_fixtures/)")
    turn.set_defaults(func=_bench_turn)


def _run(args: argparse.Namespace) -> int:
    from pathlib import Path

    from kille_voice.live import LiveSession, RunSettings

    from kille_voice.errors import KilleError

    try:
        settings = RunSettings(camera=args.camera, engine=args.engine,
                               db=Path(args.db) if args.db else None, speech=not args.no_speech,
                               listen=args.listen, web=not args.no_web, port=args.port,
                               demo=args.demo)
    except ValueError as exc:
        raise KilleError(f"{exc}.") from None
    if args.camera:
        from kille_voice.sources import open_source

        open_source(args.camera)          # a bad spec is one sentence now, not in a thread
    return LiveSession(settings).run()


def _bench_turn(args: argparse.Namespace) -> int:
    import json

    from kille_voice.bench.turn import TurnBenchSettings, format_report, run_turn_bench

    from kille_voice.errors import KilleError

    try:
        settings = TurnBenchSettings(objects=args.objects, turns=args.turns, engine=args.engine,
                                     wav=args.wav)
    except ValueError as exc:
        raise KilleError(f"{exc}.") from None
    report = run_turn_bench(settings)
    print(json.dumps(report, indent=2) if args.json else format_report(report))
    return 0
