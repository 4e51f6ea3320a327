"""The choice of speech engine: which one, with which model (``open_engine``).

"auto" takes Vosk when an English Vosk model is installed, else PocketSphinx with the tutor's
adapted acoustic model when ``kille-voice models adapt`` left one, else the model that ships
with pocketsphinx. Split from ``engine`` (the interface both engines share) so that the
engines import the interface and this module imports the engines, with no cycle between them.
"""

from __future__ import annotations

import dataclasses
import os
from pathlib import Path

from kille_voice import config
from kille_voice.asr.adapt import default_model_dir, read_adaptation
from kille_voice.asr.engine import EngineBase
from kille_voice.asr.sphinx_engine import SphinxEngine, SphinxSettings
from kille_voice.asr.vosk_engine import VoskEngine, looks_like_vosk_model
from kille_voice.errors import ModelError

ENGINES = ("auto", "vosk", "sphinx")


def vosk_cache_dir() -> Path:
    return Path.home() / ".cache" / "vosk"


def find_vosk_model(explicit: str | Path | None = None, lang: str = "en") -> Path | None:
    """An installed Vosk model: --vosk-model, KILLE_VOSK_MODEL, models/, Vosk's cache.

    An explicit path (flag or environment) must be a model, else ModelError; the searched
    directories only offer models whose name says they are for ``lang`` (vosk-model-*-en-*).
    """
    for given, origin in ((explicit, "--vosk-model"),
                          (os.environ.get("KILLE_VOSK_MODEL"), "KILLE_VOSK_MODEL")):
        if given:
            path = Path(given)
            if not path.is_dir():
                raise ModelError(f"The Vosk model {path} (from {origin}) does not exist; "
                                 "run `kille-voice models download` or fix the path.")
            if not looks_like_vosk_model(path):
                raise ModelError(f"{path} (from {origin}) is not a Vosk model: am/final.mdl "
                                 "or conf/ is missing; `kille-voice models verify` says more.")
            return path
    for root in (config.models_dir(), vosk_cache_dir()):
        if not root.is_dir():
            continue
        for candidate in sorted(root.iterdir()):
            parts = candidate.name.lower().split("-")
            if lang in parts and candidate.is_dir() and looks_like_vosk_model(candidate):
                return candidate
    return None


BUNDLED = "bundled"     # --acoustic-model value: the model that ships with pocketsphinx


def find_acoustic_model(explicit: str | Path | None = None) -> Path | None:
    """PocketSphinx's acoustic model: --acoustic-model, KILLE_SPHINX_MODEL, else the adapted
    model `kille-voice models adapt` leaves in models/sphinx-adapted; None: the bundled one.

    An explicit path must exist (``SphinxEngine`` then checks its files); "bundled" asks for
    the model that ships with pocketsphinx even when an adapted one is installed.
    """
    for given, origin in ((explicit, "--acoustic-model"),
                          (os.environ.get("KILLE_SPHINX_MODEL"), "KILLE_SPHINX_MODEL")):
        if given:
            if str(given) == BUNDLED:
                return None
            path = Path(given)
            if not path.is_dir():
                raise ModelError(f"The acoustic model {path} (from {origin}) does not exist; "
                                 "make one with `kille-voice models adapt` or fix the path.")
            return path
    adapted = default_model_dir()
    return adapted if read_adaptation(adapted) is not None else None


def open_engine(kind: str = "auto", grammar=None, vosk_model: str | Path | None = None,
                acoustic_model: str | Path | None = None, **settings) -> EngineBase:
    """A ready engine: "vosk", "sphinx", or "auto" (Vosk if an English model is installed,
    else PocketSphinx: with the tutor's adapted model when there is one, else the
    US-English model that ships with pocketsphinx)."""
    if kind not in ENGINES:
        raise ModelError(f"Unknown speech engine {kind!r}; use one of {', '.join(ENGINES)}.")
    if kind == "auto":
        model = find_vosk_model(vosk_model)
        kind = "vosk" if model is not None else "sphinx"
        vosk_model = model
    if kind == "vosk":
        model = find_vosk_model(vosk_model)
        if model is None:
            raise ModelError("No English Vosk model is installed; run `kille-voice models "
                             "download`, or pass --vosk-model DIR, or use --engine sphinx.")
        return VoskEngine(model, grammar=grammar, **settings)
    model = find_acoustic_model(acoustic_model)
    given = settings.get("settings")
    if given is None:
        if model is not None:
            settings["settings"] = SphinxSettings(acoustic_model=str(model))
    elif acoustic_model is not None or given.acoustic_model is None:
        # The model found here (or asked for by the flag) goes into the caller's settings:
        # before issue 17.4 passing settings= silently dropped the adapted model.
        settings["settings"] = dataclasses.replace(
            given, acoustic_model=str(model) if model is not None else None)
    return SphinxEngine(grammar=grammar, **settings)
