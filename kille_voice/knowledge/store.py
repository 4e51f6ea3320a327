"""The knowledge store: what the tutor taught, in one SQLite file that survives restarts.

Objects, their samples (keypoints, descriptors, view metadata, time), relation samples and an
event history. Every change is one ``BEGIN IMMEDIATE`` transaction, so a process killed at
any moment leaves either the whole change or none of it. The file is in WAL mode with a busy
timeout, so a second process (``kille-voice knowledge list`` while the agent runs) reads and
writes safely; writers take turns instead of failing.

Arrays are stored as raw little-endian float32 bytes with their shapes; nothing is pickled.
"""

from __future__ import annotations

import hashlib
import json
import math
import sqlite3
import threading
import time
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Iterator, Mapping

import numpy as np

from kille_voice.errors import ErrorCode, StoreError
from kille_voice.knowledge.schema import APPLICATION_TABLE, MIGRATIONS, SCHEMA_VERSION
from kille_voice.messages import Features
from kille_voice.language.names import MAX_NAME_LENGTH, NameProblem, clean_name

SQLITE_MAGIC = b"SQLite format 3\x00"
BUSY_TIMEOUT_MS = 15_000
_FLOAT32 = np.dtype("<f4")


@dataclass(frozen=True)
class ObjectSummary:
    name: str
    samples: int


@dataclass(frozen=True, eq=False)
class StoredSample:
    id: int
    name: str
    features: Features
    view: dict
    created: float


@dataclass(frozen=True)
class RelationSample:
    id: int
    relation: str
    target: str
    landmark: str
    vector: tuple[float, float, float]


def normalize_name(name: Any, what: str = "name") -> str:
    """The one name normaliser (kille_voice.language.names.clean_name) with the store's error type."""
    try:
        return clean_name(name, what)
    except NameProblem as problem:
        raise StoreError(str(problem)) from None


def _json_default(value: Any) -> Any:
    # Views are built from numpy values (centroids, bounding boxes); store them as plain JSON.
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, tuple):
        return list(value)
    raise TypeError(type(value).__name__)


def to_json(value: Any, what: str) -> str:
    try:
        return json.dumps(value, default=_json_default, allow_nan=False, sort_keys=True)
    except (TypeError, ValueError) as exc:
        raise StoreError(f"The {what} cannot be stored as JSON ({exc}).") from None


def _blob(array: np.ndarray, shape: tuple[int, int]) -> bytes:
    data = np.ascontiguousarray(np.asarray(array, dtype=_FLOAT32))
    if data.shape != shape:
        raise StoreError(f"An array has shape {data.shape}, expected {shape}.")
    return data.tobytes()


def _array(blob: bytes, rows: int, cols: int) -> np.ndarray:
    if len(blob) != rows * cols * 4:
        raise StoreError("A stored sample is damaged (its array sizes do not match).")
    return np.frombuffer(blob, dtype=_FLOAT32).reshape(rows, cols).astype(np.float32)


def features_to_blobs(features: Features) -> tuple[int, int, bytes, bytes, bytes]:
    """(keypoints, width, points, points_mm, descriptors) as stored; shared with bundle.py."""
    if not isinstance(features, Features):
        raise StoreError("Only Features can be learned.")
    n = len(features)
    width = int(features.descriptors.shape[1]) if features.descriptors.ndim == 2 else 0
    return (n, width, _blob(features.points, (n, 2)), _blob(features.points_mm, (n, 3)),
            _blob(features.descriptors, (n, width)))


def blobs_to_features(n: int, width: int, points: bytes, points_mm: bytes,
                      descriptors: bytes) -> Features:
    return Features(_array(points, n, 2), _array(points_mm, n, 3), _array(descriptors, n, width))


class KnowledgeStore:
    """One knowledge database, open for reading and writing; use it as a context manager.

    ``create=False`` refuses a path where no database exists yet. ``timeout_s`` is how long a
    change waits for another process's change to finish before giving up with StoreError.
    """

    def __init__(self, path: str | Path, create: bool = True,
                 timeout_s: float = BUSY_TIMEOUT_MS / 1000):
        if not timeout_s > 0:
            raise ValueError("timeout_s must be positive")
        self.path = Path(path)
        self._timeout_s = float(timeout_s)
        self._lock = threading.RLock()
        self._check_file()
        if not create and not self.path.exists():
            raise StoreError(f"There is no knowledge database at {self.path} yet.")
        try:
            self.path.parent.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise StoreError(f"Cannot create the folder for {self.path} ({exc.strerror}).") from None
        try:
            # isolation_level=None: we issue BEGIN IMMEDIATE ourselves, one per change.
            self._db = sqlite3.connect(str(self.path), timeout=self._timeout_s,
                                       isolation_level=None, check_same_thread=False)
        except sqlite3.Error as exc:
            raise StoreError(f"Cannot open the knowledge database {self.path} ({exc}).") from None
        try:
            self._open()
        except BaseException:
            self._db.close()
            raise

    # -- opening -------------------------------------------------------------------------

    def _wal_mode(self) -> str:
        """Put the file in WAL mode (it stays so) and return the mode it is in.

        Switching needs the file to itself, and SQLite answers "database is locked" at once
        rather than through the busy timeout while another process opens or writes it: three
        writers started together on a new file failed so about once in a few hundred runs
        (tests/test_reliability_concurrency.py under load). The mode is read first (a file
        already in WAL needs no switch), and a switch that finds the file busy is tried
        again until the store's timeout."""
        mode = str(self._db.execute("PRAGMA journal_mode").fetchone()[0]).lower()
        if mode == "wal":
            return mode
        deadline = time.monotonic() + self._timeout_s
        while True:
            try:
                return str(self._db.execute("PRAGMA journal_mode = WAL").fetchone()[0]).lower()
            except sqlite3.OperationalError as exc:
                busy = "locked" in str(exc) or "busy" in str(exc)
                if not busy or time.monotonic() >= deadline:
                    raise
                time.sleep(0.05)

    def _check_file(self) -> None:
        """Refuse a file that is not SQLite before SQLite touches it (nothing gets changed)."""
        if self.path.is_dir():
            raise StoreError(f"{self.path} is a folder, not a kille-voice database.")
        if not self.path.exists():
            return
        try:
            with open(self.path, "rb") as handle:
                head = handle.read(len(SQLITE_MAGIC))
        except OSError as exc:
            raise StoreError(f"Cannot read the knowledge database {self.path} ({exc.strerror}).") from None
        if head and head != SQLITE_MAGIC:
            raise StoreError(f"{self.path} is not a kille-voice database (it is not an SQLite file).")

    def _open(self) -> None:
        try:
            self._db.execute(f"PRAGMA busy_timeout = {int(self._timeout_s * 1000)}")
            # One read transaction: version and tables from the same moment, even while
            # another process is creating the schema.
            self._db.execute("BEGIN")
            version = self._db.execute("PRAGMA user_version").fetchone()[0]
            tables = {row[0] for row in self._db.execute(
                "SELECT name FROM sqlite_master WHERE type = 'table'")}
            self._db.execute("COMMIT")
        except sqlite3.OperationalError as exc:
            if "locked" in str(exc) or "busy" in str(exc):
                raise self._db_error(exc) from None
            raise StoreError(f"{self.path} is not a kille-voice database ({exc}).") from None
        except sqlite3.DatabaseError as exc:
            raise StoreError(f"{self.path} is not a kille-voice database ({exc}).") from None
        self._check_version(version, tables)
        try:
            mode = self._wal_mode()
            self._db.execute("PRAGMA foreign_keys = ON")
            # FULL: a committed sample is on disk before learn() returns, even on power loss.
            self._db.execute("PRAGMA synchronous = FULL")
        except sqlite3.DatabaseError as exc:
            raise StoreError(f"Cannot use the knowledge database {self.path} ({exc}).") from None
        if str(mode).lower() != "wal":
            raise StoreError(f"Cannot put the knowledge database {self.path} in WAL mode.")
        if version < SCHEMA_VERSION:
            self._migrate()

    def _check_version(self, version: int, tables: set[str]) -> None:
        if version > SCHEMA_VERSION:
            raise StoreError(
                f"{self.path} was written by a newer kille-voice (schema {version}; "
                f"this version reads up to {SCHEMA_VERSION}); upgrade kille-voice to use it.")
        if version == 0 and tables:
            raise StoreError(f"{self.path} is not a kille-voice database (it holds other tables).")
        if version > 0 and APPLICATION_TABLE not in tables:
            raise StoreError(f"{self.path} is not a kille-voice database (its tables are missing).")

    def _migrate(self) -> None:
        with self._transaction(bump=False) as db:
            # Another process may have migrated while we waited for the write lock.
            version = db.execute("PRAGMA user_version").fetchone()[0]
            for step in range(version, SCHEMA_VERSION):
                for statement in _statements(MIGRATIONS[step]):
                    db.execute(statement)
                if step == 0:
                    db.execute(f"INSERT INTO {APPLICATION_TABLE} (id, revision, created) "
                               "VALUES (1, 0, ?)", (time.time(),))
            db.execute(f"PRAGMA user_version = {SCHEMA_VERSION}")

    # -- resource handling ----------------------------------------------------------------

    def close(self) -> None:
        with self._lock:
            self._db.close()

    def __enter__(self) -> "KnowledgeStore":
        return self

    def __exit__(self, *exc_info: object) -> None:
        self.close()

    @contextmanager
    def _transaction(self, bump: bool = True) -> Iterator[sqlite3.Connection]:
        """One change: all of it commits or none of it does; ``bump`` moves the revision."""
        with self._lock:
            try:
                self._db.execute("BEGIN IMMEDIATE")
            except sqlite3.Error as exc:
                raise self._db_error(exc) from None
            try:
                yield self._db
                if bump:
                    self._db.execute(f"UPDATE {APPLICATION_TABLE} SET revision = revision + 1")
                self._db.execute("COMMIT")
            except BaseException as exc:
                if self._db.in_transaction:
                    try:
                        self._db.execute("ROLLBACK")
                    except sqlite3.Error:
                        pass  # the connection is gone; SQLite rolls back on reopen anyway
                if isinstance(exc, sqlite3.Error):
                    raise self._db_error(exc) from None
                raise

    def _read(self, sql: str, params: tuple = ()) -> list[tuple]:
        with self._lock:
            try:
                return self._db.execute(sql, params).fetchall()
            except sqlite3.Error as exc:
                raise self._db_error(exc) from None

    def _db_error(self, exc: sqlite3.Error) -> StoreError:
        text = str(exc)
        if "locked" in text or "busy" in text:
            return StoreError(f"The knowledge database {self.path} is in use by another "
                              "process that did not let go in time; try again.")
        if isinstance(exc, sqlite3.ProgrammingError):
            return StoreError(f"The knowledge database {self.path} is closed.")
        return StoreError(f"The knowledge database {self.path} is damaged or unusable ({text}).")

    # -- helpers ---------------------------------------------------------------------------

    def _object_id(self, db: sqlite3.Connection, name: str) -> int | None:
        row = db.execute("SELECT id FROM objects WHERE name = ?", (name,)).fetchone()
        return None if row is None else int(row[0])

    def _require(self, db: sqlite3.Connection, name: str) -> int:
        object_id = self._object_id(db, name)
        if object_id is None:
            raise StoreError(code=ErrorCode.KNOWLEDGE_UNKNOWN_NAME, name=name)
        return object_id

    def _ensure(self, db: sqlite3.Connection, name: str) -> int:
        object_id = self._object_id(db, name)
        if object_id is None:
            object_id = db.execute("INSERT INTO objects (name, created) VALUES (?, ?)",
                                   (name, time.time())).lastrowid
        return int(object_id)

    def _drop_if_empty(self, db: sqlite3.Connection, object_id: int) -> None:
        # An object with nothing left (no views, no relation samples) is forgotten.
        db.execute("""DELETE FROM objects WHERE id = ?
                      AND NOT EXISTS (SELECT 1 FROM samples WHERE object_id = ?)
                      AND NOT EXISTS (SELECT 1 FROM relation_samples
                                      WHERE target_id = ? OR landmark_id = ?)""",
                   (object_id,) * 4)

    @staticmethod
    def _history(db: sqlite3.Connection, kind: str, payload: Mapping[str, Any]) -> None:
        db.execute("INSERT INTO history (time, kind, payload) VALUES (?, ?, ?)",
                   (time.time(), kind, to_json(dict(payload), "event payload")))

    # -- samples ---------------------------------------------------------------------------

    def learn(self, name: str, features: Features, view: dict | None = None) -> int:
        """Store one view of ``name``; returns the new sample's id once it is on disk."""
        return self.learn_many(name, [features], [view or {}])[0]

    def learn_many(self, name: str, features: list[Features],
                   views: list[dict] | None = None) -> list[int]:
        """Store several views of ``name`` (one presentation) in ONE transaction."""
        name = normalize_name(name)
        views = list(views) if views is not None else [{} for _ in features]
        if len(views) != len(features):
            raise StoreError("Each view of a presentation needs its own view metadata.")
        rows = [(features_to_blobs(f), to_json(dict(v or {}), "view"))
                for f, v in zip(features, views)]
        ids = []
        with self._transaction() as db:
            object_id = self._ensure(db, name)
            for (n, width, points, points_mm, descriptors), view_json in rows:
                ids.append(int(db.execute(
                    "INSERT INTO samples (object_id, keypoints, width, points, points_mm, "
                    "descriptors, view, created) VALUES (?, ?, ?, ?, ?, ?, ?, ?)",
                    (object_id, n, width, points, points_mm, descriptors, view_json,
                     time.time())).lastrowid))
                self._history(db, "learned", {"name": name, "sample": ids[-1], "keypoints": n})
        return ids

    def _last_sample(self, db: sqlite3.Connection) -> tuple[int, int, str] | None:
        return db.execute("SELECT s.id, s.object_id, o.name FROM samples s JOIN objects o "
                          "ON o.id = s.object_id ORDER BY s.id DESC LIMIT 1").fetchone()

    def unlearn_last(self) -> str | None:
        """Remove the most recently learned sample; returns its name (None if there is none)."""
        with self._transaction() as db:
            last = self._last_sample(db)
            if last is None:
                return None
            sample_id, object_id, name = last
            db.execute("DELETE FROM samples WHERE id = ?", (sample_id,))
            self._drop_if_empty(db, object_id)
            self._history(db, "unlearned", {"name": name, "sample": sample_id})
        return name

    def relabel_last(self, new_name: str) -> str | None:
        """Move the most recent sample to ``new_name``; returns its old name (None if none)."""
        new_name = normalize_name(new_name)
        with self._transaction() as db:
            last = self._last_sample(db)
            if last is None:
                return None
            sample_id, object_id, old_name = last
            if old_name != new_name:
                new_id = self._ensure(db, new_name)
                db.execute("UPDATE samples SET object_id = ? WHERE id = ?", (new_id, sample_id))
                self._drop_if_empty(db, object_id)
                self._history(db, "relabeled",
                              {"sample": sample_id, "old": old_name, "new": new_name})
        return old_name

    def unlearn(self, sample_id: int) -> str:
        """Remove one sample by id (what this session learned, even if others learned since)."""
        with self._transaction() as db:
            row = db.execute("SELECT s.object_id, o.name FROM samples s JOIN objects o "
                             "ON o.id = s.object_id WHERE s.id = ?", (int(sample_id),)).fetchone()
            if row is None:
                raise StoreError(f"There is no sample {int(sample_id)}.")
            object_id, name = row
            db.execute("DELETE FROM samples WHERE id = ?", (int(sample_id),))
            self._drop_if_empty(db, object_id)
            self._history(db, "unlearned", {"name": name, "sample": int(sample_id)})
        return name

    def samples(self, name: str | None = None, since: int = 0) -> list[StoredSample]:
        """Stored samples (all, or of one known name), oldest first; ``since``: ids above it."""
        sql = ("SELECT s.id, o.name, s.keypoints, s.width, s.points, s.points_mm, "
               "s.descriptors, s.view, s.created FROM samples s JOIN objects o "
               "ON o.id = s.object_id WHERE s.id > ?")
        params: tuple = (int(since),)
        if name is not None:
            name = normalize_name(name)
            if not self._read("SELECT 1 FROM objects WHERE name = ?", (name,)):
                raise StoreError(code=ErrorCode.KNOWLEDGE_UNKNOWN_NAME, name=name)
            sql += " AND o.name = ?"
            params += (name,)
        result = []
        for sid, oname, n, width, pts, pts_mm, desc, view, created in self._read(
                sql + " ORDER BY s.id", params):
            try:
                features = blobs_to_features(n, width, pts, pts_mm, desc)
                view_dict = json.loads(view)
            except (ValueError, TypeError):
                raise StoreError(f"Sample {sid} in {self.path} is damaged.") from None
            result.append(StoredSample(int(sid), oname, features, view_dict, float(created)))
        return result

    def sample_names(self) -> list[tuple[int, str]]:
        """(id, name) of every sample, oldest first (cheap: no arrays are read); what a
        recogniser that learns without a refit compares its index with."""
        return [(int(i), str(n)) for i, n in self._read(
            "SELECT s.id, o.name FROM samples s JOIN objects o ON o.id = s.object_id "
            "ORDER BY s.id")]

    def sample_ids(self) -> list[int]:
        """Ids of every stored sample, oldest first (cheap: no arrays are read)."""
        return [int(r[0]) for r in self._read("SELECT id FROM samples ORDER BY id")]

    # -- objects ---------------------------------------------------------------------------

    def objects(self, include_empty: bool = False) -> list[ObjectSummary]:
        """The names that have views, with their view counts, sorted by name.

        A name whose last view was unlearned or relabelled away but which still takes part
        in relation samples keeps its row (the relation samples need it), yet it is no
        longer something the agent knows: it is left out of this listing, and so out of
        ``knowledge list``, "what do you know", the live view and the grammar (issue 12).
        ``include_empty``: list such names too (a bundle export keeps them).
        """
        having = "" if include_empty else " HAVING COUNT(s.id) > 0"
        rows = self._read("SELECT o.name, COUNT(s.id) FROM objects o LEFT JOIN samples s "
                          "ON s.object_id = o.id GROUP BY o.id" + having + " ORDER BY o.name")
        return [ObjectSummary(name, int(count)) for name, count in rows]

    def names_newest_first(self) -> list[str]:
        """The names of ``objects()``, the one whose latest view was stored last first
        (sample ids only grow: a lesson, a relabel or an import moves a name to the front);
        the order in which the recogniser's grammar keeps names when it cannot hold them
        all (language.grammar.names_to_listen_for)."""
        return [str(r[0]) for r in self._read(
            "SELECT o.name FROM objects o JOIN samples s ON s.object_id = o.id "
            "GROUP BY o.id ORDER BY MAX(s.id) DESC")]

    def __contains__(self, name: object) -> bool:
        try:
            clean = normalize_name(name)
        except StoreError:
            return False
        return bool(self._read("SELECT 1 FROM objects WHERE name = ?", (clean,)))

    def forget(self, name: str) -> int:
        """Forget ``name`` with its samples and relation samples; returns samples removed."""
        name = normalize_name(name)
        with self._transaction() as db:
            object_id = self._require(db, name)
            count = db.execute("SELECT COUNT(*) FROM samples WHERE object_id = ?",
                               (object_id,)).fetchone()[0]
            relations = db.execute(
                "SELECT COUNT(*) FROM relation_samples WHERE target_id = ? OR landmark_id = ?",
                (object_id, object_id)).fetchone()[0]
            # ON DELETE CASCADE removes its samples and every relation sample it takes part in.
            db.execute("DELETE FROM objects WHERE id = ?", (object_id,))
            self._history(db, "forgot", {"name": name, "samples": count,
                                         "relation_samples": relations})
        return int(count)

    def rename(self, old: str, new: str) -> None:
        old, new = normalize_name(old), normalize_name(new, "new name")
        if old == new:
            if old not in self:
                raise StoreError(code=ErrorCode.KNOWLEDGE_UNKNOWN_NAME, name=old)
            return
        with self._transaction() as db:
            object_id = self._require(db, old)
            if self._object_id(db, new) is not None:
                raise StoreError(code=ErrorCode.KNOWLEDGE_NAME_TAKEN, old=old, new=new)
            db.execute("UPDATE objects SET name = ? WHERE id = ?", (new, object_id))
            self._history(db, "renamed", {"old": old, "new": new})

    def merge(self, source: str, target: str) -> None:
        """Fold ``source`` into ``target``: its samples and relation samples move over."""
        source, target = normalize_name(source), normalize_name(target)
        if source == target:
            raise StoreError(f"Cannot merge {source!r} into itself.")
        with self._transaction() as db:
            source_id, target_id = self._require(db, source), self._require(db, target)
            moved = db.execute("UPDATE samples SET object_id = ? WHERE object_id = ?",
                               (target_id, source_id)).rowcount
            db.execute("UPDATE relation_samples SET target_id = ? WHERE target_id = ?",
                       (target_id, source_id))
            db.execute("UPDATE relation_samples SET landmark_id = ? WHERE landmark_id = ?",
                       (target_id, source_id))
            db.execute("DELETE FROM objects WHERE id = ?", (source_id,))
            self._history(db, "merged", {"source": source, "target": target, "samples": moved})

    # -- relations -------------------------------------------------------------------------

    def add_relation_sample(self, relation: str, target: str, landmark: str,
                            vector: tuple[float, float, float]) -> int:
        """Store target - landmark (mm) labelled ``relation``; both objects must be known."""
        relation = normalize_name(relation, "relation name")
        target, landmark = normalize_name(target), normalize_name(landmark)
        try:
            dx, dy, dz = (float(v) for v in vector)
        except (TypeError, ValueError):
            raise StoreError("A relation sample needs three numbers (dx, dy, dz).") from None
        if not all(math.isfinite(v) for v in (dx, dy, dz)):
            raise StoreError("A relation sample's vector must be finite numbers.")
        with self._transaction() as db:
            target_id, landmark_id = self._require(db, target), self._require(db, landmark)
            sample_id = db.execute(
                "INSERT INTO relation_samples (relation, target_id, landmark_id, dx, dy, dz, "
                "created) VALUES (?, ?, ?, ?, ?, ?, ?)",
                (relation, target_id, landmark_id, dx, dy, dz, time.time())).lastrowid
            self._history(db, "relation", {"relation": relation, "target": target,
                                           "landmark": landmark, "sample": sample_id})
        return int(sample_id)

    def relation_samples(self) -> list[RelationSample]:
        with self._lock:
            try:
                return self._relation_rows(self._db)
            except sqlite3.Error as exc:
                raise self._db_error(exc) from None

    @staticmethod
    def _relation_rows(db: sqlite3.Connection) -> list[RelationSample]:
        rows = db.execute(
            "SELECT r.id, r.relation, t.name, l.name, r.dx, r.dy, r.dz FROM relation_samples r "
            "JOIN objects t ON t.id = r.target_id JOIN objects l ON l.id = r.landmark_id "
            "ORDER BY r.id").fetchall()
        return [RelationSample(int(i), rel, t, l, (float(x), float(y), float(z)))
                for i, rel, t, l, x, y, z in rows]

    def relations(self) -> list[tuple[str, int]]:
        """(relation name, sample count), sorted by name."""
        rows = self._read("SELECT relation, COUNT(*) FROM relation_samples "
                          "GROUP BY relation ORDER BY relation")
        return [(rel, int(count)) for rel, count in rows]

    # -- state -----------------------------------------------------------------------------

    @property
    def revision(self) -> int:
        """A counter that moves on every knowledge change, in any process using this file."""
        return int(self._read(f"SELECT revision FROM {APPLICATION_TABLE} WHERE id = 1")[0][0])

    def log_event(self, kind: str, payload: dict) -> None:
        """Append to the history (does not move ``revision``: nothing learned changed)."""
        if not isinstance(kind, str) or not kind.strip():
            raise StoreError("An event needs a kind.")
        with self._transaction(bump=False) as db:
            self._history(db, kind.strip(), payload)

    def history(self, limit: int = 100) -> list[dict]:
        """The ``limit`` most recent events, oldest first."""
        rows = self._read("SELECT id, time, kind, payload FROM history ORDER BY id DESC LIMIT ?",
                          (max(0, int(limit)),))
        events = []
        for event_id, when, kind, payload in reversed(rows):
            try:
                data = json.loads(payload)
            except ValueError:
                data = {}
            events.append({"id": int(event_id), "time": float(when), "kind": kind,
                           "payload": data})
        return events

    def set_meta(self, key: str, value: Any) -> None:
        """Keep a small JSON value (a setting, a model's parameters) under ``key``."""
        text = to_json(value, f"value for {key!r}")
        with self._transaction(bump=False) as db:
            db.execute("INSERT INTO meta (key, value) VALUES (?, ?) "
                       "ON CONFLICT(key) DO UPDATE SET value = excluded.value", (str(key), text))

    def get_meta(self, key: str, default: Any = None) -> Any:
        rows = self._read("SELECT value FROM meta WHERE key = ?", (str(key),))
        if not rows:
            return default
        try:
            return json.loads(rows[0][0])
        except ValueError:
            raise StoreError(f"The stored value for {key!r} is damaged.") from None

    def integrity_check(self) -> str:
        """SQLite's own verdict on the file: "ok" or the first problems it found."""
        rows = self._read("PRAGMA integrity_check")
        return "; ".join(str(r[0]) for r in rows)

    def add_many(self, samples: list[tuple[str, Features, dict, float]],
                 relation_samples: list[tuple[str, str, str, tuple[float, float, float]]],
                 empty_objects: tuple[str, ...] = (), kind: str = "imported",
                 skip_duplicates: bool = True) -> dict[str, int]:
        """Add many samples and relation samples in ONE transaction (all of them or none).

        Input is expected to be validated already (bundle.py does that). A sample identical
        to one already stored under the same name is skipped, so importing twice is harmless.
        Returns counts of what was added and skipped.
        """
        prepared = [(normalize_name(name), features_to_blobs(f), to_json(dict(view), "view"),
                     float(created)) for name, f, view, created in samples]
        relations = [(normalize_name(r, "relation name"), normalize_name(t), normalize_name(l),
                      tuple(float(v) for v in vec)) for r, t, l, vec in relation_samples]
        if any(len(vec) != 3 or not all(map(math.isfinite, vec)) for *_, vec in relations):
            raise StoreError("A relation sample's vector must be three finite numbers.")
        added = skipped = added_rel = skipped_rel = 0
        with self._transaction() as db:
            for name in empty_objects:
                self._ensure(db, normalize_name(name))
            seen: dict[int, set[bytes]] = {}
            for name, (n, width, pts, pts_mm, desc), view, created in prepared:
                object_id = self._ensure(db, name)
                if object_id not in seen:
                    seen[object_id] = {_digest(*row) for row in db.execute(
                        "SELECT points, points_mm, descriptors FROM samples WHERE object_id = ?",
                        (object_id,))} if skip_duplicates else set()
                digest = _digest(pts, pts_mm, desc)
                if digest in seen[object_id]:
                    skipped += 1
                    continue
                seen[object_id].add(digest)
                db.execute("INSERT INTO samples (object_id, keypoints, width, points, points_mm, "
                           "descriptors, view, created) VALUES (?, ?, ?, ?, ?, ?, ?, ?)",
                           (object_id, n, width, pts, pts_mm, desc, view, created))
                added += 1
            existing = {(r.relation, r.target, r.landmark, r.vector)
                        for r in self._relation_rows(db)} if skip_duplicates else set()
            for relation, target, landmark, vector in relations:
                key = (relation, target, landmark, vector)
                if key in existing:
                    skipped_rel += 1
                    continue
                existing.add(key)
                db.execute("INSERT INTO relation_samples (relation, target_id, landmark_id, dx, "
                           "dy, dz, created) VALUES (?, ?, ?, ?, ?, ?, ?)",
                           (relation, self._require(db, target), self._require(db, landmark),
                            *vector, time.time()))
                added_rel += 1
            result = {"samples": added, "skipped_samples": skipped,
                      "relation_samples": added_rel, "skipped_relation_samples": skipped_rel}
            self._history(db, kind, result)
        return result

    def counts(self) -> dict[str, int]:
        """How much is stored: objects, samples, relation samples, history events."""
        result = {}
        for table in ("objects", "samples", "relation_samples", "history"):
            result[table] = int(self._read(f"SELECT COUNT(*) FROM {table}")[0][0])
        return result


def _digest(*blobs: bytes) -> bytes:
    h = hashlib.sha256()
    for blob in blobs:
        h.update(len(blob).to_bytes(8, "little"))
        h.update(blob)
    return h.digest()


def _statements(script: str) -> list[str]:
    """Split a migration script into statements (executescript would COMMIT on its own)."""
    lines = [line.split("--", 1)[0] for line in script.splitlines()]
    return [s.strip() for s in "\n".join(lines).split(";") if s.strip()]
