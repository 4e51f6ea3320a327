"""``bench recognition``: the thesis's per-sample loop against the project's matcher.

N rendered objects are learned with K samples each (K views turned across -45..45
degrees, as a presentation gives them); then F rendered frames, each showing one learned
object at a new place and angle, are recognised by both matchers in the same run. Reported:
median milliseconds per frame for matching alone and for the whole frame (segmentation +
SIFT + matching), their ratio, the index build time, and memory per stored sample.
Samples are rendered once for the largest N and shared by the smaller runs.
"""

from __future__ import annotations

import os
import statistics
import time
from dataclasses import dataclass

import numpy as np

from kille_voice.bench.memory import resident_bytes

OBJECT_COUNTS = (10, 100, 500)
GOAL = {"objects": 100, "samples": 4, "project_frame_ms_below": 50.0}


@dataclass(frozen=True)
class BenchSettings:
    objects: tuple[int, ...] = OBJECT_COUNTS
    samples: int = 4
    frames: int = 5
    seed: int = 0

    def __post_init__(self) -> None:
        if not self.objects or min(self.objects) < 1 or max(self.objects) > 5000:
            raise ValueError("object counts must be between 1 and 5000")
        if not 1 <= self.samples <= 50:
            raise ValueError("samples per object must be between 1 and 50")
        if not 1 <= self.frames <= 100:
            raise ValueError("frames must be between 1 and 100")


def object_names(count: int) -> list[str]:
    """The thesis's objects first, then generated names (each with its own texture)."""
    from kille_voice.sources.synthetic import CATALOG
    names = list(CATALOG)[:count]
    names += [f"object {i:04d}" for i in range(count - len(names))]
    return names


def _learn_samples(names, samples, seed, perceiver):
    from kille_voice.sources.synthetic import SceneObject, render_scene
    yaws = np.linspace(-45, 45, samples) if samples > 1 else np.zeros(1)
    learned = []
    for i, name in enumerate(names):
        for k, yaw in enumerate(yaws):
            frame = render_scene([SceneObject(name, (0.0, 0.0, 850.0), float(yaw))],
                                 seed=seed + i * 97 + k)
            view = perceiver.perceive(frame)
            index = view.focus()
            if index is not None and len(view.features[index]):
                learned.append((name, view.features[index]))
    return learned


def _time_ms(fn, *args, cpu: list | None = None):
    start, start_cpu = time.perf_counter(), time.process_time()
    result = fn(*args)
    if cpu is not None:
        # CPU time as well: on a shared machine wall time mostly measures the neighbours.
        cpu.append((time.process_time() - start_cpu) * 1000)
    return (time.perf_counter() - start) * 1000, result


def run_recognition_bench(settings: BenchSettings = BenchSettings(), progress=None) -> dict:
    from kille_voice.perception.match import ObjectMatcher, ThesisMatcher
    from kille_voice.perception.pipeline import Perceiver
    from kille_voice.sources.synthetic import SceneObject, render_scene

    say = progress or (lambda text: None)
    perceiver = Perceiver()
    largest = max(settings.objects)
    names = object_names(largest)
    say(f"rendering and learning {largest} objects x {settings.samples} samples")
    all_samples = _learn_samples(names, settings.samples, settings.seed, perceiver)
    rng = np.random.default_rng(settings.seed)
    runs = []
    for count in sorted(set(settings.objects)):
        known = set(names[:count])
        samples = [(n, f) for n, f in all_samples if n in known]
        say(f"{count} objects: fitting")
        rss0 = resident_bytes()
        fit_ms, project = _time_ms(ObjectMatcher().fit, samples)
        index_bytes = max(0, resident_bytes() - rss0)
        thesis = ThesisMatcher().fit(samples)
        perceive_ms, thesis_ms, project_ms = [], [], []
        cpu = {"perception": [], "thesis": [], "project": []}
        correct = {"thesis": 0, "project": 0}
        for f in range(settings.frames):
            name = names[int(rng.integers(0, count))]
            scene = [SceneObject(name, (float(rng.uniform(-120, 120)), float(rng.uniform(-60, 60)),
                                        float(rng.uniform(780, 900))), float(rng.uniform(-30, 30)))]
            frame = render_scene(scene, seed=settings.seed + 100000 + f)
            ms, view = _time_ms(perceiver.perceive, frame, cpu=cpu["perception"])
            perceive_ms.append(ms)
            index = view.focus()
            features = view.features[index]
            ms, result = _time_ms(project.predict, features, cpu=cpu["project"])
            project_ms.append(ms)
            correct["project"] += result.name == name
            ms, result = _time_ms(thesis.predict, features, cpu=cpu["thesis"])
            thesis_ms.append(ms)
            correct["thesis"] += result.ranked[0].name == name if result.ranked else 0
            say(f"{count} objects: frame {f + 1}/{settings.frames}")
        descriptor_bytes = sum(f.descriptors.nbytes + f.points.nbytes + f.points_mm.nbytes
                               for _, f in samples)
        med = statistics.median
        runs.append({
            "objects": count,
            "samples": len(samples),
            "keypoints_per_sample": round(sum(len(f) for _, f in samples) / max(1, len(samples)), 1),
            "perception_ms": round(med(perceive_ms), 2),
            "thesis_ms": round(med(thesis_ms), 2),
            "project_ms": round(med(project_ms), 2),
            "ratio": round(med(thesis_ms) / max(med(project_ms), 1e-6), 1),
            "thesis_frame_ms": round(med(perceive_ms) + med(thesis_ms), 2),
            "project_frame_ms": round(med(perceive_ms) + med(project_ms), 2),
            "cpu_ms": {k: round(med(v), 2) for k, v in cpu.items()},
            "fit_ms": round(fit_ms, 1),
            "bytes_per_sample": int(descriptor_bytes / max(1, len(samples))),
            "index_bytes_per_sample": int(index_bytes / max(1, len(samples))),
            "thesis_correct": correct["thesis"],
            "project_correct": correct["project"],
            "frames": settings.frames,
        })
    return {"samples_per_object": settings.samples, "frames": settings.frames,
            "frame_size": [640, 480], "cpus": os.cpu_count(),
            # Timings on a shared machine mean little without the load they ran under.
            "load_average_1min": round(os.getloadavg()[0], 2) if hasattr(os, "getloadavg") else None,
            "runs": runs, "goal": GOAL}


def format_report(report: dict) -> str:
    head = (f"{'objects':>7} {'samples':>7} {'thesis ms':>10} {'project ms':>10} {'ratio':>7} "
            f"{'frame ms':>9} {'fit ms':>8} {'B/sample':>9} {'correct t/p':>11}")
    lines = [f"Recognition of one 640x480 frame, {report['samples_per_object']} samples per "
             f"object, median of {report['frames']} frames (frame ms = perception + project "
             "matcher):", head]
    for r in report["runs"]:
        lines.append(f"{r['objects']:>7} {r['samples']:>7} {r['thesis_ms']:>10.1f} "
                     f"{r['project_ms']:>10.2f} {r['ratio']:>7.1f} {r['project_frame_ms']:>9.1f} "
                     f"{r['fit_ms']:>8.0f} {r['bytes_per_sample'] + r['index_bytes_per_sample']:>9} "
                     f"{r['thesis_correct']:>5}/{r['project_correct']:<5}")
    goal = report["goal"]
    if report.get("load_average_1min") is not None:
        lines.append(f"Load average {report['load_average_1min']} on {report['cpus']} CPUs.")
    lines.append(f"Goal: under {goal['project_frame_ms_below']:g} ms per frame at "
                 f"{goal['objects']} objects x {goal['samples']} samples.")
    return "\n".join(lines)
