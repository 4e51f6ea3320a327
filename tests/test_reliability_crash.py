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
    round_ = run_and_kill(path, first_seq=0, rng=random.Random(1), max_delay_s=0.2)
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
