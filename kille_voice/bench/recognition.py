"""``bench recognition``: the thesis's per-sample loop against the project's matcher.

N objects are learned with K samples each (K views turned across -45..45 degrees, as a
presentation gives them); then F rendered frames, each showing one learned object at a new
place and angle, are recognised by both matchers in the same run (the project's frames
back to back, then the thesis's loop on the same features). Reported: median
milliseconds per frame for matching alone and for the whole frame (segmentation + SIFT +
matching), their ratio, the index build time, memory per stored sample (RSS growth, and
the bytes of the arrays the matcher keeps: ``ObjectMatcher.kept_bytes_``), and (issue 14)
``learn_ms``: from "this is X" (the view's features in hand) until that view can be
recognised, i.e. the sample written to a real KnowledgeStore holding all N objects plus
the matcher's ``add``; ``forget_ms`` likewise for "forget X" of an object learned long
ago, and ``rebuild_ms`` until the background kd-tree rebuild that follows it is swapped in
(recognition goes on meanwhile, with the forgotten rows masked).

The first ``rendered`` objects are rendered and segmented like live frames (about 55 ms a
view). Beyond them, to reach 5,000 objects x 4 views in minutes rather than half an hour,
each further object's views are SIFT of its own generated texture (``sources.synthetic``'s
front face at the scale an object at 850 mm has, squeezed horizontally as the yaw would):
distinct real SIFT descriptors, about 200 a view as rendered ones have, at a fifth of the
cost. They fill the index; the recognised frames are always of rendered objects. Samples
are made once for the largest N and shared by the smaller runs.
"""

from __future__ import annotations

import os
import statistics
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np

from kille_voice.bench.common import resident_bytes, time_ms
from kille_voice.knowledge.store import KnowledgeStore
from kille_voice.messages import Features
from kille_voice.perception.features import FeatureSettings
from kille_voice.perception.match import ObjectMatcher, ThesisMatcher
from kille_voice.perception.pipeline import Perceiver
from kille_voice.sources.synthetic import (CATALOG, SceneObject, TEXTURE_PX_PER_MM,
                                           make_catalog_object, render_scene, texture)

OBJECT_COUNTS = (10, 100, 500)
GOAL = {"objects": 100, "samples": 4, "project_frame_ms_below": 50.0,
        "learn_objects": 1000, "learn_ms_below": 100.0}


@dataclass(frozen=True)
class BenchSettings:
    objects: tuple[int, ...] = OBJECT_COUNTS
    samples: int = 4
    frames: int = 5
    seed: int = 0
    rendered: int = 100         # objects rendered as frames; the rest from their textures
    learns: int = 3             # new objects taught (and the last forgotten) per run
    # The thesis's loop builds one FLANN index per stored sample for every frame: minutes
    # per frame beyond this many objects, so it is left out (its keys are null) above it.
    thesis_max_objects: int = 1000

    def __post_init__(self) -> None:
        if self.rendered < 1 or self.learns < 1 or self.thesis_max_objects < 0:
            raise ValueError("rendered and learns must be at least 1")
        if not self.objects or min(self.objects) < 1 or max(self.objects) > 5000:
            raise ValueError("object counts must be between 1 and 5000")
        if not 1 <= self.samples <= 50:
            raise ValueError("samples per object must be between 1 and 50")
        if not 1 <= self.frames <= 100:
            raise ValueError("frames must be between 1 and 100")


def object_names(count: int) -> list[str]:
    """The thesis's objects first, then generated names (each with its own texture)."""
    names = list(CATALOG)[:count]
    names += [f"object {i:04d}" for i in range(count - len(names))]
    return names


def _yaws(samples: int) -> np.ndarray:
    return np.linspace(-45, 45, samples) if samples > 1 else np.zeros(1)


def texture_views(name: str, samples: int, distance_mm: float = 850.0, fx: float = 525.0):
    """SIFT of ``name``'s generated front texture, scaled and foreshortened to each yaw."""
    settings = FeatureSettings()
    w, h, _ = make_catalog_object(name).size_mm
    face = texture(f"{name}/front", max(8, int(w * TEXTURE_PX_PER_MM)),
                   max(8, int(h * TEXTURE_PX_PER_MM)))
    gray = cv2.cvtColor(np.ascontiguousarray(face), cv2.COLOR_BGR2GRAY)
    scale = fx / distance_mm / TEXTURE_PX_PER_MM
    sift = cv2.SIFT_create(nfeatures=settings.max_keypoints,
                           contrastThreshold=settings.contrast_threshold)
    views = []
    for yaw in _yaws(samples):
        squeeze = float(np.cos(np.radians(yaw)))
        m = settings.margin_px
        warp = np.float32([[scale * squeeze, 0, m], [0, scale, m]])
        size = (int(gray.shape[1] * scale * squeeze) + 2 * m, int(gray.shape[0] * scale) + 2 * m)
        image = cv2.warpAffine(gray, warp, size)
        enlarge = 2.0 if min(image.shape) < settings.small_region_px else 1.0
        if enlarge != 1.0:
            image = cv2.resize(image, None, fx=enlarge, fy=enlarge)
        keypoints, descriptors = sift.detectAndCompute(image, None)
        if descriptors is None:
            continue
        points = np.float32([k.pt for k in keypoints]).reshape(-1, 2) / np.float32(enlarge)
        views.append(Features(points, np.full((len(points), 3), np.nan, np.float32),
                              descriptors.astype(np.float32)))
    return views


def _learn_samples(names, samples, seed, perceiver, rendered: int | None = None):
    yaws = _yaws(samples)
    learned = []
    for i, name in enumerate(names):
        if rendered is not None and i >= rendered:
            learned.extend((name, f) for f in texture_views(name, samples) if len(f))
            continue
        for k, yaw in enumerate(yaws):
            frame = render_scene([SceneObject(name, (0.0, 0.0, 850.0), float(yaw))],
                                 seed=seed + i * 97 + k)
            view = perceiver.perceive(frame)
            index = view.focus()
            if index is not None and len(view.features[index]):
                learned.append((name, view.features[index]))
    return learned


def _learn_and_forget(project, store, perceiver, settings, count, names, say):
    """learn_ms / forget_ms / rebuild_ms on a matcher and store holding ``count`` objects."""
    learn_ms, recognised, forget_ms = [], 0, []
    for j in range(settings.learns):
        name = f"new object {j:02d}"
        shown = perceiver.perceive(render_scene([SceneObject(name, (0.0, 0.0, 850.0))],
                                                seed=settings.seed + 200000 + j)).focus_features()
        again = perceiver.perceive(render_scene([SceneObject(name, (50.0, 20.0, 830.0), 10.0)],
                                                seed=settings.seed + 300000 + j)).focus_features()
        start = time.perf_counter()
        # "this is X": stored on disk, then indexed; recognisable once add returns.
        ids = store.learn_many(name, [shown])
        project.add([(name, shown)], keys=ids)
        learn_ms.append((time.perf_counter() - start) * 1000)
        recognised += project.predict(again).ranked[0].name == name
        say(f"{count} objects: learned {j + 1}/{settings.learns}")
    # Forgetting a new object only shrinks the exact segment; an old one (in the kd-trees)
    # is masked at once and rebuilt away in the background: that is the case timed here.
    old = names[0]
    start = time.perf_counter()
    store.forget(old)
    project.remove_name(old)
    forget_ms.append((time.perf_counter() - start) * 1000)
    hidden = all(s.name != old for s in project.predict(again).ranked)
    start = time.perf_counter()
    project.wait_for_rebuild()
    rebuild_ms = (time.perf_counter() - start) * 1000 + forget_ms[-1]
    return learn_ms, recognised, forget_ms, rebuild_ms, hidden


def run_recognition_bench(settings: BenchSettings = BenchSettings(), progress=None) -> dict:
    say = progress or (lambda text: None)
    perceiver = Perceiver()
    largest = max(settings.objects)
    names = object_names(largest)
    say(f"making {largest} objects x {settings.samples} samples "
        f"({min(largest, settings.rendered)} rendered)")
    all_samples = _learn_samples(names, settings.samples, settings.seed, perceiver,
                                 rendered=settings.rendered)
    rng = np.random.default_rng(settings.seed)
    runs = []
    for count in sorted(set(settings.objects)):
        known = set(names[:count])
        samples = [(n, f) for n, f in all_samples if n in known]
        say(f"{count} objects: fitting")
        rss0 = resident_bytes()
        fit_ms, project = time_ms(ObjectMatcher().fit, samples)
        index_bytes = max(0, resident_bytes() - rss0)
        kept_bytes = project.kept_bytes_     # before learn/forget change the index
        huge_page_bytes = project.huge_page_bytes_
        with_thesis = count <= settings.thesis_max_objects
        thesis = ThesisMatcher().fit(samples) if with_thesis else None
        perceive_ms, thesis_ms, project_ms = [], [], []
        cpu = {"perception": [], "thesis": [], "project": []}
        correct = {"thesis": 0, "project": 0}
        # The project's frames run back to back, as a live stream's do, and the thesis's
        # loop afterwards on the same features: between two frames its 4,000 index
        # builds a frame (20 s at 1,000 objects) left the caches and TLB of the project's
        # next frame cold: its matching took 20.7 and 22.2 ms of CPU (load 9.2, 4.9) in
        # that order, 18.8 and 17.1 (load 6.1, 2.8) in this one, with the same code.
        shown = []
        for f in range(settings.frames):
            name = names[int(rng.integers(0, min(count, settings.rendered)))]
            scene = [SceneObject(name, (float(rng.uniform(-120, 120)), float(rng.uniform(-60, 60)),
                                        float(rng.uniform(780, 900))), float(rng.uniform(-30, 30)))]
            frame = render_scene(scene, seed=settings.seed + 100000 + f)
            ms, view = time_ms(perceiver.perceive, frame, cpu=cpu["perception"])
            perceive_ms.append(ms)
            index = view.focus()
            features = view.features[index]
            ms, result = time_ms(project.predict, features, cpu=cpu["project"])
            project_ms.append(ms)
            correct["project"] += result.name == name
            shown.append((name, features))
            say(f"{count} objects: frame {f + 1}/{settings.frames}")
        for f, (name, features) in enumerate(shown if thesis is not None else ()):
            ms, result = time_ms(thesis.predict, features, cpu=cpu["thesis"])
            thesis_ms.append(ms)
            correct["thesis"] += result.ranked[0].name == name if result.ranked else 0
            say(f"{count} objects: thesis frame {f + 1}/{settings.frames}")
        with tempfile.TemporaryDirectory(prefix="kille-bench-") as tmp:
            with KnowledgeStore(Path(tmp) / "knowledge.db") as store:
                # One transaction for the whole store (seconds, not one commit per view).
                store.add_many([(n, f, {}, 0.0) for n, f in samples], [], skip_duplicates=False)
                say(f"{count} objects: store of {len(samples)} samples built; learning")
                learn_ms, learned_ok, forget_ms, rebuild_ms, hidden = _learn_and_forget(
                    project, store, perceiver, settings, count, names, say)
        descriptor_bytes = sum(f.descriptors.nbytes + f.points.nbytes + f.points_mm.nbytes
                               for _, f in samples)
        med = statistics.median
        thesis_med = med(thesis_ms) if thesis_ms else None
        runs.append({
            "objects": count,
            "samples": len(samples),
            "rendered_objects": min(count, settings.rendered),
            "keypoints_per_sample": round(sum(len(f) for _, f in samples) / max(1, len(samples)), 1),
            "perception_ms": round(med(perceive_ms), 2),
            "thesis_ms": round(thesis_med, 2) if thesis_med is not None else None,
            "project_ms": round(med(project_ms), 2),
            "ratio": round(thesis_med / max(med(project_ms), 1e-6), 1) if thesis_med else None,
            "thesis_frame_ms": (round(med(perceive_ms) + thesis_med, 2)
                                if thesis_med is not None else None),
            "project_frame_ms": round(med(perceive_ms) + med(project_ms), 2),
            "cpu_ms": {k: round(med(v), 2) if v else None for k, v in cpu.items()},
            "fit_ms": round(fit_ms, 1),
            "learn_ms": round(med(learn_ms), 2),
            "learn_ms_max": round(max(learn_ms), 2),
            "learned_recognised": learned_ok,
            "learns": settings.learns,
            "forget_ms": round(med(forget_ms), 2),
            "rebuild_ms": round(rebuild_ms, 1),
            # the forgotten object no longer scored, before its rebuild was swapped in
            "forgotten_hidden": hidden,
            "bytes_per_sample": int(descriptor_bytes / max(1, len(samples))),
            "index_bytes_per_sample": int(index_bytes / max(1, len(samples))),
            # What the matcher itself keeps per view, read from its arrays (kept_bytes_)
            "matcher_bytes_per_sample": int(kept_bytes / max(1, len(project.keys()))),
            # How much of the fitted index was moved to huge pages (MatcherSettings.
            # huge_pages_rows): the search's speed depends on it
            "index_huge_pages_mb": round(huge_page_bytes / 2**20, 1),
            "thesis_correct": correct["thesis"] if with_thesis else None,
            "project_correct": correct["project"],
            "frames": settings.frames,
        })
        del project, thesis
    return {"samples_per_object": settings.samples, "frames": settings.frames,
            "frame_size": [640, 480], "cpus": os.cpu_count(),
            # Timings on a shared machine mean little without the load they ran under.
            "load_average_1min": round(os.getloadavg()[0], 2) if hasattr(os, "getloadavg") else None,
            "runs": runs, "goal": GOAL}


def format_report(report: dict) -> str:
    head = (f"{'objects':>7} {'samples':>7} {'thesis ms':>10} {'project ms':>10} {'ratio':>7} "
            f"{'frame ms':>9} {'fit ms':>8} {'learn ms':>9} {'forget ms':>9} {'B/sample':>9} "
            f"{'correct t/p':>11}")

    def num(value, spec):
        return format(value, spec) if value is not None else format("-", spec.split(".")[0][:3])
    lines = [f"Recognition of one 640x480 frame, {report['samples_per_object']} samples per "
             f"object, median of {report['frames']} frames (frame ms = perception + project "
             "matcher):", head]
    for r in report["runs"]:
        thesis_correct = r["thesis_correct"] if r["thesis_correct"] is not None else "-"
        lines.append(f"{r['objects']:>7} {r['samples']:>7} {num(r['thesis_ms'], '>10.1f')} "
                     f"{r['project_ms']:>10.2f} {num(r['ratio'], '>7.1f')} "
                     f"{r['project_frame_ms']:>9.1f} {r['fit_ms']:>8.0f} {r['learn_ms']:>9.1f} "
                     f"{r['forget_ms']:>9.1f} "
                     f"{r['bytes_per_sample'] + r['index_bytes_per_sample']:>9} "
                     f"{thesis_correct:>5}/{r['project_correct']:<5}")
    goal = report["goal"]
    if report.get("load_average_1min") is not None:
        lines.append(f"Load average {report['load_average_1min']} on {report['cpus']} CPUs.")
    lines.append(f"Goal: under {goal['project_frame_ms_below']:g} ms per frame at "
                 f"{goal['objects']} objects x {goal['samples']} samples; learning under "
                 f"{goal['learn_ms_below']:g} ms at {goal['learn_objects']} objects.")
    return "\n".join(lines)
