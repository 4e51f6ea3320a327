"""Export and import of knowledge as a portable file that is safe to take from a stranger.

The file is a gzip-compressed JSON document (plain JSON is read too)::

    {"format": "kille-voice-knowledge", "version": 1, "exported": <unix time>,
     "objects": [{"name": "book", "samples": [{"keypoints": N, "width": 128,
                  "points": <base64 float32 N x 2>, "points_mm": <base64 float32 N x 3>,
                  "descriptors": <base64 float32 N x width>, "view": {...}, "created": t}]}],
     "relation_samples": [{"relation": "left of", "target": "bottle", "landmark": "book",
                           "vector": [dx, dy, dz]}]}

Arrays are raw little-endian float32, so reading one can never run code (no pickle, no eval).
An import reads at most ``ImportLimits`` of everything, checks the whole document against the
layout above and against what the matcher needs (SIFT's 128-wide descriptors, finite values
in SIFT's range, pixel and millimetre positions a Kinect can produce, relation vectors within
the camera's reach), and only then writes it in one transaction: a bad file changes nothing.

Memory: the inflated size is counted while inflating (and a file inflating past 50x its
size is refused then), and the text is parsed once, so an import needs about 2.3x
``max_json_bytes`` at most. Measured on bundles of random 1000-keypoint samples built for
it: 154 MiB of JSON (228 samples, near the 160 MiB limit) imports in 10 s at a peak of
386 MiB resident; 115 MiB peaks at 308 MiB. Tried and dropped: a 1 GiB limit, which let a
1 MB gzip bundle inflate to 6 GB of RSS; 256 MiB, whose largest valid bundle would peak
near 600 MB at that 2.3x; a streaming JSON parser, which needs a package (ijson) the
project does not have, for bundles people export at a few MB.
"""

from __future__ import annotations

import base64
import binascii
import errno
import gzip
import json
import math
import os
import tempfile
import time
import zlib
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from kille_voice.errors import StoreError
from kille_voice.knowledge.store import KnowledgeStore, features_to_blobs, normalize_name
from kille_voice.messages import Features
from kille_voice.language.names import MAX_NAME_LENGTH, terminal_text

FORMAT_NAME = "kille-voice-knowledge"
FORMAT_VERSION = 1
GZIP_MAGIC = b"\x1f\x8b"
# What the matcher can use: SIFT descriptors are 128 floats, which OpenCV writes as
# min(512 * v, 255) of a unit vector, so every value lies in [0, 255].
SIFT_WIDTH = 128
SIFT_VALUE_RANGE = (0.0, 255.0)


@dataclass(frozen=True)
class ImportLimits:
    """The most an import will read; anything larger is refused before it is parsed."""

    max_file_bytes: int = 160 * 1024 * 1024        # on disk (compressed)
    # After decompression. 160 MiB holds ~230 views of 1000 keypoints (~570 of a typical
    # 400); an import's peak memory is about 2.3x the JSON (see the module docstring).
    max_json_bytes: int = 160 * 1024 * 1024
    # A real export inflates about 4.2x (measured: 13 rendered views of a gnome, 620 KB of
    # gzip -> 2.6 MB of JSON); a compression bomb inflates 1000x. Past 50x (and past the
    # floor, so small files are never judged by ratio) the file is refused while inflating,
    # after tens of megabytes instead of max_json_bytes (a 1 MB bomb took 3-6 s to reach it).
    max_inflation_ratio: int = 50
    inflation_floor_bytes: int = 16 * 1024 * 1024
    max_objects: int = 10_000
    max_samples: int = 100_000
    max_keypoints: int = 20_000                    # per sample
    max_width: int = 1024                          # descriptor length
    max_relation_samples: int = 100_000
    max_view_bytes: int = 16 * 1024                # one sample's view metadata as JSON
    max_coordinate: float = 1e7                    # |mm| or |px|; a wall is not 10 km away
    # |dx|, |dy|, |dz| of a relation sample in mm: a Kinect sees 0.5-4.5 m, so two objects
    # in one view are never 20 m apart.
    max_relation_mm: float = 20_000.0
    max_time: float = 1e11                         # a Unix time; year 5138

    def __post_init__(self) -> None:
        for name, value in vars(self).items():
            if not value > 0:
                raise ValueError(f"ImportLimits.{name} must be positive")


def export_bundle(store: KnowledgeStore, path: str | Path,
                  overwrite: bool = False) -> dict[str, int]:
    """Write everything ``store`` knows to ``path``; returns what was written.

    An existing ``path`` is replaced only with ``overwrite``, and a missing folder is never
    created: a typo in the path must not scatter folders or clobber a file.
    """
    path = Path(path)
    _check_destination(path, overwrite)
    by_name: dict[str, list[dict]] = {o.name: [] for o in store.objects(include_empty=True)}
    for sample in store.samples():
        n, width, pts, pts_mm, desc = features_to_blobs(sample.features)
        by_name.setdefault(sample.name, []).append({
            "keypoints": n, "width": width, "points": _b64(pts), "points_mm": _b64(pts_mm),
            "descriptors": _b64(desc), "view": sample.view, "created": sample.created})
    relations = [{"relation": r.relation, "target": r.target, "landmark": r.landmark,
                  "vector": list(r.vector)} for r in store.relation_samples()]
    document = {"format": FORMAT_NAME, "version": FORMAT_VERSION, "exported": time.time(),
                "objects": [{"name": name, "samples": samples}
                            for name, samples in sorted(by_name.items())],
                "relation_samples": relations}
    data = gzip.compress(json.dumps(document, allow_nan=False).encode("utf-8"), mtime=0)
    _write_atomically(path, data, overwrite)
    return {"objects": len(by_name), "samples": sum(len(s) for s in by_name.values()),
            "relation_samples": len(relations), "bytes": len(data)}


def import_bundle(store: KnowledgeStore, path: str | Path,
                  limits: ImportLimits = ImportLimits()) -> dict[str, int]:
    """Add the knowledge in ``path`` to ``store``, all of it or (on any problem) none of it."""
    path = Path(path)
    bundle = read_bundle(path, limits)
    return {"objects": len(bundle.names), **add_bundle(store, bundle)}


def add_bundle(store: KnowledgeStore | None, bundle: "Bundle") -> dict[str, int]:
    """Write a validated bundle; an empty one changes nothing (not even the history)."""
    if bundle.is_empty:
        return {"samples": 0, "skipped_samples": 0, "relation_samples": 0,
                "skipped_relation_samples": 0}
    return store.add_many(bundle.samples, bundle.relation_samples,
                          empty_objects=bundle.names, kind="imported")


@dataclass(frozen=True)
class Bundle:
    """A validated export: ready to write, nothing left to check."""

    names: tuple[str, ...]
    samples: list[tuple[str, Features, dict, float]]
    relation_samples: list[tuple[str, str, str, tuple[float, float, float]]]

    @property
    def is_empty(self) -> bool:
        return not (self.names or self.samples or self.relation_samples)


def read_bundle(path: Path, limits: ImportLimits = ImportLimits()) -> Bundle:
    """Read and validate an export file completely; raises StoreError naming the problem."""
    raw = _read_limited(path, limits)
    try:
        text = raw.decode("utf-8")
        del raw                      # the bytes and the text need not both stay in memory
        document = json.loads(text, object_pairs_hook=_no_duplicate_keys,
                              parse_constant=_no_constants)
        del text
    except (UnicodeDecodeError, ValueError, RecursionError) as exc:
        reason = exc.args[0] if isinstance(exc, _BundleProblem) else "it is not valid JSON"
        raise StoreError(f"{path} is not a kille-voice export ({reason}).") from None
    try:
        return _validate(document, limits)
    except _NewerFormat as newer:
        raise StoreError(f"{path} was exported by a newer kille-voice (format version "
                         f"{newer.args[0]}; this version reads up to {FORMAT_VERSION}); "
                         "upgrade kille-voice to import it.") from None
    except _BundleProblem as problem:
        raise StoreError(f"{path} is not a valid kille-voice export: {problem.args[0]}.") from None
    except StoreError as exc:
        raise StoreError(f"{path} is not a valid kille-voice export: "
                         f"{str(exc).rstrip('.')}.") from None


class _BundleProblem(ValueError):
    """One thing wrong with a document; becomes the end of the StoreError sentence."""


class _NewerFormat(Exception):
    """The document's version is above FORMAT_VERSION."""


def _read_limited(path: Path, limits: ImportLimits) -> bytes | bytearray:
    try:
        size = path.stat().st_size
        if path.is_dir():
            raise StoreError(f"{path} is a folder, not a kille-voice export.")
        if size > limits.max_file_bytes:
            raise StoreError(f"{path} is too large to import ({size} bytes; "
                             f"the limit is {limits.max_file_bytes}).")
        with open(path, "rb") as handle:
            head = handle.read(2)
            handle.seek(0)
            if head != GZIP_MAGIC:
                if size > limits.max_json_bytes:
                    _too_big(path, limits)
                data = handle.read()
                if b"\x00" in data:
                    _not_json(path, "it holds NUL bytes")
                return data
            # Decompress in bounded steps: a small "zip bomb" must not fill memory.
            # Decompress in bounded steps into one buffer: a small "zip bomb" is refused
            # once it has inflated past the limit, never after.
            most = min(limits.max_json_bytes,
                       max(limits.inflation_floor_bytes, limits.max_inflation_ratio * size))
            with gzip.GzipFile(fileobj=handle) as unzip:
                data = bytearray()
                while chunk := unzip.read(1 << 20):
                    if b"\x00" in chunk:
                        _not_json(path, "it holds NUL bytes")
                    if len(data) + len(chunk) > most:
                        if most < limits.max_json_bytes:
                            raise StoreError(
                                f"{path} is not a kille-voice export: it inflates to more than "
                                f"{limits.max_inflation_ratio} times its size, which no export "
                                "does (a compression bomb).")
                        _too_big(path, limits)
                    data += chunk
                return data
    except FileNotFoundError:
        raise StoreError(f"There is no export file {path}.") from None
    except (OSError, EOFError, zlib.error) as exc:
        # gzip raises BadGzipFile (an OSError) or EOFError for a truncated stream.
        reason = "it is truncated" if isinstance(exc, EOFError) else "it cannot be read"
        raise StoreError(f"{path} is not a kille-voice export ({reason}).") from None
    except ValueError:              # "embedded null byte" in the path
        raise StoreError(f"There is no export file {path} (a file name cannot hold a NUL).") from None


def _not_json(path: Path, reason: str):
    # JSON text never holds a raw NUL (even inside strings it must be escaped), and a zero
    # bomb is nothing else: refused at its first megabyte.
    raise StoreError(f"{path} is not a kille-voice export ({reason}, so it is not JSON).")


def _too_big(path: Path, limits: ImportLimits):
    raise StoreError(f"{path} is too large to import (more than {limits.max_json_bytes} "
                     "bytes of data).")


def _no_duplicate_keys(pairs: list[tuple[str, Any]]) -> dict:
    result = {}
    for key, value in pairs:
        if key in result:
            raise _BundleProblem(f"the key {key!r} appears twice")
        result[key] = value
    return result


def _no_constants(token: str) -> None:
    raise _BundleProblem(f"it contains {token}, which is not a number")


# -- validation ------------------------------------------------------------------------------

def _validate(doc: Any, limits: ImportLimits) -> Bundle:
    doc = _mapping(doc, "the document", required={"format", "version", "objects"},
                   optional={"exported", "relation_samples"})
    if doc["format"] != FORMAT_NAME:
        shown = doc["format"] if isinstance(doc["format"], str) else _kind(doc["format"])
        raise _BundleProblem(f"its format is {terminal_text(shown[:40])!r}, not {FORMAT_NAME!r}")
    version = _integer(doc["version"], "version", 1, 10**9)
    if version > FORMAT_VERSION:
        raise _NewerFormat(version)
    if "exported" in doc:
        _number(doc["exported"], "its export time", 0.0, limits.max_time)
    objects = _list(doc["objects"], "objects", limits.max_objects)
    names: list[str] = []
    samples: list[tuple[str, Features, dict, float]] = []
    for i, entry in enumerate(objects):
        where = f"object {i + 1}"
        entry = _mapping(entry, where, required={"name", "samples"})
        name = _name(entry["name"], f"{where}'s name")
        if name in names:
            raise _BundleProblem(f"the object {name!r} appears twice")
        names.append(name)
        entry_samples = _list(entry["samples"], f"{where}'s samples", limits.max_samples)
        if len(samples) + len(entry_samples) > limits.max_samples:
            raise _BundleProblem(f"it holds more than {limits.max_samples} samples")
        for j, sample in enumerate(entry_samples):
            samples.append((name, *_sample(sample, f"sample {j + 1} of {name!r}", limits)))
    relations = []
    known = set(names)
    for i, entry in enumerate(_list(doc.get("relation_samples", []), "relation_samples",
                                    limits.max_relation_samples)):
        where = f"relation sample {i + 1}"
        entry = _mapping(entry, where, required={"relation", "target", "landmark", "vector"})
        relation = _name(entry["relation"], f"{where}'s relation", "relation name")
        target = _name(entry["target"], f"{where}'s target")
        landmark = _name(entry["landmark"], f"{where}'s landmark")
        for role, value in (("target", target), ("landmark", landmark)):
            if value not in known:
                raise _BundleProblem(f"{where}'s {role} {value!r} is not among its objects")
        vector = _list(entry["vector"], f"{where}'s vector", 3)
        if len(vector) != 3:
            raise _BundleProblem(f"{where}'s vector must have three numbers")
        relations.append((relation, target, landmark,
                          tuple(_number(v, f"{where}'s vector", -limits.max_relation_mm,
                                        limits.max_relation_mm) for v in vector)))
    return Bundle(tuple(names), samples, relations)


def _sample(entry: Any, where: str, limits: ImportLimits) -> tuple[Features, dict, float]:
    entry = _mapping(entry, where, required={"keypoints", "width", "points", "points_mm",
                                             "descriptors"}, optional={"view", "created"})
    # Counts first: they fix the arrays' sizes, which are checked before any is decoded.
    n = _integer(entry["keypoints"], f"{where}'s keypoints", 1, limits.max_keypoints)
    width = _integer(entry["width"], f"{where}'s width", 0, limits.max_width)
    if width != SIFT_WIDTH:
        raise _BundleProblem(f"{where}'s descriptors are {width} wide; the matcher compares "
                             f"SIFT descriptors, which are {SIFT_WIDTH} wide")
    points = _floats(entry["points"], (n, 2), f"{where}'s points")
    points_mm = _floats(entry["points_mm"], (n, 3), f"{where}'s points_mm")
    descriptors = _floats(entry["descriptors"], (n, width), f"{where}'s descriptors")
    # Pixel positions and descriptors are always finite; points_mm is NaN where depth was 0.
    for label, array, nan_ok in (("points", points, False), ("points_mm", points_mm, True),
                                 ("descriptors", descriptors, False)):
        values = array[~np.isnan(array)] if nan_ok else array
        if not np.all(np.isfinite(values)) or (values.size and
                                              np.abs(values).max() > limits.max_coordinate):
            raise _BundleProblem(f"{where}'s {label} hold impossible values")
    low, high = SIFT_VALUE_RANGE
    if descriptors.min() < low or descriptors.max() > high:
        raise _BundleProblem(f"{where}'s descriptors lie outside SIFT's range "
                             f"{low:g} to {high:g}")
    view = entry.get("view", {})
    if not isinstance(view, dict):
        raise _BundleProblem(f"{where}'s view must be an object")
    try:
        view_size = len(json.dumps(view))
    except (ValueError, RecursionError):
        raise _BundleProblem(f"{where}'s view cannot be stored") from None
    if view_size > limits.max_view_bytes:
        raise _BundleProblem(f"{where}'s view is larger than {limits.max_view_bytes} bytes")
    created = _number(entry.get("created", time.time()), f"{where}'s time", 0.0,
                      limits.max_time)
    return Features(points, points_mm, descriptors), view, created


def _mapping(value: Any, where: str, required: set[str], optional: set[str] = frozenset()) -> dict:
    if not isinstance(value, dict):
        raise _BundleProblem(f"{where} must be a JSON object, not {_kind(value)}")
    missing = sorted(required - value.keys())
    if missing:
        raise _BundleProblem(f"{where} lacks {', '.join(missing)}")
    extra = sorted(value.keys() - required - optional)
    if extra:
        raise _BundleProblem(f"{where} has unexpected {', '.join(extra)[:80]}")
    return value


def _list(value: Any, where: str, most: int) -> list:
    if not isinstance(value, list):
        raise _BundleProblem(f"{where} must be a list, not {_kind(value)}")
    if len(value) > most:
        raise _BundleProblem(f"{where} has more than {most} entries")
    return value


def _integer(value: Any, where: str, least: int, most: int) -> int:
    # bool is an int to Python, but true is not a count.
    if not isinstance(value, int) or isinstance(value, bool):
        raise _BundleProblem(f"{where} must be a whole number, not {_kind(value)}")
    if not least <= value <= most:
        raise _BundleProblem(f"{where} must be between {least} and {most}")
    return value


def _number(value: Any, where: str, least: float, most: float) -> float:
    if not isinstance(value, (int, float)) or isinstance(value, bool):
        raise _BundleProblem(f"{where} must be a number, not {_kind(value)}")
    # Compare before converting: float() of a 400-digit integer raises OverflowError.
    if not (math.isfinite(value) if isinstance(value, float) else True) \
            or not least <= value <= most:
        raise _BundleProblem(f"{where} holds an impossible number (it must lie between "
                             f"{least:g} and {most:g})")
    return float(value)


def _name(value: Any, where: str, what: str = "name") -> str:
    if not isinstance(value, str):
        raise _BundleProblem(f"{where} must be text, not {_kind(value)}")
    if len(value) > 4 * MAX_NAME_LENGTH:
        raise _BundleProblem(f"{where} is longer than {MAX_NAME_LENGTH} characters")
    try:
        return normalize_name(value, what)
    except StoreError as exc:
        raise _BundleProblem(f"{where}: {str(exc).rstrip('.')}") from None


def _floats(value: Any, shape: tuple[int, int], where: str) -> np.ndarray:
    if not isinstance(value, str):
        raise _BundleProblem(f"{where} must be base64 text, not {_kind(value)}")
    expected = shape[0] * shape[1] * 4
    # Check the length before decoding, so a huge string is refused without work.
    if len(value) != 4 * ((expected + 2) // 3):
        raise _BundleProblem(f"{where} do not hold {shape[0]} x {shape[1]} float32 values")
    try:
        data = base64.b64decode(value, validate=True)
    except (binascii.Error, ValueError):
        raise _BundleProblem(f"{where} are not valid base64") from None
    if len(data) != expected:
        raise _BundleProblem(f"{where} do not hold {shape[0]} x {shape[1]} float32 values")
    return np.frombuffer(data, dtype="<f4").reshape(shape).astype(np.float32)


def _kind(value: Any) -> str:
    return {dict: "an object", list: "a list", str: "text", bool: "true/false",
            type(None): "null", int: "a number", float: "a number"}.get(type(value), "something else")


def _b64(blob: bytes) -> str:
    return base64.b64encode(blob).decode("ascii")


def _check_destination(path: Path, overwrite: bool) -> None:
    """Refuse before any work: a folder, a missing folder, or an existing file to keep."""
    try:
        if path.is_dir():
            raise StoreError(f"{terminal_text(path)} is a folder; give a file name for the export.")
        folder = path.parent if str(path.parent) else Path(".")
        if not folder.is_dir():
            raise StoreError(f"There is no folder {terminal_text(folder)} to write the export "
                             "into; create it first.")
        if path.exists() and not overwrite:
            raise StoreError(f"{terminal_text(path)} already exists; give --force to replace it.")
    except OSError as exc:
        raise StoreError(f"Cannot write the export {terminal_text(path)[:200]} "
                         f"({exc.strerror}).") from None
    except ValueError:              # "embedded null byte"
        raise StoreError(f"Cannot write the export {terminal_text(path)[:200]} "
                         "(a file name cannot hold a NUL).") from None


def _write_atomically(path: Path, data: bytes, overwrite: bool = False) -> None:
    """Write to a temporary file beside ``path`` and rename: never a half-written export.

    Without ``overwrite`` the file is linked into place, which fails if ``path`` appeared
    meanwhile, so even a race never replaces somebody's file.
    """
    _check_destination(path, overwrite)
    folder = path.parent if str(path.parent) else Path(".")
    try:
        fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=folder)
        try:
            with os.fdopen(fd, "wb") as handle:
                handle.write(data)
                handle.flush()
                os.fsync(handle.fileno())
            if overwrite:
                os.replace(tmp, path)
            else:
                try:
                    os.link(tmp, path)
                except OSError as exc:
                    if exc.errno not in (errno.EPERM, errno.ENOTSUP, errno.EOPNOTSUPP):
                        raise
                    # A file system without hard links (FAT, some mounts): checked above.
                    os.replace(tmp, path)
        finally:
            Path(tmp).unlink(missing_ok=True)
    except FileExistsError:
        raise StoreError(f"{terminal_text(path)} already exists; give --force to replace it.") from None
    except OSError as exc:
        raise StoreError(f"Cannot write the export {terminal_text(path)[:200]} "
                         f"({exc.strerror}).") from None
