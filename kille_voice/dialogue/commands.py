"""``kille-voice chat``: a typed (or scripted) conversation with the agent."""

from __future__ import annotations

import json
import sys
from typing import TextIO

from kille_voice.config_commands import add_settings_arguments
from kille_voice.dialogue.script import check_files, parse_line, read_script
from kille_voice.errors import KilleError
from kille_voice.frames import read_many
from kille_voice.language.names import terminal_text


def register(groups) -> None:
    p = groups.root.add_parser(
        "chat", help="talk to the agent by typing, or play a chat script",
        description="A typed conversation (the fallback to push-to-talk). With --script, a "
                    "plain-text file is played: 'show PREFIX...' / 'show nothing' present a "
                    "scene, 'say TEXT' is a typed turn, 'hear FILE.wav' a spoken one, '#' a "
                    "comment. Interactive lines are typed turns unless they start with "
                    "show, say or hear.")
    p.add_argument("--camera", metavar="SOURCE",
                   help="camera source read before every turn: kinect, webcam, "
                        "recorded:PATH or synthetic (default: scenes only from 'show')")
    p.add_argument("--db", metavar="PATH", help="knowledge database (default: KILLE_DB or "
                                                "the user's data directory)")
    p.add_argument("--script", metavar="FILE", help="play this chat script instead of stdin")
    p.add_argument("--json", action="store_true",
                   help="one JSON object a line per turn instead of U:/S: lines")
    p.add_argument("--engine", default="auto", choices=("auto", "vosk", "sphinx"),
                   help="speech engine for 'hear' lines (default: auto)")
    add_settings_arguments(p)
    p.set_defaults(func=run_chat)


class _Transcript:
    """Writes turns as 'U: ...' / 'S: ...' lines or as JSON objects."""

    def __init__(self, out: TextIO, as_json: bool, echo_user: bool = True) -> None:
        self.out, self.as_json, self.echo_user = out, as_json, echo_user

        self.written = 0

    def catch_up(self, history) -> None:
        """Write every turn of ``history`` not written yet, in order."""
        from kille_voice.agent import UserTurn, system_turn_dict  # lazy: heavy (SciPy)

        for turn in history[self.written:]:
            if isinstance(turn, UserTurn):
                if self.as_json:
                    self._line(json.dumps(turn.to_dict()))
                elif self.echo_user:
                    self._line(f"U: {turn.utterance.text or '(nothing heard)'}")
            else:
                self._line(json.dumps(system_turn_dict(turn)) if self.as_json
                           else f"S: {turn.text}")
        self.written = len(history)

    def _line(self, text: str) -> None:
        # A name typed with an escape sequence must not colour (or clear) the terminal.
        print(terminal_text(text), file=self.out, flush=True)


def run_chat(args) -> int:
    from kille_voice.agent import Agent  # lazy: heavy (SciPy)
    from kille_voice.settings import load_settings  # lazy: heavy (SciPy: every stage)

    script = read_script(args.script) if args.script else None
    if script is not None:
        check_files(script)       # before the store is opened: a refused script changes nothing
    interactive_tty = script is None and sys.stdin.isatty()
    transcript = _Transcript(sys.stdout, args.json, echo_user=not interactive_tty)
    stages, _ = load_settings(args.config, args.overrides)
    with Agent.open(args.db, camera=args.camera, engine_kind=args.engine,
                    stages=stages) as agent:
        agent.greet()
        transcript.catch_up(agent.history)
        lines = script if script is not None else _stdin_lines(interactive_tty)
        scripted_scene = False
        for line in lines:
            try:
                if isinstance(line, tuple):          # (number, text) typed on stdin
                    line = parse_line(line[1], "<stdin>", line[0], default="say")
                    if line is None:
                        continue
                if line.command == "show":
                    scripted_scene = True
                    _show(agent, line)
                    continue
                if args.camera and not scripted_scene:
                    agent.look()
                _turn(agent, line)
            except KilleError as exc:
                if script is not None:
                    raise                            # a script stops at its first bad line
                print(f"kille-voice: {exc}", file=sys.stderr, flush=True)
            finally:
                transcript.catch_up(agent.history)
            if agent.finished:
                break
    return 0


def _stdin_lines(prompt: bool):
    number = 0
    while True:
        if prompt:
            print("> ", end="", file=sys.stderr, flush=True)
        text = sys.stdin.readline()
        if not text:
            return
        number += 1
        yield (number, text)


def _show(agent, line):
    if line.argument.strip().lower() == "nothing":
        agent.show_nothing()
        return []
    try:
        # Every prefix is listed (and their number bounded) before any frame is decoded.
        return agent.show(read_many(line.paths()))
    except KilleError as exc:
        raise KilleError(f"{line.where}: {exc}") from None


def _turn(agent, line):
    if line.command == "say":
        return agent.handle_text(line.argument)
    try:
        (path,) = line.paths()
    except ValueError:
        raise KilleError(f"{line.where}: 'hear' takes exactly one WAV file.") from None
    try:
        return agent.handle_wav(path)
    except KilleError as exc:
        raise KilleError(f"{line.where}: {exc}") from None
