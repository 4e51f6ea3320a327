"""SIGKILL a process while it learns: the store stays whole and keeps every returned sample."""

from __future__ import annotations

import random
import sqlite3

from kille_voice.bench.crash import (CrashReport, KillRound, check_after_kill, kill_loop,
                                     run_and_kill, sample_features)
from kille_voice.knowledge.store import KnowledgeStore


def test_killed_learning_child_loses_nothing_it_returned(tmp_path):
    path = tmp_path / "k.sqlite3"
    report = kill_loop(path, kills=6, seed=8, max_delay_s=0.3)
    assert report.kills == 6
    assert report.returned_samples > 6          # every round learned something before the kill
    assert report.problems == []
    assert (report.integrity_failures, report.lost_samples, report.lost_relation_samples,
            report.damaged_samples) == (0, 0, 0, 0)
    with KnowledgeStore(path) as store:
        assert store.integrity_check() == "ok"
        # The history and the samples agree: each "learned" event has its sample.
        learned = {e["payload"]["sample"] for e in store.history(limit=10**6)
                   if e["kind"] == "learned"}
        assert learned == set(store.sample_ids())


def test_the_checker_notices_lost_and_damaged_samples(tmp_path):
    """The crash test can fail: a missing returned sample or altered arrays are reported."""
    path = tmp_path / "k.sqlite3"
    # Two returned samples are needed; on a loaded machine 0.2 s may give only one, so the
    # child runs again (each round adds to the same database) until it has learned two.
    rng = random.Random(1)
    round_ = run_and_kill(path, first_seq=0, rng=rng, max_delay_s=0.2)
    for attempt in range(1, 6):
        if len(round_.returned_samples) >= 2:
            break
        round_ = run_and_kill(path, first_seq=attempt * 1000, rng=rng, max_delay_s=0.2 * (attempt + 1))
    assert len(round_.returned_samples) >= 2
    victim, altered = sorted(round_.returned_samples)[:2]
    db = sqlite3.connect(path)
    db.execute("DELETE FROM samples WHERE id = ?", (victim,))
    n = len(sample_features(round_.seqs[altered]))
    db.execute("UPDATE samples SET descriptors = ? WHERE id = ?",
               (bytes(n * 128 * 4), altered))
    db.commit()
    db.close()
    report = CrashReport(kills=1)
    check_after_kill(path, round_, report, round_.returned_samples, round_.returned_relations)
    assert report.lost_samples == 1 and report.damaged_samples == 1


def test_kill_round_records_only_complete_lines(tmp_path):
    round_ = run_and_kill(tmp_path / "k.sqlite3", 500, random.Random(2), 0.05)
    assert isinstance(round_, KillRound)
    assert all(seq >= 500 for seq in round_.seqs.values())


MIXED_CHILD = """
import sys
from kille_voice.bench.crash import sample_features
from kille_voice.knowledge.bundle import import_bundle
from kille_voice.knowledge.store import KnowledgeStore
path, bundle = sys.argv[1], sys.argv[2]
with KnowledgeStore(path) as store:
    print("ready", flush=True)
    i = 0
    while True:
        # Every kind of change, over and over: import (one big transaction), learn,
        # relation, merge, rename, forget.
        import_bundle(store, bundle)
        store.learn(f"temp {i}", sample_features(i), view={"seq": i})
        store.add_relation_sample("near", f"temp {i}", "imported 0", (1.0, 0.0, 0.0))
        store.merge(f"temp {i}", "imported 1")
        store.rename("imported 2", f"renamed {i}")
        store.rename(f"renamed {i}", "imported 2")
        store.forget("imported 0")
        i += 1
"""

BUNDLE_SAMPLES = 12


def _make_bundle(path):
    from kille_voice.knowledge.bundle import export_bundle

    with KnowledgeStore(path.with_suffix(".src.sqlite3")) as source:
        for seq in range(BUNDLE_SAMPLES):
            source.learn(f"imported {seq % 3}", sample_features(1000 + seq))
        source.add_relation_sample("left of", "imported 0", "imported 1", (-1.0, 0.0, 0.0))
        export_bundle(source, path)


def test_killed_during_imports_merges_and_forgets_the_store_stays_consistent(tmp_path):
    import signal
    import subprocess
    import sys
    import time

    bundle = tmp_path / "k.kvk"
    _make_bundle(bundle)
    path = tmp_path / "k.sqlite3"
    rng = random.Random(5)
    for _ in range(4):
        child = subprocess.Popen([sys.executable, "-c", MIXED_CHILD, str(path), str(bundle)],
                                 stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        assert child.stdout.readline().strip() == "ready"
        time.sleep(rng.uniform(0.05, 0.6))
        child.send_signal(signal.SIGKILL)
        child.wait()
        child.stdout.close()
        child.stderr.close()
        with KnowledgeStore(path) as store:
            assert store.integrity_check() == "ok"
            db = store._db
            assert db.execute("PRAGMA foreign_key_check").fetchall() == []
            # Revision and history move in the same transaction as the change itself, so a
            # torn change would leave them out of step.
            changes = db.execute("SELECT COUNT(*) FROM history WHERE kind IN ('learned', "
                                 "'relation', 'merged', 'renamed', 'forgot', 'imported')"
                                 ).fetchone()[0]
            assert store.revision == changes
            # An import is all or nothing: the imported objects hold whole bundles.
            imported = sum(o.samples for o in store.objects() if o.name == "imported 2")
            assert imported % (BUNDLE_SAMPLES // 3) == 0
            assert all(len(s.features) == len(sample_features(s.view["seq"]))
                       for s in store.samples() if "seq" in s.view)
