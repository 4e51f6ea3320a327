"""Hostile inputs through the real command line: each must be refused (or answered) cleanly.

Every case of issue 16 is built on disk and run as ``python -m kille_voice ...`` in its own
process, which is timed and whose peak resident memory is read from the kernel
(``os.wait4``'s ``ru_maxrss``). A case is *clean* when the process exits with the expected
status (2 for a refusal), its stderr holds one sentence and no traceback, and it left no new
file behind. The idle process (``knowledge list`` on a missing database: every command
module imported, nothing read) is measured the same way, so figures are "above idle".

The cases are built here once and used both by ``kille-voice bench hostile`` and by
tests/test_hostile_limits.py, so the README's figures and the tests try the same inputs.
"""

from __future__ import annotations

import base64
import gzip
import json
import os
import struct
import subprocess
import sys
import time
import zlib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable

import numpy as np

from kille_voice.frames import write_frame
from kille_voice.sources.synthetic import SceneObject, render_scene

MIB = 1 << 20


@dataclass(frozen=True)
class Case:
    """One hostile input: ``build(folder)`` writes it and returns the argv to run there."""

    name: str
    issue_item: str
    build: Callable[[Path], list]
    expect_rc: int = 2
    heavy: bool = False           # builds a gigabyte-sized input (skipped by --quick)


@dataclass
class Outcome:
    name: str
    issue_item: str
    rc: int
    seconds: float
    peak_rss_mb: float
    stderr: str
    new_files: list[str] = field(default_factory=list)
    expected_rc: bool = False
    no_traceback: bool = False
    one_sentence: bool = False

    @property
    def clean(self) -> bool:
        """The expected status, no traceback, one sentence, and nothing left behind."""
        return self.expected_rc and self.no_traceback and self.one_sentence and \
            not (self.rc != 0 and self.new_files)

    def to_dict(self, idle_mb: float) -> dict:
        return {"name": self.name, "issue_item": self.issue_item, "rc": self.rc,
                "seconds": round(self.seconds, 2), "peak_rss_mb": round(self.peak_rss_mb, 1),
                "above_idle_mb": round(self.peak_rss_mb - idle_mb, 1), "clean": self.clean,
                "new_files": self.new_files[:5], "message": self.stderr.strip()[-300:]}


# The child records its own peak (VmHWM: the high-water mark of this address space, reset
# by exec) when it exits. Tried and dropped: ru_maxrss from os.wait4, which on Linux keeps
# the high-water mark across fork + exec and so reported the *parent's* size for every case.
_PEAK_WRAPPER = """
import atexit, os, sys
def _peak():
    with open("/proc/self/status") as status:
        kb = next(line.split()[1] for line in status if line.startswith("VmHWM:"))
    with open(os.environ["KILLE_PEAK_FILE"], "w") as out:
        out.write(kb)
atexit.register(_peak)
from kille_voice.cli import main
sys.exit(main(sys.argv[1:]))
"""


def run_cli(argv: list, cwd: Path, timeout_s: float = 120.0) -> tuple[int, float, float, str]:
    """(exit status, seconds, peak RSS in MiB, stderr) of the command line ``kille-voice ARGV``
    run in ``cwd`` in its own process (bytes arguments are passed as they are)."""
    import tempfile

    with tempfile.TemporaryDirectory(prefix="kille-peak-") as scratch:
        peak_file = Path(scratch) / "peak"
        env = dict(os.environ, PYTHONDONTWRITEBYTECODE="1", KILLE_PEAK_FILE=str(peak_file))
        env.pop("KILLE_DB", None)
        args = [os.fsencode(sys.executable), b"-c", _PEAK_WRAPPER.encode()] + [
            a if isinstance(a, bytes) else os.fsencode(str(a)) for a in argv]
        t0 = time.monotonic()
        try:
            done = subprocess.run(args, cwd=cwd, env=env, stdin=subprocess.DEVNULL,
                                  stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
                                  timeout=timeout_s)
            rc, err = done.returncode, done.stderr
        except subprocess.TimeoutExpired as timed_out:
            rc, err = -9, (timed_out.stderr or b"") + b"\n(timed out)"
        seconds = time.monotonic() - t0
        try:
            peak = int(peak_file.read_text()) / 1024.0
        except (OSError, ValueError):
            peak = float("nan")         # killed before exiting normally
    return rc, seconds, peak, err.decode("utf-8", "replace")


# -- building the inputs ---------------------------------------------------------------------

def _features_doc(n: int = 20, width: int = 128, seed: int = 0) -> dict:
    rng = np.random.default_rng(seed)

    def b64(array) -> str:
        return base64.b64encode(np.asarray(array, "<f4").tobytes()).decode("ascii")

    return {"keypoints": n, "width": width, "points": b64(rng.uniform(0, 640, (n, 2))),
            "points_mm": b64(rng.normal(0, 100, (n, 3))),
            "descriptors": b64(rng.uniform(0, 255, (n, width))), "view": {}, "created": 1.0}


def _bundle(objects: list, relations: list | None = None, **extra) -> dict:
    return {"format": "kille-voice-knowledge", "version": 1, "exported": 1.0, **extra,
            "objects": objects, "relation_samples": relations or []}


def _write_json(path: Path, document) -> Path:
    path.write_text(json.dumps(document))
    return path


def _gzip_stream(path: Path, head: bytes, filler: bytes, total: int, tail: bytes) -> Path:
    """A gzip file inflating to ``head + filler * k + tail`` of about ``total`` bytes."""
    block = filler * (MIB // len(filler))
    with gzip.open(path, "wb", compresslevel=9) as out:
        out.write(head)
        for _ in range(total // len(block)):
            out.write(block)
        out.write(tail)
    return path


def _png_header_only(path: Path, width: int, height: int) -> Path:
    """A PNG declaring width x height with one small, valid IDAT (a decoder would allocate)."""
    def chunk(kind: bytes, body: bytes) -> bytes:
        return struct.pack(">I", len(body)) + kind + body + \
            struct.pack(">I", zlib.crc32(kind + body) & 0xFFFFFFFF)

    ihdr = struct.pack(">IIBBBBB", width, height, 8, 2, 0, 0, 0)
    idat = zlib.compress(b"\0" * (1 + 3 * width) * 16, 9)
    path.write_bytes(b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", ihdr) + chunk(b"IDAT", idat)
                     + chunk(b"IEND", b""))
    return path


def _frame(folder: Path, name: str = "f") -> Path:
    prefix = folder / name
    write_frame(render_scene([SceneObject("book", (0.0, 0.0, 850.0), 0.0)], seed=0), prefix)
    return prefix


def _frame_with_json(folder: Path, text: str) -> Path:
    prefix = _frame(folder)
    (folder / "f.json").write_text(text)
    return prefix


def _sparse_wav(path: Path, data_bytes: int) -> Path:
    header = struct.pack("<4sI4s4sIHHIIHH4sI", b"RIFF", min(36 + data_bytes, 0xFFFFFFFE),
                         b"WAVE", b"fmt ", 16, 1, 1, 16000, 32000, 2, 16, b"data",
                         min(data_bytes, 0xFFFFFFFE))
    with open(path, "wb") as out:
        out.write(header)
        out.truncate(len(header) + data_bytes)     # sparse: no disk space, no memory
    return path


def _many_rgb_names(folder: Path, count: int) -> Path:
    folder.mkdir()
    for i in range(count):
        (folder / f"frame_{i:05d}.rgb.png").touch()
    return folder


def _script(folder: Path, text: str) -> Path:
    path = folder / "s.txt"
    path.write_text(text)
    return path


def _learn(name, target) -> list:
    return ["learn", name, target, "--db", "k.sqlite3"]


def cases() -> list[Case]:
    big = 1024 * MIB
    return [
        Case("bundle with 64-wide descriptors", "1", lambda d: ["knowledge", "import", _write_json(
            d / "b.kvk", _bundle([{"name": "book", "samples": [_features_doc(width=64)]}])),
            "--db", "k.sqlite3"]),
        Case("gzip bundle whose 'exported' inflates to 1 GiB", "2", lambda d: [
            "knowledge", "import", _gzip_stream(
                d / "b.kvk", b'{"format": "kille-voice-knowledge", "version": 1, "exported": "',
                b"a", big, b'", "objects": []}'), "--db", "k.sqlite3"], heavy=True),
        Case("gzip bundle of 1 GiB of whitespace", "2", lambda d: [
            "knowledge", "import", _gzip_stream(d / "b.kvk", b"", b" ", big,
                                                json.dumps(_bundle([])).encode()),
            "--db", "k.sqlite3"], heavy=True),
        Case("4 MB gzip zero bomb", "2", lambda d: [
            "knowledge", "import", _gzip_stream(d / "b.kvk", b"", b"\0", 4 * big, b""),
            "--db", "k.sqlite3"], heavy=True),
        Case("bundle 'created' of 400 digits", "3", lambda d: ["knowledge", "import", _write_json(
            d / "b.kvk", _bundle([{"name": "book", "samples": [
                {**_features_doc(), "created": int("9" * 400)}]}])), "--db", "k.sqlite3"]),
        Case("relation vector of 400 digits", "3", lambda d: ["knowledge", "import", _write_json(
            d / "b.kvk", _bundle([{"name": "a", "samples": [_features_doc()]},
                                  {"name": "b", "samples": [_features_doc(seed=1)]}],
                                 [{"relation": "left of", "target": "a", "landmark": "b",
                                   "vector": [int("9" * 400), 0, 0]}])), "--db", "k.sqlite3"]),
        Case("surrogate in a bundle's name, fresh --db", "3", lambda d: [
            "knowledge", "import", _write_text(d / "b.kvk", json.dumps(
                _bundle([{"name": "book", "samples": [_features_doc()]}])).replace(
                '"book"', '"bo\\ud800ok"')), "--db", "k.sqlite3"]),
        Case("bell and bidi override in a bundle's names", "6", lambda d: [
            "knowledge", "import", _write_json(d / "b.kvk", _bundle(
                [{"name": "bo\x07ok", "samples": [_features_doc()]},
                 {"name": "b\u202eook", "samples": [_features_doc(seed=1)]}])),
            "--db", "k.sqlite3"]),
        Case("PNG of 20000 x 20000 pixels", "2", lambda d: _learn(
            "book", _png_and_depth(d))),
        Case("3 GB WAV (sparse)", "2", lambda d: [
            "transcribe", _sparse_wav(d / "a.wav", 3 * 1024 * MIB), "--engine", "sphinx"]),
        Case("learn on a folder of 10,000 frames", "2", lambda d: _learn(
            "book", _many_rgb_names(d / "many", 10_000))),
        Case("frame .json with fx of 5,000 digits (learn)", "3", lambda d: _learn(
            "book", _frame_with_json(d, '{"fx": ' + "9" * 5000 + "}"))),
        Case("frame .json with fx of 300 digits (recognize)", "3", lambda d: [
            "recognize", _frame_with_json(d, '{"fx": ' + "9" * 300 + "}"), "--db", "k.sqlite3"]),
        Case("frame .json nested 100,000 deep (learn)", "3", lambda d: _learn(
            "book", _frame_with_json(d, "[" * 100_000 + "]" * 100_000))),
        Case("frame .json nested 100,000 deep (chat show)", "3", lambda d: [
            "chat", "--script", _script(d, f"show {_frame_with_json(d, '[' * 100_000)}\n"),
            "--db", "k.sqlite3"]),
        Case("chat show with 5,000 prefixes", "2", lambda d: [
            "chat", "--script", _script(d, "show " + " ".join([str(_frame(d))] * 5000) + "\n"),
            "--db", "k.sqlite3"]),
        Case("a 1 MB say line", "3", lambda d: [
            "chat", "--script", _script(d, "say " + "a" * MIB + "\n"), "--db", "k.sqlite3"],
            expect_rc=0),
        Case("a 1 MB show path (chat)", "3", lambda d: [
            "chat", "--script", _script(d, "show " + "a" * MIB + "\n"), "--db", "k.sqlite3"]),
        # One argument can be at most 128 KiB (Linux's MAX_ARG_STRLEN); the 1 MB path is
        # the chat case above.
        Case("a 100 KB frame path (learn)", "3", lambda d: _learn("book", "a" * (100 * 1024))),
        Case("learn caf\\xe9 (not UTF-8)", "3", lambda d: _learn(b"caf\xe9", _frame(d))),
        Case("knowledge rename \\xff (not UTF-8)", "3", lambda d: [
            "knowledge", "rename", b"\xff", "book", "--db", "k.sqlite3"]),
        Case("knowledge forget \\xff (not UTF-8)", "3", lambda d: [
            "knowledge", "forget", b"\xff", "--db", "k.sqlite3"]),
        Case("learn 'bo\\x07ok'", "6", lambda d: _learn("bo\x07ok", _frame(d))),
    ]


def _write_text(path: Path, text: str) -> Path:
    path.write_text(text)
    return path


def _png_and_depth(folder: Path) -> Path:
    _png_header_only(folder / "f.rgb.png", 20000, 20000)
    _png_header_only(folder / "f.depth.png", 20000, 20000)
    return folder / "f"


# -- running ---------------------------------------------------------------------------------

def run_case(case: Case, folder: Path) -> Outcome:
    folder.mkdir(parents=True, exist_ok=True)
    argv = case.build(folder)
    before = _listing(folder)
    rc, seconds, peak, err = run_cli(argv, folder)
    new = sorted(set(_listing(folder)) - set(before))
    lines = [line for line in err.splitlines() if line.strip()]
    # A refusal ends with one "kille-voice:" sentence on one line (transcribe prints which
    # engine it uses first); an answer (status 0) needs no sentence.
    return Outcome(case.name, case.issue_item, rc, seconds, peak, err, new,
                   expected_rc=rc == case.expect_rc, no_traceback="Traceback" not in err,
                   one_sentence=rc == 0 or (bool(lines) and lines[-1].startswith("kille-voice: ")))


def _listing(folder: Path) -> list[str]:
    return [str(p.relative_to(folder)) for p in folder.rglob("*")]


def idle_rss_mb(folder: Path) -> float:
    """Peak RSS of a command that imports everything and reads nothing."""
    folder.mkdir(parents=True, exist_ok=True)
    _, _, peak, _ = run_cli(["knowledge", "list", "--db", "none.sqlite3"], folder)
    return peak


def run_all(folder: Path, quick: bool = False, progress=None,
            selected: list[Case] | None = None) -> dict:
    idle = idle_rss_mb(folder / "idle")
    outcomes = []
    for i, case in enumerate(selected if selected is not None else cases()):
        if quick and case.heavy:
            continue
        outcome = run_case(case, folder / f"case{i:02d}")
        outcomes.append(outcome)
        _remove_tree(folder / f"case{i:02d}")
        if progress is not None:
            progress(outcome)
    worst = max(outcomes, key=lambda o: o.peak_rss_mb)
    slowest = max(outcomes, key=lambda o: o.seconds)
    return {"idle_rss_mb": round(idle, 1), "cases": len(outcomes),
            "clean": sum(o.clean for o in outcomes),
            "worst_memory": {"name": worst.name,
                             "above_idle_mb": round(worst.peak_rss_mb - idle, 1)},
            "slowest": {"name": slowest.name, "seconds": round(slowest.seconds, 2)},
            "results": [o.to_dict(idle) for o in outcomes]}


def _remove_tree(folder: Path) -> None:
    import shutil
    shutil.rmtree(folder, ignore_errors=True)


def format_report(report: dict) -> str:
    lines = [f"Hostile inputs: {report['clean']} of {report['cases']} handled cleanly "
             f"(idle process {report['idle_rss_mb']} MB resident).",
             f"  worst memory: {report['worst_memory']['name']} "
             f"(+{report['worst_memory']['above_idle_mb']} MB above idle); slowest: "
             f"{report['slowest']['name']} ({report['slowest']['seconds']} s)",
             "  rc  seconds  +MB     clean  case"]
    for r in report["results"]:
        lines.append(f"  {r['rc']:>2}  {r['seconds']:>7}  {r['above_idle_mb']:>6}  "
                     f"{'yes' if r['clean'] else 'NO':>5}  {r['name']}")
        if not r["clean"]:
            lines.append(f"        {r['message'][-200:]!r} new files: {r['new_files']}")
    return "\n".join(lines)
