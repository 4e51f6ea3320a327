"""Two (or more) processes on one database share it safely: nothing lost, nothing corrupted.

The live agent keeps its store open for a whole session while ``kille-voice knowledge list``
or a second agent may run; WAL lets readers read during a write, and writers take turns.
"""

from __future__ import annotations

import json
import sqlite3
import subprocess
import sys
import time

import pytest

from kille_voice.errors import StoreError
from kille_voice.knowledge.store import KnowledgeStore
from kille_voice.messages import Features

WRITER = """
import sys
import numpy as np
from kille_voice.knowledge.store import KnowledgeStore
from kille_voice.messages import Features
path, tag, count = sys.argv[1], sys.argv[2], int(sys.argv[3])
rng = np.random.default_rng(abs(hash(tag)) % 2**32)
with KnowledgeStore(path) as store:
    for i in range(count):
        n = 40
        f = Features(rng.random((n, 2), np.float32), rng.random((n, 3), np.float32),
                     rng.random((n, 128), np.float32))
        name = f"{tag} {i % 3}"
        sid = store.learn(name, f, view={"tag": tag, "i": i})
        if i % 4 == 0:
            store.add_relation_sample("near", name, name, (1.0, 2.0, 3.0))
        if i % 10 == 9:
            # its own sample, by id, as the agent's repairs do: "the last sample" of the
            # store may be another writer's, whose relation would then name nothing
            store.unlearn(sid)
        print(sid, flush=True)
"""


def _writer(path, tag: str, count: int) -> subprocess.Popen:
    return subprocess.Popen([sys.executable, "-c", WRITER, str(path), tag, str(count)],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


def test_concurrent_writers_and_a_reader_never_corrupt_the_store(tmp_path):
    path = tmp_path / "k.sqlite3"
    count = 40
    writers = [_writer(path, tag, count) for tag in ("alpha", "beta", "gamma")]
    listings = []
    # Meanwhile, the real command line lists the knowledge again and again.
    while any(w.poll() is None for w in writers):
        proc = subprocess.run([sys.executable, "-m", "kille_voice", "knowledge", "list",
                               "--json", "--db", str(path)], capture_output=True, text=True)
        assert proc.returncode == 0, proc.stderr
        listings.append(json.loads(proc.stdout))
    results = [w.communicate() for w in writers]
    for writer, (out, err) in zip(writers, results):
        assert writer.returncode == 0, err
        assert len(out.split()) == count
    assert listings  # the reader really ran while writers wrote
    with KnowledgeStore(path) as store:
        assert store.integrity_check() == "ok"
        kept_per_writer = count - count // 10            # every tenth was unlearned again
        assert len(store.samples()) == 3 * kept_per_writer
        counts = {o.name: o.samples for o in store.objects()}
        assert sum(counts.values()) == 3 * kept_per_writer
        assert store.relations() == [("near", 3 * (count // 4))]
        tags = {s.view["tag"] for s in store.samples()}
        assert tags == {"alpha", "beta", "gamma"}
        # learn + unlearn + relation: every change moved the revision exactly once
        assert store.revision == 3 * (count + count // 10 + count // 4)


def test_processes_creating_one_new_database_at_once(tmp_path):
    path = tmp_path / "fresh" / "k.sqlite3"
    writers = [_writer(path, f"w{i}", 2) for i in range(4)]
    for w in writers:
        out, err = w.communicate()
        assert w.returncode == 0, err
    with KnowledgeStore(path) as store:
        assert len(store.samples()) == 8 and store.integrity_check() == "ok"


def test_a_change_blocked_too_long_says_so_and_changes_nothing(tmp_path):
    path = tmp_path / "k.sqlite3"
    KnowledgeStore(path).close()
    holder = subprocess.Popen(
        [sys.executable, "-c",
         "import sqlite3, sys, time; db = sqlite3.connect(sys.argv[1], isolation_level=None);"
         "db.execute('BEGIN IMMEDIATE'); print('holding', flush=True); time.sleep(4)",
         str(path)], stdout=subprocess.PIPE, text=True)
    try:
        assert holder.stdout.readline().strip() == "holding"
        with KnowledgeStore(path, timeout_s=0.3) as store:
            assert store.objects() == []      # reading still works during the other write
            with pytest.raises(StoreError, match="in use by another process"):
                store.learn("cup", Features.empty())
            revision = store.revision
    finally:
        holder.kill()
        holder.wait()
        holder.stdout.close()
    with KnowledgeStore(path) as store:
        assert store.objects() == [] and store.revision == revision
        store.learn("cup", Features.empty())     # and once the other process let go, it works
        assert [o.name for o in store.objects()] == ["cup"]


def test_a_store_sees_another_process_forget(tmp_path):
    path = tmp_path / "k.sqlite3"
    with KnowledgeStore(path) as store:
        store.learn("cup", Features.empty())
        store.learn("book", Features.empty())
        revision = store.revision
        proc = subprocess.run([sys.executable, "-m", "kille_voice", "knowledge", "forget",
                               "cup", "--db", str(path)], capture_output=True, text=True)
        assert proc.returncode == 0, proc.stderr
        assert store.revision > revision
        assert [o.name for o in store.objects()] == ["book"]
        # Our own writes after theirs still work and the file stays whole.
        store.learn("cup", Features.empty())
        assert store.integrity_check() == "ok"
