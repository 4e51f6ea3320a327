"""Chat scripts: a tutoring session as a plain-text file, one command a line.

    # comments start with '#'
    show PREFIX...      present a scene: frame prefixes or directories of frames
    show nothing        empty the view
    say TEXT            a typed turn
    hear FILE.wav       a spoken turn through the speech engine

Paths are taken relative to the current directory, with $VARIABLES and ~ expanded.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path
from typing import Iterable, Iterator

from kille_voice.errors import KilleError
from kille_voice.frames import DEPTH_SUFFIX, MAX_FRAMES, RGB_SUFFIX, frame_prefixes, read_frame

COMMANDS = ("show", "say", "hear")


@dataclass(frozen=True)
class ScriptLine:
    """One command of a script, with where it came from (for error messages)."""

    command: str            # "show", "say" or "hear"
    argument: str           # the rest of the line
    source: str
    line: int

    @property
    def where(self) -> str:
        return f"{self.source}:{self.line}"

    def paths(self) -> list[Path]:
        """The paths of a show or hear line, variables expanded."""
        return [Path(os.path.expanduser(os.path.expandvars(p))) for p in self.argument.split()]


def parse_line(text: str, source: str = "<stdin>", line: int = 1,
               default: str | None = None) -> ScriptLine | None:
    """One line as a command; None for blank and comment lines.

    ``default`` is the command for a line that starts with none of them (interactive
    sessions take plain text as ``say``); without it such a line is an error.
    """
    # A BOM (Windows editors write one) is not part of the first command (issue 16).
    stripped = text.lstrip("\ufeff").strip()
    if not stripped or stripped.startswith("#"):
        return None
    word, _, rest = stripped.partition(" ")
    if word.lower() in COMMANDS:
        command, argument = word.lower(), rest.strip()
    elif default is not None:
        command, argument = default, stripped
    else:
        raise KilleError(f"{source}:{line}: unknown command {word!r}; "
                         "a line is 'show PREFIX...', 'say TEXT', 'hear FILE.wav' or a # comment.")
    if not argument and command != "say":
        raise KilleError(f"{source}:{line}: '{command}' needs "
                         f"{'a frame prefix or nothing' if command == 'show' else 'a WAV file'}.")
    return ScriptLine(command, argument, source, line)


def parse_script(lines: Iterable[str], source: str) -> Iterator[ScriptLine]:
    for number, text in enumerate(lines, start=1):
        parsed = parse_line(text, source, number)
        if parsed is not None:
            yield parsed


def read_script(path: str | Path) -> list[ScriptLine]:
    """Every command of a script file; a bad line is an error naming file and line."""
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8-sig")
    except FileNotFoundError:
        raise KilleError(f"There is no chat script at {path}.") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise KilleError(f"Cannot read the chat script {path} ({exc}).") from None
    return list(parse_script(text.splitlines(), str(path)))


def check_files(lines: Iterable[ScriptLine]) -> None:
    """Refuse a script whose ``show`` or ``hear`` files are missing, before any line runs.

    Without this a script stopped at its first missing file after the lines before it had
    already been stored (issue 12 C), so a typo in line 3 left lines 1-2 in the store.
    Every frame of a ``show`` line is also read once (and dropped) so a frame that exists
    but cannot be used is refused here too, before the database is opened or created
    (issue 16: a refused frame left a new k.sqlite3 behind). WAV files are only checked
    to exist: reading them is the speech engine's business, and a bad one changes
    nothing at its own line.
    """
    for line in lines:
        try:
            _check_line_files(line)
        except OSError as exc:           # a path too long for the file system, say
            raise KilleError(f"{line.where}: cannot use that path ({exc.strerror or exc}). "
                             "Nothing was run.") from None


def _check_line_files(line: ScriptLine) -> None:
    if line.command == "show" and line.argument.strip().lower() != "nothing":
        prefixes: list[Path] = []
        try:
            for path in line.paths():
                prefixes.extend(frame_prefixes(path))
                if len(prefixes) > MAX_FRAMES:
                    raise KilleError(f"that is more than {MAX_FRAMES} frames at once; show "
                                     f"at most {MAX_FRAMES}.")
            for prefix in prefixes:
                for suffix in (RGB_SUFFIX, DEPTH_SUFFIX):
                    if not Path(f"{prefix}{suffix}").is_file():
                        raise KilleError(f"there is no {prefix}{suffix}.")
            for prefix in prefixes:
                read_frame(prefix)           # read and dropped: one frame in memory at a time
        except (KilleError, ValueError) as exc:
            raise KilleError(f"{line.where}: {exc} Nothing was run.") from None
    elif line.command == "hear":
        paths = line.paths()
        if len(paths) != 1:
            raise KilleError(f"{line.where}: 'hear' takes exactly one WAV file. "
                             "Nothing was run.")
        if not paths[0].is_file():
            raise KilleError(f"{line.where}: there is no WAV file at {paths[0]}. "
                             "Nothing was run.")
