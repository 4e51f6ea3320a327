"""``kille-voice learn``, ``recognize``, ``scene render|catalog`` and ``bench recognition``.

FRAME arguments are frame prefixes (``PREFIX`` of ``PREFIX.rgb.png`` + ``PREFIX.depth.png``)
or directories of frames. For ``learn`` a directory is one presentation of the object (the
tutor turning it) and the views worth keeping are chosen automatically; for ``recognize``
a directory is several frames of one scene, recognised together (the thesis's evaluation
mode used 10 frames).
"""

from __future__ import annotations

import argparse
import json
import math
from dataclasses import dataclass
from pathlib import Path

from kille_voice.config import default_db_path
from kille_voice.dialogue.replies import phrase
from kille_voice.errors import ErrorCode, KilleError, PerceptionError
from kille_voice.frames import MAX_FRAMES, iter_frames, shown_path, write_frame
from kille_voice.knowledge.store import KnowledgeStore, normalize_name
from kille_voice.perception.describe import Appearance, BackGuesser, appearance
from kille_voice.perception.match import ObjectMatcher, ThesisMatcher
from kille_voice.sources import studio
from kille_voice.sources.synthetic import CATALOG, SceneObject, render_scene


def register(groups) -> None:
    p = groups.root.add_parser("learn", help="learn an object from recorded frames")
    p.add_argument("name", metavar="NAME", help="what the object is called")
    p.add_argument("frames", nargs="+", metavar="FRAME", help="frame prefix or directory")
    _db_and_band(p)
    p.add_argument("--all-frames", action="store_true",
                   help="store every frame of a directory instead of the chosen views "
                        "(a directory holds at most 300 frames)")
    p.add_argument("--max-views", type=int, default=5,
                   help="most views kept from one presentation (default 5)")
    p.add_argument("--json", action="store_true", help="print JSON")
    p.set_defaults(func=_learn)

    p = groups.root.add_parser("recognize", help="say what the objects in recorded frames are")
    p.add_argument("frames", nargs="+", metavar="FRAME", help="frame prefix or directory")
    _db_and_band(p)
    p.add_argument("--matcher", choices=("project", "thesis"), default="project",
                   help="the project's recogniser (default) or the thesis's Algorithm 1")
    p.add_argument("--json", action="store_true", help="print JSON")
    p.set_defaults(func=_recognize)

    scene = groups.root.add_parser("scene", help="render synthetic RGB-D frames")
    scene_sub = scene.add_subparsers(dest="scene_command", metavar="ACTION")
    scene.set_defaults(func=lambda args: scene.print_help() or 2)
    p = scene_sub.add_parser(
        "render", help="write a rendered scene as PREFIX.rgb.png + PREFIX.depth.png",
        description="Render objects in front of a wall as a Kinect would see them. "
                    "Positions are camera mm (x right, y down, z forward); yaw in degrees.")
    p.add_argument("--out", required=True, metavar="PREFIX",
                   help="frame prefix to write (with --turn: a directory of frames)")
    p.add_argument("--object", action="append", required=True, metavar="NAME@X,Y,Z[,YAW]",
                   dest="objects", help="an object to place, e.g. book@0,0,850,30 (repeatable)")
    p.add_argument("--seed", type=int, default=0, help="noise seed (default 0)")
    p.add_argument("--no-noise", action="store_true", help="no sensor noise or shadow holes")
    p.add_argument("--turn", metavar="FROM:TO:N",
                   help="a presentation: N frames turning every object from FROM to TO "
                        "degrees, e.g. --turn=-60:60:13 (write = when FROM is negative)")
    p.add_argument("--width", type=int, default=640)
    p.add_argument("--height", type=int, default=480)
    p.set_defaults(func=_render)
    p = scene_sub.add_parser("catalog", help="the objects the renderer knows, with shapes and sizes")
    p.add_argument("--json", action="store_true", help="print JSON")
    p.set_defaults(func=_catalog)
    studio.add_parser(scene_sub)      # the second, independent renderer (held-out scenes)

    p = groups.bench.add_parser(
        "recognition", help="thesis matcher vs the project's, 10/100/500 objects",
        description="Learn N rendered objects with K samples each, then time recognition of "
                    "rendered frames with the thesis's per-sample loop and the project's "
                    "indexed matcher in the same run.")
    p.add_argument("--objects", default="10,100,500", metavar="N[,N...]",
                   help="object counts to run (default 10,100,500)")
    p.add_argument("--samples", type=int, default=4, metavar="K", help="samples per object")
    p.add_argument("--frames", type=int, default=5, help="timed frames per run (default 5)")
    p.add_argument("--json", action="store_true", help="print JSON")
    p.set_defaults(func=_bench)


def _db_and_band(p: argparse.ArgumentParser) -> None:
    p.add_argument("--db", help="knowledge database (default: KILLE_DB or the data folder)")
    p.add_argument("--near", type=float, default=700.0, metavar="MM",
                   help="nearest distance of shown objects (default 700 mm)")
    p.add_argument("--far", type=float, default=1000.0, metavar="MM",
                   help="farthest distance of shown objects (default 1000 mm)")


def _perceiver(args):
    from kille_voice.perception.pipeline import Perceiver  # lazy: heavy (SciPy)
    from kille_voice.perception.segment import DepthBand  # lazy: heavy (SciPy)
    try:
        band = DepthBand(args.near, args.far)
    except ValueError as exc:
        raise KilleError(f"--near/--far: {exc}.") from None
    return Perceiver(band=band)


def _nothing_seen(where: str, perceiver):
    band = perceiver.band
    # The command line names the frame; the code and the band are there for anyone else.
    return PerceptionError(f"I don't see anything between {band.near_mm / 10:g} and "
                           f"{band.far_mm / 10:g} cm in {where}.",
                           code=ErrorCode.PERCEPTION_NOTHING_IN_BAND,
                           near_cm=band.near_mm / 10, far_cm=band.far_mm / 10)


@dataclass(frozen=True, eq=False)
class _Seen:
    """What one frame showed, without the frame: its images and masks are dropped as soon as
    the frame is perceived, so a folder costs its features, not its pixels (issue 16: a
    folder of 10,000 frames grew by 60 MB/s)."""

    prefix: Path
    regions: list[dict]              # Region.to_dict(): bbox, centroid_mm, area
    features: list
    focus: int | None
    # the focus region's appearance (describe.Appearance.to_dict: sizes, shape, colours),
    # taken before the pixels go; a learned view keeps it for the back guess
    focus_appearance: dict | None = None
    # every region's, in the order of ``regions`` (``recognize`` of one frame asks each one
    # the back guess); None where only the focus region's was taken
    appearances: tuple[Appearance | None, ...] | None = None


def _views_of(arg: str, perceiver, every_appearance: bool = False) -> list[_Seen]:
    """What every frame of one FRAME argument shows, read and perceived one frame at a time
    (at most frames.MAX_FRAMES of them); FrameError on bad files. ``every_appearance``: each
    region's appearance is kept, not only the focus region's (6-12 ms a region)."""
    seen = []
    for prefix, frame in iter_frames(arg):
        view = perceiver.perceive(frame)
        index = view.focus()
        every = tuple(appearance(frame, r, f) for r, f in zip(view.regions, view.features)) \
            if every_appearance else None
        described = (every[index] if every is not None else
                     appearance(frame, view.regions[index], view.features[index])) \
            if index is not None else None
        seen.append(_Seen(prefix, [r.to_dict() for r in view.regions], list(view.features),
                          index, described.to_dict() if described is not None else None,
                          every))
        del frame, view
    return seen


# ---------------------------------------------------------------------------- learn

def _learn(args) -> int:
    from kille_voice.perception.views import (  # lazy: heavy (SciPy)
        ViewSettings, select_view_indices)

    name = normalize_name(args.name)
    if not 1 <= args.max_views <= MAX_FRAMES:
        raise KilleError(f"--max-views must be between 1 and {MAX_FRAMES}.")
    perceiver = _perceiver(args)
    # Everything is read and checked before the store is touched: a bad frame anywhere
    # leaves the knowledge exactly as it was.
    planned = []        # (features, view metadata)
    for arg in args.frames:
        views = _views_of(arg, perceiver)
        usable = []
        for view in views:
            prefix, index = view.prefix, view.focus
            if index is None:
                if len(views) == 1:
                    raise _nothing_seen(shown_path(prefix), perceiver)
                continue
            features = view.features[index]
            if len(features) < perceiver.min_keypoints:
                if len(views) == 1:
                    raise PerceptionError(
                        f"I can't see enough detail on the object in {shown_path(prefix)} "
                        f"({len(features)} keypoints, I need {perceiver.min_keypoints}).",
                        code=ErrorCode.PERCEPTION_TOO_LITTLE_DETAIL,
                        keypoints=len(features), needed=perceiver.min_keypoints)
                continue
            usable.append((prefix, view.regions[index], features, len(view.regions),
                           view.focus_appearance))
        if not usable:
            raise PerceptionError(f"I can't see enough detail on an object in any frame of "
                                  f"{shown_path(arg)}.",
                                  code=ErrorCode.PERCEPTION_TOO_LITTLE_DETAIL,
                                  needed=perceiver.min_keypoints)
        if len(views) == 1 or args.all_frames:
            chosen = range(len(usable))
        else:
            chosen = select_view_indices([u[2] for u in usable],
                                         ViewSettings(max_views=args.max_views))
        for i in chosen:
            prefix, region, features, seen, described = usable[i]
            meta = {"source": str(prefix), "bbox": list(region["bbox"]),
                    "objects_in_view": seen, "centroid_mm": list(region["centroid_mm"]),
                    "presentation": str(arg) if len(views) > 1 else None,
                    "frames_in_presentation": len(views)}
            if described is not None:
                meta["appearance"] = described
            planned.append((features, meta))
    # Every view of every FRAME argument in ONE transaction (learn_many): a learn killed
    # half-way leaves none of its views, never the first one or two (issue 16).
    with KnowledgeStore(default_db_path(args.db)) as store:
        ids = store.learn_many(name, [f for f, _ in planned], [v for _, v in planned])
        total = len(store.samples(name))
    if args.json:
        print(json.dumps({"name": name, "learned": len(ids), "sample_ids": ids,
                          "samples": total,
                          "views": [{"source": v["source"], "keypoints": len(f)}
                                    for f, v in planned]}, indent=2))
    else:
        sources = ", ".join(_learned_view(f, v) for f, v in planned)
        print(f"Learned {name}: {len(ids)} new sample{'s' * (len(ids) != 1)} "
              f"({total} in all) from {sources}.")
    return 0


def _learned_view(features, view: dict) -> str:
    text = f"{shown_path(Path(view['source']).name)} ({len(features)} keypoints"
    if view["objects_in_view"] > 1:
        x, y, z = (round(c) for c in view["centroid_mm"])
        text += (f"; of {view['objects_in_view']} objects seen, the one in the middle "
                 f"at ({x}, {y}, {z}) mm")
    return text + ")"


# ---------------------------------------------------------------------------- recognize

def _matcher(kind: str, samples):
    matcher = ThesisMatcher() if kind == "thesis" else ObjectMatcher()
    return matcher.fit(samples)


def _recognize(args) -> int:
    perceiver = _perceiver(args)

    scenes = []
    for arg in args.frames:
        views = _views_of(arg, perceiver, every_appearance=True)
        if not any(v.regions for v in views):
            raise _nothing_seen(shown_path(arg), perceiver)
        scenes.append((arg, views))
    path = default_db_path(args.db)
    if not path.exists():
        raise KilleError(f"there is no knowledge database at {path} yet; "
                         "teach objects first with kille-voice learn.")
    with KnowledgeStore(path, create=False) as store:
        stored = store.samples()
    samples = [(s.name, s.features) for s in stored]
    if not samples:
        raise KilleError(f"the knowledge database {path} holds no objects yet; "
                         "teach some with kille-voice learn.")
    matcher = _matcher(args.matcher, samples)
    # As in the dialogue, an object no stored view matches is given the taught name whose
    # stored views look like it (size, shape, colours) as a guess, said as one: the thesis's
    # matcher gives none.
    guesser = BackGuesser([(s.name, Appearance.from_dict(s.view.get("appearance")))
                           for s in stored]) if args.matcher != "thesis" else None
    del stored
    results = []
    for arg, views in scenes:
        if len(views) == 1:
            view = views[0]
            for region, features, looks in zip(view.regions, view.features, view.appearances):
                results.append({"frame": str(view.prefix), "frames": 1, "region": region,
                                "keypoints": len(features),
                                "recognition": _with_back_guess(
                                    _predict(matcher, [features], perceiver), guesser, looks)})
        else:
            # Several frames of one scene: the object of interest in each, scores averaged.
            focus = [(v, v.focus) for v in views if v.regions]
            features = [v.features[i] for v, i in focus]
            last_view, last_index = focus[-1]
            results.append({"frame": str(arg), "frames": len(features),
                            "region": last_view.regions[last_index],
                            "keypoints": int(sum(len(f) for f in features) / len(features)),
                            "recognition": _with_back_guess(
                                _predict(matcher, features, perceiver), guesser,
                                last_view.appearances[last_index])})
    if args.json:
        print(json.dumps({"matcher": args.matcher, "objects": len({n for n, _ in samples}),
                          "samples": len(samples), "results": results}, indent=2))
        return 0
    for result in results:
        print(_describe(result))
    return 0


def _predict(matcher, features_list, perceiver) -> dict:
    usable = [f for f in features_list if len(f) >= perceiver.min_keypoints]
    if not usable:
        return {"ranked": [], "verdict": "too_little_detail", "margin": 0.0, "matches": 0}
    if len(usable) == 1:
        return matcher.predict(usable[0]).to_dict()
    return matcher.predict_frames(usable).to_dict()


def _with_back_guess(recognition: dict, guesser: BackGuesser | None,
                     looks: Appearance | None) -> dict:
    """``recognition`` (``Recognition.to_dict``) with ``back_guess``: the taught name an
    unknown object may be, seen from a side never shown, or None."""
    guess = guesser.guess(looks) if (guesser is not None and len(guesser)
                                     and recognition["verdict"] == "unknown") else None
    return {**recognition, "back_guess": guess}


def _describe(result: dict) -> str:
    x, y, z = (round(c) for c in result["region"]["centroid_mm"])
    where = shown_path(result["frame"]) + (f" ({result['frames']} frames)"
                                           if result["frames"] > 1 else "")
    head = f"{where}: object at ({x}, {y}, {z}) mm"
    rec = result["recognition"]
    if rec["verdict"] == "too_little_detail":
        return f"{head}: I can't see enough detail ({result['keypoints']} keypoints)."
    ranked = rec["ranked"]
    if rec["verdict"] == "known":
        best = ranked[0]
        return (f"{head}: {best['name']} (score {best['score']:.3f}, margin {rec['margin']:.3f}, "
                f"{rec['matches']} matches)")
    if rec.get("back_guess"):
        return f"{head}: {phrase('back_guess', name=rec['back_guess'])}"
    guess = f"; best guess {ranked[0]['name']} ({ranked[0]['score']:.3f})" \
        if ranked and ranked[0]["score"] > 0 else ""
    return f"{head}: I don't know this object{guess}."


# ---------------------------------------------------------------------------- scene

def parse_object_spec(spec: str):
    """``NAME@X,Y,Z[,YAW]`` -> SceneObject; KilleError naming the spec when it is wrong."""
    name, at, place = spec.rpartition("@")
    problem = f"--object expects NAME@X,Y,Z[,YAW] (mm, degrees), got {spec!r}"
    if not at or not name.strip():
        raise KilleError(f"{problem}.")
    try:
        numbers = [float(v) for v in place.split(",")]
    except ValueError:
        raise KilleError(f"{problem}.") from None
    if len(numbers) not in (3, 4) or not all(math.isfinite(v) for v in numbers):
        raise KilleError(f"{problem}.")
    try:
        return SceneObject(name.strip(), tuple(numbers[:3]), numbers[3] if len(numbers) == 4 else 0.0)
    except ValueError as exc:
        raise KilleError(f"--object {spec!r}: {exc}.") from None


def parse_turn(spec: str) -> list[float]:
    """``FROM:TO:N`` -> N yaw offsets from FROM to TO degrees (inclusive)."""
    parts = spec.split(":")
    problem = f"--turn expects FROM:TO:N (degrees and a frame count from 1 to 1000), got {spec!r}."
    if len(parts) != 3:
        raise KilleError(problem)
    try:
        start, stop, count = float(parts[0]), float(parts[1]), int(parts[2])
    except ValueError:
        raise KilleError(problem) from None
    if not (1 <= count <= 1000 and math.isfinite(start) and math.isfinite(stop)):
        raise KilleError(problem)
    if count == 1:
        return [start]
    return [start + (stop - start) * i / (count - 1) for i in range(count)]


def _render(args) -> int:
    from dataclasses import replace

    objects = [parse_object_spec(s) for s in args.objects]
    turns = parse_turn(args.turn) if args.turn else None
    if not (16 <= args.width <= 4096 and 16 <= args.height <= 4096):
        raise KilleError("--width and --height must be between 16 and 4096 pixels.")
    written = []
    for i, offset in enumerate(turns if turns is not None else [0.0]):
        scene = [replace(o, yaw_deg=o.yaw_deg + offset) for o in objects]
        frame = render_scene(scene, seed=args.seed + i, noise=not args.no_noise,
                             width=args.width, height=args.height)
        prefix = Path(args.out) / f"frame_{i:03d}" if turns is not None else Path(args.out)
        write_frame(frame, prefix, metadata={"scene": [o.to_dict() for o in scene],
                                             "seed": args.seed + i})
        written.append(prefix)
    if turns is None:
        print(f"Wrote {written[0]}.rgb.png and {written[0]}.depth.png.")
    else:
        print(f"Wrote {len(written)} frames to {args.out}/ (yaw {turns[0]:+g} to {turns[-1]:+g} degrees).")
    return 0


def _catalog(args) -> int:
    rows = [{"name": n, "shape": e.shape, "size_mm": list(e.size_mm)} for n, e in CATALOG.items()]
    if args.json:
        print(json.dumps(rows, indent=2))
    else:
        for row in rows:
            w, h, d = row["size_mm"]
            print(f"{row['name']:<10} {row['shape']:<8} {w:g} x {h:g} x {d:g} mm")
    return 0


# ---------------------------------------------------------------------------- bench

def _bench(args) -> int:
    from kille_voice.bench.recognition import (  # lazy: heavy (SciPy)
        BenchSettings, format_report, run_recognition_bench)

    try:
        counts = tuple(int(v) for v in str(args.objects).split(","))
        settings = BenchSettings(objects=counts, samples=args.samples, frames=args.frames)
    except ValueError as exc:
        raise KilleError(f"bench recognition: {exc}; --objects takes counts like 10,100,500.") from None
    report = run_recognition_bench(settings)
    print(json.dumps(report, indent=2) if args.json else format_report(report))
    return 0
