"""The one entry point: ``kille-voice COMMAND ...``.

Each package registers its own sub-commands (``register(groups)`` in its ``commands``
module), so this file only wires them. Registration imports nothing heavy; handlers import
what they need when they run, which keeps ``kille-voice --help`` fast.
"""

from __future__ import annotations

import argparse
import importlib
import os
import sys
from dataclasses import dataclass

from kille_voice import __version__
from kille_voice.errors import KilleError
from kille_voice.language.names import terminal_text

COMMAND_MODULES = (
    "kille_voice.perception.commands",   # learn, recognize, scene, bench recognition
    "kille_voice.knowledge.commands",    # knowledge ...
    "kille_voice.asr.commands",          # transcribe, models, bench asr
    "kille_voice.dialogue.commands",     # chat
    "kille_voice.eval.relation_commands",  # eval relations, eval agreement
    "kille_voice.eval.commands",         # eval objects, eval report
    "kille_voice.agent_commands",        # run, bench turn
    "kille_voice.bench.commands",        # bench soak
    "kille_voice.config_commands",       # config show
)


@dataclass(frozen=True)
class CommandGroups:
    """Where a package adds its sub-commands: top level, or under ``bench`` / ``eval``."""

    root: argparse._SubParsersAction
    bench: argparse._SubParsersAction
    eval: argparse._SubParsersAction


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="kille-voice",
        description="Teach a computer objects and spatial relations by showing and talking.")
    parser.add_argument("--version", action="version", version=f"kille-voice {__version__}")
    root = parser.add_subparsers(dest="command", metavar="COMMAND")
    bench = root.add_parser("bench", help="benchmarks (numbers, not tests)")
    bench_sub = bench.add_subparsers(dest="bench_command", metavar="BENCHMARK")
    evaluate = root.add_parser("eval", help="the thesis's evaluation protocols")
    eval_sub = evaluate.add_subparsers(dest="eval_command", metavar="EVALUATION")
    groups = CommandGroups(root=root, bench=bench_sub, eval=eval_sub)
    for name in COMMAND_MODULES:
        importlib.import_module(name).register(groups)
    return parser


def _not_text(argv: list[str]) -> int | None:
    """Index of the first argument that is not valid UTF-8 text, or None.

    Python hands undecodable bytes of argv over as lone surrogates ("caf\\udce9" for the
    Latin-1 "caf\\xe9"); a name or path made of them cannot be stored, printed or compared,
    so such an argument is refused up front rather than wherever it first breaks.
    """
    for i, arg in enumerate(argv):
        # A NUL cannot come from a shell (argv are C strings) but can from a caller of main().
        if "\x00" in arg or any("\ud800" <= ch <= "\udfff" for ch in arg):
            return i
    return None


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else list(argv)
    bad = _not_text(argv)
    if bad is not None:
        print(f"kille-voice: argument {bad + 1} ({terminal_text(argv[bad])[:80]}) is not valid "
              "UTF-8 text; names and paths must be UTF-8 without NUL characters.",
              file=sys.stderr)
        return 2
    parser = build_parser()
    args = parser.parse_args(argv)
    handler = getattr(args, "func", None)
    if handler is None:
        # "kille-voice", "kille-voice bench": show what can be run.
        sub = {"bench": "bench", "eval": "eval"}.get(args.command or "")
        if sub:
            parser.parse_args([sub, "--help"])
        parser.print_help()
        return 2
    try:
        return int(handler(args) or 0)
    except KilleError as exc:
        # The one place every refusal is printed: escaped, so a name or path quoted in the
        # sentence cannot colour or reorder the terminal.
        print(f"kille-voice: {terminal_text(exc)}", file=sys.stderr)
        return 2
    except RecursionError:
        # Last resort for input nested deeper than any reader expected: still one sentence.
        print("kille-voice: the input is nested too deeply to read.", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("kille-voice: interrupted.", file=sys.stderr)
        return 130
    except BrokenPipeError:
        # The reader went away (``kille-voice ... | head``): stop quietly, as cat does.
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
        return 1


if __name__ == "__main__":
    sys.exit(main())
