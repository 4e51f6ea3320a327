"""The run lock: an advisory lock beside a database, so a second ``run`` on it is noticed."""

from __future__ import annotations

import os
from contextlib import ExitStack
from pathlib import Path


def take_run_lock(db: Path, stack: ExitStack) -> bool:
    """An advisory lock beside the database: False when another ``run`` holds it.

    The lock file is removed again by whoever holds the lock when it leaves, so a clean exit
    leaves nothing beside the database. A second run that opened the file just before it
    was removed would lock a deleted file; so after locking, the path must still name the
    file that was locked, or the lock is taken again on the new one.
    """
    try:
        import fcntl
    except ImportError:               # not POSIX: nothing to detect with, sharing is still safe
        return True
    path = db.with_name(db.name + ".run.lock")
    for _ in range(5):
        try:
            handle = open(path, "a+")
        except OSError:
            return True
        try:
            fcntl.flock(handle, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            stack.callback(handle.close)
            return False
        try:
            same = os.stat(path).st_ino == os.fstat(handle.fileno()).st_ino
        except FileNotFoundError:
            same = False
        if same:
            stack.callback(_release_run_lock, path, handle)
            return True
        handle.close()                # removed under us by a run that was leaving: again
    return True


def _release_run_lock(path: Path, handle) -> None:
    try:
        path.unlink()                 # while still holding the lock (see take_run_lock)
    except OSError:
        pass
    handle.close()

