"""The knowledge database's tables, and how a database of an older schema is brought up to date.

The schema version lives in ``PRAGMA user_version``. ``MIGRATIONS[v]`` turns a version-``v``
database into version ``v + 1``; a fresh (empty) file is version 0, so creating a database and
upgrading one are the same path. A database whose version is above ``SCHEMA_VERSION`` was
written by a newer kille-voice and is refused rather than guessed at.
"""

from __future__ import annotations

# Marks a database as ours: a file with tables but without this one is somebody else's.
APPLICATION_TABLE = "kille_store"

_V1 = """
CREATE TABLE kille_store (
    id INTEGER PRIMARY KEY CHECK (id = 1),
    revision INTEGER NOT NULL DEFAULT 0,   -- moves on every knowledge change; cheap to poll
    created REAL NOT NULL
);
CREATE TABLE objects (
    id INTEGER PRIMARY KEY,
    name TEXT NOT NULL UNIQUE,
    created REAL NOT NULL
);
-- One stored view of an object. Arrays are raw little-endian float32 with their shape given
-- by (keypoints, width): never pickled, so a stranger's database cannot run code.
CREATE TABLE samples (
    id INTEGER PRIMARY KEY AUTOINCREMENT,
    object_id INTEGER NOT NULL REFERENCES objects(id) ON DELETE CASCADE,
    keypoints INTEGER NOT NULL CHECK (keypoints >= 0),
    width INTEGER NOT NULL CHECK (width >= 0),
    points BLOB NOT NULL,
    points_mm BLOB NOT NULL,
    descriptors BLOB NOT NULL,
    view TEXT NOT NULL DEFAULT '{}',
    created REAL NOT NULL,
    CHECK (length(points) = keypoints * 8),
    CHECK (length(points_mm) = keypoints * 12),
    CHECK (length(descriptors) = keypoints * width * 4)
);
CREATE INDEX samples_by_object ON samples(object_id);
-- target - landmark in camera millimetres, labelled with the tutor's relation name.
CREATE TABLE relation_samples (
    id INTEGER PRIMARY KEY AUTOINCREMENT,
    relation TEXT NOT NULL,
    target_id INTEGER NOT NULL REFERENCES objects(id) ON DELETE CASCADE,
    landmark_id INTEGER NOT NULL REFERENCES objects(id) ON DELETE CASCADE,
    dx REAL NOT NULL, dy REAL NOT NULL, dz REAL NOT NULL,
    created REAL NOT NULL
);
CREATE INDEX relation_samples_by_target ON relation_samples(target_id);
CREATE INDEX relation_samples_by_landmark ON relation_samples(landmark_id);
CREATE TABLE history (
    id INTEGER PRIMARY KEY AUTOINCREMENT,
    time REAL NOT NULL,
    kind TEXT NOT NULL,
    payload TEXT NOT NULL DEFAULT '{}'
);
CREATE TABLE meta (
    key TEXT PRIMARY KEY,
    value TEXT NOT NULL
);
"""

MIGRATIONS: tuple[str, ...] = (_V1,)
SCHEMA_VERSION = len(MIGRATIONS)
