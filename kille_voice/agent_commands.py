"""``kille-voice run`` (the live agent) and ``kille-voice bench turn``."""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from kille_voice.config_commands import add_settings_arguments
from kille_voice.errors import KilleError


RUN_EPILOG = """\
The rendered camera (--camera synthetic, or auto without a Kinect or webcam) is driven
with camera commands: lines that start with a colon change the scene and are never said
to the agent. Type them in the terminal, or use the live page's camera buttons.
  :put NAME [left|right]   put a catalogue object in view   (:put cup, :put book left)
  :take NAME               take it away                      (:take cup)
  :move NAME left|right|nearer|farther [N]   N steps of 60 mm (:move cup left)
  :turn NAME DEGREES       turn it, e.g. to present it by hand (:turn book 30)
  :clear                   empty the view
  :list                    what is in view, and the catalogue
  :help                    this list
Asked for by name, a camera, engine, port or speaker is what you get, or one sentence and
exit status 2; auto (the default) falls back and says so.
"""


def _port(value: str) -> int | None:
    if value.strip().lower() == "auto":
        return None
    try:
        return int(value)
    except ValueError:
        raise argparse.ArgumentTypeError("the port must be a number or auto") from None


def register(groups) -> None:
    run = groups.root.add_parser(
        "run", help="the live agent: camera, microphone (or typing), spoken replies, live view",
        description="Start the camera, the recogniser and the speech output and talk to the "
                    "agent: push-to-talk (hold or tap space) or voice activity, and typing at "
                    "any moment. Without microphone, Kinect or speakers it says so and falls "
                    "back. When standard input is not a terminal and ends before anything "
                    "is said, it runs a short demo (scratch database) and exits.",
        epilog=RUN_EPILOG, formatter_class=argparse.RawDescriptionHelpFormatter)
    run.add_argument("--camera", metavar="SOURCE",
                     help="auto | kinect | webcam | recorded:PATH | synthetic | rosbag:FILE "
                          "(default auto: kinect, else webcam, else the rendered scene)")
    run.add_argument("--engine", choices=("auto", "vosk", "sphinx"), default="auto",
                     help="speech recogniser (default: Vosk if an English model is installed, "
                          "else PocketSphinx)")
    run.add_argument("--db", metavar="PATH", help="knowledge database")
    run.add_argument("--speak", metavar="auto|speakers|print|wav:DIR", default="auto",
                     help="where replies go: auto (speakers if there are any, else printed), "
                          "speakers (or exit 2), print, wav:DIR (one WAV file per reply)")
    run.add_argument("--no-speech", action="store_true", help="same as --speak print")
    run.add_argument("--listen", choices=("auto", "vad", "ptt"), default="auto",
                     help="ptt: push-to-talk with the space key; vad: voice activity "
                          "(default: ptt on a terminal, else vad)")
    run.add_argument("--port", type=_port, default=None, metavar="N|auto",
                     help="live view port on 127.0.0.1: N exactly (exit 2 if taken), 0 any "
                          "free port, auto (default) 8765 or else any free port, said")
    run.add_argument("--no-web", action="store_true", help="do not start the live view")
    run.add_argument("--demo", choices=("auto", "always", "never"), default="auto",
                     help="the scripted demo on a scratch database: when standard input is "
                          "not a terminal and ends unused (auto), now (always), or never")
    add_settings_arguments(run)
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
    from kille_voice.live.session import LiveSession, RunSettings  # lazy: heavy (cv2)

    try:
        settings = RunSettings(camera=args.camera, engine=args.engine,
                               db=Path(args.db) if args.db else None, speech=not args.no_speech,
                               speak=args.speak,
                               listen=args.listen, web=not args.no_web, port=args.port,
                               demo=args.demo)
    except ValueError as exc:
        raise KilleError(f"{exc}.") from None
    if args.camera and args.camera.strip().lower() != "auto":
        from kille_voice.sources import open_source  # lazy: heavy (numpy)

        open_source(args.camera)          # a bad spec is one sentence now, not in a thread
    from kille_voice.settings import load_settings  # lazy: heavy (cv2, scipy)

    stages, _ = load_settings(args.config, args.overrides)
    return LiveSession(settings, stages=stages).run()


def _bench_turn(args: argparse.Namespace) -> int:
    from kille_voice.bench.turn import (  # lazy: heavy (cv2)
        TurnBenchSettings, format_report, run_turn_bench)

    try:
        settings = TurnBenchSettings(objects=args.objects, turns=args.turns, engine=args.engine,
                                     wav=args.wav)
    except ValueError as exc:
        raise KilleError(f"{exc}.") from None
    report = run_turn_bench(settings)
    print(json.dumps(report, indent=2) if args.json else format_report(report))
    return 0
