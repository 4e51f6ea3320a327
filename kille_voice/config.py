"""Where things live on disk, resolved from flags, environment and defaults.

Settings of a stage are frozen dataclasses in that stage's own module; this file only
answers path questions shared by several commands.
"""

from __future__ import annotations

import os
from pathlib import Path

PACKAGE_DIR = Path(__file__).resolve().parent
# grammars/ and models/ sit beside the package in a checkout; an installed wheel carries
# the grammar files inside the package (see pyproject.toml), so look there second.
PROJECT_DIR = PACKAGE_DIR.parent


def grammars_dir() -> Path:
    for candidate in (PROJECT_DIR / "grammars", PACKAGE_DIR / "grammars"):
        if candidate.is_dir():
            return candidate
    return PROJECT_DIR / "grammars"


def data_dir() -> Path:
    """The user's data directory for kille-voice (XDG on Linux)."""
    base = os.environ.get("XDG_DATA_HOME") or str(Path.home() / ".local" / "share")
    return Path(base) / "kille-voice"


def default_db_path(flag: str | None = None) -> Path:
    """The knowledge database: ``--db``, else ``KILLE_DB``, else the user's data directory."""
    if flag:
        return Path(flag)
    env = os.environ.get("KILLE_DB")
    if env:
        return Path(env)
    return data_dir() / "knowledge.sqlite3"


def models_dir() -> Path:
    """Where downloaded speech models go: ``KILLE_MODELS``, else models/ of the checkout."""
    env = os.environ.get("KILLE_MODELS")
    if env:
        return Path(env)
    if (PROJECT_DIR / "models").is_dir():
        return PROJECT_DIR / "models"
    return data_dir() / "models"
