"""Crash safety: kill a process that is learning, then check that nothing taught was lost.

A child process learns samples in a loop (with a relation sample now and then) and prints the
id of every sample once ``learn`` has returned. The parent kills it with SIGKILL at a random
moment, then checks the database: SQLite's ``integrity_check`` passes, every printed id is
there, and every stored sample is whole (its arrays are exactly the ones the child made for
it, regenerated from the sequence number kept in its view).
"""

from __future__ import annotations

import os
import random
import signal
import subprocess
import sys
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from kille_voice.frames import write_frame
from kille_voice.knowledge.store import KnowledgeStore
from kille_voice.messages import Features
from kille_voice.sources.synthetic import SceneObject, render_scene

NAMES = ("apple", "banana", "bear", "book", "bottle", "box", "cap", "car", "cup", "gnome")
STARTUP_TIMEOUT_S = 60.0


def sample_features(seq: int) -> Features:
    """The features the child learns as sample ``seq``: deterministic, and many pages big."""
    rng = np.random.default_rng(seq)
    n = 20 + (seq * 37) % 300
    points_mm = rng.normal(800, 100, (n, 3)).astype(np.float32)
    points_mm[:: 7] = np.nan
    return Features(rng.uniform(0, 640, (n, 2)).astype(np.float32), points_mm,
                    rng.uniform(0, 255, (n, 128)).astype(np.float32))


def child_main(argv: list[str] | None = None) -> None:
    """The learning child: ``python -c '...child_main()' DB FIRST_SEQ``; runs until killed."""
    path, first = (argv or sys.argv[1:])[:2]
    seq = int(first)
    with KnowledgeStore(path) as store:
        while True:
            name = NAMES[seq % len(NAMES)]
            sample_id = store.learn(name, sample_features(seq), view={"seq": seq})
            print(f"s {sample_id} {seq}", flush=True)
            if seq % 3 == 0:
                # The landmark is the object learned just before (certainly known by now).
                landmark = NAMES[(seq - 1) % len(NAMES)] if seq > int(first) else name
                rel_id = store.add_relation_sample("left of", name, landmark,
                                                   (-float(seq % 1000), 0.0, 1.0))
                print(f"r {rel_id} {seq}", flush=True)
            seq += 1


@dataclass
class KillRound:
    first_seq: int = 0
    returned_samples: set[int] = field(default_factory=set)
    returned_relations: set[int] = field(default_factory=set)
    seqs: dict[int, int] = field(default_factory=dict)   # sample id -> seq
    ran_s: float = 0.0


def _spawn(path: Path, first_seq: int) -> subprocess.Popen:
    code = "from kille_voice.bench.crash import child_main; child_main()"
    return subprocess.Popen([sys.executable, "-c", code, str(path), str(first_seq)],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


def run_and_kill(path: Path, first_seq: int, rng: random.Random,
                 max_delay_s: float = 0.4) -> KillRound:
    """Start a learning child, let it learn at least one sample, SIGKILL it at a random time."""
    child = _spawn(path, first_seq)
    result = KillRound(first_seq=first_seq)
    lines: list[str] = []
    started = threading.Event()

    def read() -> None:
        for line in child.stdout:
            if line.endswith("\n"):      # a line cut by the kill was never "returned"
                lines.append(line)
                started.set()

    reader = threading.Thread(target=read, daemon=True)
    reader.start()
    t0 = time.monotonic()
    if not started.wait(STARTUP_TIMEOUT_S):
        child.kill()
        child.wait()
        raise RuntimeError(f"the learning child did not start: {child.stderr.read()[-500:]}")
    time.sleep(rng.uniform(0.0, max_delay_s))
    os.kill(child.pid, signal.SIGKILL)
    child.wait()
    reader.join()
    child.stdout.close()
    child.stderr.close()
    result.ran_s = time.monotonic() - t0
    for line in lines:
        kind, ident, seq = line.split()
        if kind == "s":
            result.returned_samples.add(int(ident))
            result.seqs[int(ident)] = int(seq)
        else:
            result.returned_relations.add(int(ident))
    return result


@dataclass
class CrashReport:
    kills: int = 0
    integrity_failures: int = 0
    lost_samples: int = 0
    lost_relation_samples: int = 0
    damaged_samples: int = 0
    returned_samples: int = 0
    stored_samples: int = 0
    problems: list[str] = field(default_factory=list)

    def to_dict(self) -> dict:
        return {"kills": self.kills, "integrity_failures": self.integrity_failures,
                "integrity": "ok" if not self.integrity_failures else "FAILED",
                "lost_samples": self.lost_samples,
                "lost_relation_samples": self.lost_relation_samples,
                "damaged_samples": self.damaged_samples,
                "returned_samples": self.returned_samples,
                "stored_samples": self.stored_samples, "problems": self.problems[:10]}


def check_after_kill(path: Path, round_: KillRound, report: CrashReport,
                     returned_samples: set[int], returned_relations: set[int]) -> None:
    """Open the database like the next session would, and check what the child left."""
    since = min(round_.returned_samples) - 1
    with KnowledgeStore(path) as store:
        verdict = store.integrity_check()
        if verdict != "ok":
            report.integrity_failures += 1
            report.problems.append(f"integrity_check after kill {report.kills}: {verdict}")
        stored_ids = set(store.sample_ids())
        relation_ids = {r.id for r in store.relation_samples()}
        # This round's samples, including one committed just before the kill but never
        # printed: reading them decodes every array (a torn one would not decode).
        fresh = store.samples(since=since)
    lost = returned_samples - stored_ids
    lost_rel = returned_relations - relation_ids
    report.lost_samples = len(lost)
    report.lost_relation_samples = len(lost_rel)
    report.stored_samples = len(stored_ids)
    report.returned_samples = len(returned_samples)
    if lost:
        report.problems.append(f"after kill {report.kills}: samples {sorted(lost)[:5]} lost")
    # Whole, not half-written: each holds exactly the arrays made for its seq.
    for sample in fresh:
        seq = sample.view.get("seq")
        if not isinstance(seq, int) or seq < round_.first_seq:
            report.damaged_samples += 1
            report.problems.append(f"sample {sample.id} lost its view")
            continue
        expected = sample_features(seq)
        if not (np.array_equal(sample.features.descriptors, expected.descriptors)
                and np.array_equal(sample.features.points_mm, expected.points_mm,
                                   equal_nan=True)
                and np.array_equal(sample.features.points, expected.points)):
            report.damaged_samples += 1
            report.problems.append(f"sample {sample.id} (seq {seq}) is not what was learned")


def kill_loop(path: Path, kills: int = 50, seed: int = 0, max_delay_s: float = 0.4,
              progress=None) -> CrashReport:
    """Kill a learning child ``kills`` times against one database and check after each kill."""
    rng = random.Random(seed)
    report = CrashReport()
    returned_samples: set[int] = set()
    returned_relations: set[int] = set()
    for k in range(kills):
        first_seq = k * 100_000
        round_ = run_and_kill(path, first_seq, rng, max_delay_s)
        returned_samples |= round_.returned_samples
        returned_relations |= round_.returned_relations
        report.kills += 1
        check_after_kill(path, round_, report, returned_samples, returned_relations)
        if progress is not None:
            progress(report)
    return report


# -- kills during a presentation -------------------------------------------------------------
#
# Issue 16: ``learn NAME DIR`` on 13 views, killed once the first sample appeared, left 1-2
# views in 5 of 5 trials, because each view was its own transaction. A presentation is now
# one transaction (KnowledgeStore.learn_many); this loop checks it from the outside, with the
# real command line on real rendered frames: after every kill the object has either none of
# the presentation's views or all of them.

PRESENTATION_VIEWS = 13
PRESENTATION_NAME = "gnome"
# Where in the run the kill lands, in turn: as soon as the child's first sample is visible
# to another process (the prober's moment), as soon as the write-ahead log grows (the commit
# is being written), and at a random moment of a full run.
KILL_MOMENTS = ("first_sample", "wal_grows", "random")


def render_presentation(folder: Path, views: int = PRESENTATION_VIEWS) -> Path:
    """A turning object as ``scene render --turn=-60:60:13`` writes it; returns the folder."""
    folder.mkdir(parents=True, exist_ok=True)
    for i in range(views):
        yaw = -60.0 + 120.0 * i / max(1, views - 1)
        frame = render_scene([SceneObject(PRESENTATION_NAME, (0.0, 0.0, 850.0), yaw)], seed=i)
        write_frame(frame, folder / f"frame_{i:03d}")
    return folder


def _learn_command(frames: Path, db: Path) -> list[str]:
    return [sys.executable, "-m", "kille_voice", "learn", PRESENTATION_NAME, str(frames),
            "--all-frames", "--db", str(db)]


def _stored_views(db: Path) -> int | None:
    """Samples in ``db`` now, read as another process would (None: no tables yet)."""
    import sqlite3

    if not db.exists():
        return None
    try:
        with sqlite3.connect(f"file:{db}?mode=ro", uri=True, timeout=0.05) as reader:
            return int(reader.execute("SELECT COUNT(*) FROM samples").fetchone()[0])
    except sqlite3.Error:
        return None


@dataclass
class PresentationReport:
    kills: int = 0
    views_per_presentation: int = 0
    full_run_s: float = 0.0
    left_none: int = 0
    left_complete: int = 0
    partial_presentations: int = 0
    integrity_failures: int = 0
    by_moment: dict = field(default_factory=dict)
    problems: list[str] = field(default_factory=list)

    def to_dict(self) -> dict:
        return {"kills": self.kills, "views_per_presentation": self.views_per_presentation,
                "full_run_s": round(self.full_run_s, 2), "left_none": self.left_none,
                "left_complete": self.left_complete,
                "partial_presentations": self.partial_presentations,
                "integrity": "ok" if not self.integrity_failures else "FAILED",
                "by_moment": self.by_moment, "problems": self.problems[:10]}


def kill_presentations(folder: Path, kills: int = 10, seed: int = 0,
                       progress=None) -> PresentationReport:
    """SIGKILL ``learn NAME DIR --all-frames`` ``kills`` times; count partial presentations.

    One unkilled run first gives the presentation's size and duration; every killed run
    starts from an empty database, so what it left is exactly what that run stored.
    """
    rng = random.Random(seed)
    frames = render_presentation(folder / "presentation")
    report = PresentationReport()
    reference = folder / "reference.sqlite3"
    _remove_db(reference)
    t0 = time.monotonic()
    subprocess.run(_learn_command(frames, reference), check=True, capture_output=True,
                   timeout=STARTUP_TIMEOUT_S * 3)
    report.full_run_s = time.monotonic() - t0
    report.views_per_presentation = _stored_views(reference) or 0
    for k in range(kills):
        moment = KILL_MOMENTS[k % len(KILL_MOMENTS)]
        db = folder / f"killed-{k}.sqlite3"
        _remove_db(db)
        _run_and_kill_learn(frames, db, moment, rng.uniform(0.3, 1.1) * report.full_run_s)
        report.kills += 1
        with KnowledgeStore(db) as store:
            verdict = store.integrity_check()
            left = len(store.samples())
        if verdict != "ok":
            report.integrity_failures += 1
            report.problems.append(f"kill {k} ({moment}): integrity_check {verdict}")
        tally = report.by_moment.setdefault(moment, {"kills": 0, "none": 0, "complete": 0,
                                                     "partial": 0})
        tally["kills"] += 1
        if left == 0:
            report.left_none += 1
            tally["none"] += 1
        elif left == report.views_per_presentation:
            report.left_complete += 1
            tally["complete"] += 1
        else:
            report.partial_presentations += 1
            tally["partial"] += 1
            report.problems.append(f"kill {k} ({moment}) left {left} of "
                                   f"{report.views_per_presentation} views")
        _remove_db(db)
        if progress is not None:
            progress(report)
    _remove_db(reference)
    return report


def _run_and_kill_learn(frames: Path, db: Path, moment: str, deadline_s: float) -> None:
    wal = db.with_name(db.name + "-wal")
    child = subprocess.Popen(_learn_command(frames, db), stdout=subprocess.DEVNULL,
                             stderr=subprocess.DEVNULL)
    try:
        t0 = time.monotonic()
        wal_start: int | None = None
        while child.poll() is None:
            elapsed = time.monotonic() - t0
            if moment == "random" and elapsed >= deadline_s:
                break
            if moment == "first_sample" and (_stored_views(db) or 0) > 0:
                break
            if moment == "wal_grows" and wal.exists():
                size = wal.stat().st_size
                if wal_start is None:
                    wal_start = size        # the schema's own pages, written at creation
                elif size > wal_start:
                    break
            if elapsed > STARTUP_TIMEOUT_S * 3:
                break
            time.sleep(0.002)
    finally:
        if child.poll() is None:
            os.kill(child.pid, signal.SIGKILL)
        child.wait()


def _remove_db(path: Path) -> None:
    for suffix in ("", "-wal", "-shm"):
        path.with_name(path.name + suffix).unlink(missing_ok=True)
