"""``kille-voice eval objects`` and ``kille-voice eval report``."""

from __future__ import annotations

import json
import sys
import tempfile
from contextlib import contextmanager
from typing import Any, Iterator

from kille_voice.errors import KilleError
from kille_voice.eval.dataset import (ObjectDataset, SyntheticSettings, check_protocol,
                                      synthetic_views, write_synthetic_dataset)
from kille_voice.sources.studio import write_dataset

PROTOCOL_CHOICES = ("baseline", "rotation", "category")


def register(groups: Any) -> None:
    objects = groups.eval.add_parser(
        "objects", help="object recognition: the thesis's baseline, rotation and category tests",
        description="Score matrix (thesis Table 4 layout: rows shown, columns scored), "
                    "correct-next per object and accuracy, for kille-voice's recogniser and "
                    "the thesis's Algorithm 1 side by side, on a dataset directory or on "
                    "rendered frames. The rotation protocol also counts never-taught "
                    "objects named (JSON key \"unknown\", kille-voice's recogniser): each "
                    "object left out of the taught set in turn, how many of its test views "
                    "got a name instead of \"unknown\" (left_out); and only one object "
                    "taught in turn, how many of the other objects' test views were named "
                    "as it (one_taught).")
    source = objects.add_mutually_exclusive_group(required=True)
    source.add_argument("--dataset", metavar="DIR",
                        help="a directory DIR/<object>/<view>.rgb.png + .depth.png "
                             "(views round1-4, test1-4, turnNN, yaw000-yaw315, otherN)")
    source.add_argument("--synthetic", action="store_true",
                        help="render the thesis's ten objects and evaluate on them")
    source.add_argument("--studio", action="store_true",
                        help="render the second scene generator's ten objects "
                             "(sources/studio.py: its own lighting, room, camera height and "
                             "textures, no code shared with --synthetic) and evaluate on them")
    source.add_argument("--both", action="store_true",
                        help="evaluate on --synthetic and on --studio and print them side by side")
    # Validated in the handler (not argparse choices) so a bad name gets our one sentence.
    objects.add_argument("--protocol", default="baseline", metavar="baseline|rotation|category",
                         help="baseline (default), rotation (with the never-taught-objects "
                              "counts) or category")
    objects.add_argument("--seed", type=int, default=0, help="seed of the synthetic dataset")
    objects.add_argument("--keep", metavar="DIR",
                         help="with --synthetic or --studio: write the rendered dataset here "
                              "and keep it")
    objects.add_argument("--json", action="store_true", help="print JSON")
    objects.set_defaults(func=run_objects)

    report = groups.eval.add_parser(
        "report", help="run every evaluation; write Markdown/CSV tables and PNG plots",
        description="Runs the object protocols, relation and agreement evaluations and the "
                    "ASR benchmark (when it can run) and writes the tables as Markdown and CSV "
                    "and the figures as PNG into DIR (DIR/report.md is the index).")
    report.add_argument("dir", metavar="DIR", help="output directory (created if needed)")
    report.add_argument("--dataset", metavar="DIR",
                        help="object dataset directory (default: render the synthetic one)")
    report.add_argument("--protocols", default=",".join(PROTOCOL_CHOICES), metavar="LIST",
                        help="comma-separated protocols (default: all three)")
    report.add_argument("--relations-data", metavar="FILE.tsv",
                        help="relation samples in the thesis Table 25 layout "
                             "(default: the checkout's tests/data copy when present)")
    report.add_argument("--judgements", metavar="FILE.tsv",
                        help="judgements in the thesis Table 24 layout "
                             "(default: the checkout's tests/data copy when present)")
    report.add_argument("--asr-json", metavar="FILE",
                        help="use this saved `bench asr --json` output instead of running it")
    report.add_argument("--no-asr", action="store_true", help="leave the ASR benchmark out")
    report.add_argument("--seed", type=int, default=0, help="seed of the synthetic data")
    report.set_defaults(func=run_report)


@contextmanager
def _dataset(args: Any) -> Iterator[Any]:
    """The dataset to evaluate: the user's directory, or a rendered one (temporary unless
    --keep names a directory)."""
    if args.dataset:
        yield ObjectDataset.open(args.dataset)
        return
    if getattr(args, "studio", False):
        if args.keep:
            yield ObjectDataset.open(write_dataset(args.keep, args.protocol, seed=args.seed))
            return
        with tempfile.TemporaryDirectory(prefix="kille-eval-studio-") as tmp:
            yield ObjectDataset.open(write_dataset(tmp, args.protocol, seed=args.seed))
        return
    settings = SyntheticSettings(protocols=(args.protocol,), seed=args.seed)
    if args.keep:
        yield write_synthetic_dataset(args.keep, settings, progress=_bar_step("rendering", settings))
        return
    with tempfile.TemporaryDirectory(prefix="kille-eval-") as tmp:
        yield write_synthetic_dataset(tmp, settings, progress=_bar_step("rendering", settings))


def _bar_step(what: str, settings: Any):
    return _progress(what, len(synthetic_views(settings)))


def _progress(what: str, total: int):
    """A tqdm bar on stderr (quiet when stderr is not a terminal); returns its update."""
    from tqdm import tqdm
    bar = tqdm(total=total, desc=what, unit="view", leave=False, file=sys.stderr,
               disable=not sys.stderr.isatty())
    def step(n: int = 1) -> None:
        bar.update(n)
        if bar.n >= total:
            bar.close()
    return step


def _evaluate(args: Any) -> dict:
    from kille_voice.eval.objects import protocol_views, run_protocol  # lazy: heavy (SciPy)
    with _dataset(args) as dataset:
        dataset.check(args.protocol)
        result = run_protocol(dataset, args.protocol,
                              progress=_progress(args.protocol, protocol_views(dataset, args.protocol)))
        data = result.to_dict()
        if not args.dataset:
            generator = "studio" if getattr(args, "studio", False) else "synthetic"
            data["dataset"] = generator if not args.keep else str(args.keep)
    return data


def run_objects(args: Any) -> int:
    from argparse import Namespace

    check_protocol(args.protocol)          # before rendering or reading anything
    if not getattr(args, "both", False):
        data = _evaluate(args)
        print(json.dumps(data, indent=2) if args.json else format_objects(data))
        return 0
    if args.keep:
        raise KilleError("--keep takes one dataset; use it with --synthetic or --studio.")
    generators = {}
    for generator in ("synthetic", "studio"):
        one = Namespace(**{**vars(args), "synthetic": generator == "synthetic",
                           "studio": generator == "studio", "both": False})
        generators[generator] = _evaluate(one)
    data = {"protocol": args.protocol, "generators": generators,
            "side_by_side": side_by_side(generators)}
    if args.json:
        print(json.dumps(data, indent=2))
    else:
        print("\n\n".join([*(format_objects(d) for d in generators.values()),
                            format_side_by_side(data["side_by_side"])]))
    return 0


SIDE_KEYS = ("accuracy", "baseline_accuracy", "answered_accuracy", "hedged_accuracy",
             "thesis_all_frames_accuracy")


def side_by_side(generators: dict) -> dict:
    """The headline figures of each generator's run, and per condition, in one table."""
    out: dict = {}
    for generator, data in generators.items():
        per = data[PER_KEY[data["protocol"]]]
        out[generator] = {
            **{k: data[k] for k in SIDE_KEYS if k in data},
            "correct": data["correct"], "total": data["total"],
            "per_condition": {c: e["accuracy"] for c, e in per.items()},
        }
        if "goal" in data and "accuracy" in data["goal"]:
            out[generator]["goal_accuracy"] = data["goal"]["accuracy"]
        if "unknown" in data:
            out[generator]["unknown"] = {
                variant: {"named": data["unknown"][variant]["named"],
                          "views": data["unknown"][variant]["views"]}
                for variant in UNKNOWN_VARIANTS}
    return out


# never-taught variants of the rotation protocol, with what their count says
UNKNOWN_VARIANTS = {
    "left_out": "left out of the taught set in turn, its views named as a taught object",
    "one_taught": "only one object taught in turn, the others' views named as it",
}


def _unknown_lines(unknown: dict) -> list[str]:
    lines = [f"Never-taught objects ({unknown['recogniser']}; each should be answered "
             f"\"unknown\"):"]
    for variant, what in UNKNOWN_VARIANTS.items():
        entry = unknown[variant]
        answers = ", ".join(f"{n['object']} {n['view']} as {n['answered']}"
                            for n in entry["named_as"][:5])
        more = "; ..." if len(entry["named_as"]) > 5 else ""
        lines.append(f"  {what}: {entry['named']} of {entry['views']}"
                     + (f" ({answers}{more})" if answers else ""))
    return lines


def format_side_by_side(table: dict) -> str:
    generators = list(table)
    rows = [k for k in (*SIDE_KEYS, "goal_accuracy") if any(k in table[g] for g in generators)]
    conditions = list(next(iter(table.values()))["per_condition"])
    # The matcher's settings were chosen on some seeds of both generators (MatcherSettings
    # says which), so this header must not claim the studio frames are unseen.
    lines = ["Side by side (each generator's own frames; MatcherSettings names the seeds "
             "its settings were tuned on):",
             f"{'':<28}" + "".join(f"{g:>12}" for g in generators)]
    for k in rows:
        lines.append(f"{k:<28}" + "".join(
            f"{table[g][k]:12.1%}" if k in table[g] else f"{'-':>12}" for g in generators))
    for c in conditions:
        lines.append(f"{'accuracy ' + c:<28}" + "".join(
            f"{table[g]['per_condition'].get(c, 0.0):12.1%}" for g in generators))
    for variant in UNKNOWN_VARIANTS:
        if any("unknown" in table[g] for g in generators):
            lines.append(f"{'unknown named, ' + variant.replace('_', ' '):<28}" + "".join(
                (f"{table[g]['unknown'][variant]['named']}/{table[g]['unknown'][variant]['views']}"
                 if "unknown" in table[g] else "-").rjust(12) for g in generators))
    return "\n".join(lines)


def run_report(args: Any) -> int:
    from kille_voice.eval.report import ReportSettings, write_report  # lazy: heavy (SciPy)
    protocols = tuple(p.strip() for p in args.protocols.split(",") if p.strip())
    try:
        settings = ReportSettings(dataset=args.dataset, protocols=protocols,
                                  relations_data=args.relations_data, judgements=args.judgements,
                                  asr=not args.no_asr, asr_json=args.asr_json, seed=args.seed)
    except ValueError as exc:
        raise KilleError(f"{exc}.") from None
    index = write_report(args.dir, settings)
    print(f"Wrote the evaluation report: {index}")
    return 0


# --- text output --------------------------------------------------------------------------

CONDITION_TITLE = {"baseline": "round", "rotation": "angle", "category": "variant"}
PER_KEY = {"baseline": "per_round", "rotation": "per_angle", "category": "per_variant"}


def _matrix_text(matrix: dict, title: str) -> str:
    scored, shown, values = matrix["scored"], matrix["shown"], matrix["values"]
    cell = max(7, max(len(s) for s in scored) + 1)
    first = max(len(s) for s in shown) + 2
    lines = [title, "shown \\ scored".ljust(first) + "".join(s.rjust(cell) for s in scored)]
    for name, row in zip(shown, values):
        best = max(range(len(row)), key=lambda j: row[j]) if row and max(row) > 0 else -1
        cells = []
        for j, (col, v) in enumerate(zip(scored, row)):
            text = f"{v:.3f}"
            text = f"[{text}]" if col == name else text
            cells.append((text + ("*" if j == best else "")).rjust(cell))
        lines.append(name.ljust(first) + "".join(cells))
    return "\n".join(lines)


def _mean_matrix(matrices: dict, keys: list[str]) -> dict:
    first = matrices[keys[0]]
    rows = [[sum(matrices[k]["values"][i][j] for k in keys) / len(keys)
             for j in range(len(first["scored"]))] for i in range(len(first["shown"]))]
    return {"shown": first["shown"], "scored": first["scored"], "values": rows}


def format_objects(data: dict) -> str:
    protocol = data["protocol"]
    per = data[PER_KEY[protocol]]
    conditions = list(per)
    labels = list(data["recognisers"])
    scored = [c for c in conditions if protocol != "category" or c != "baseline"]
    out = [f"eval objects: {protocol} protocol on {data['dataset']} "
           f"({len(data['objects'])} objects)", ""]
    for label in labels:
        matrices = data["recognisers"][label]["matrices"]
        what = {"baseline": "averaged over the learning rounds",
                "rotation": "averaged over the angles",
                "category": "averaged over the other objects of each category"}[protocol]
        out.append(_matrix_text(_mean_matrix(matrices, scored),
                                f"Score matrix, {label} ({what}; [ ] correct, * best):"))
        out.append("")
    name_w = max(len(n) for n in data["objects"]) + 2
    for label in labels:
        out.append(f"Correct-next per object, {label} (> 0: recognised):")
        heads = [f"{c} deg" if protocol == "rotation" else c for c in conditions]
        out.append("object".ljust(name_w) + "".join(h.rjust(9) for h in heads) + "mean".rjust(9))
        for name in data["objects"]:
            values = data["per_object"][name]["by_condition"][label]
            mean = sum(values[c] for c in scored) / len(scored)
            out.append(name.ljust(name_w) + "".join(f"{values[c]:9.3f}" for c in conditions)
                       + f"{mean:9.3f}")
        out.append("")
    extra = [k for k in next(iter(per.values())) if k.endswith("_accuracy")
             and k not in ("baseline_accuracy", "answered_accuracy")]
    header = (f"{CONDITION_TITLE[protocol]:<10}" + f"{data['recogniser']:>14}"
              + f"{data['baseline_recogniser']:>14}"
              + "".join(f"{k[:-9].replace('_', '-'):>20}" for k in extra)
              + f"{'c-n ' + data['recogniser']:>20}{'c-n ' + data['baseline_recogniser']:>16}")
    out.append(f"Accuracy and mean correct-next per {CONDITION_TITLE[protocol]}:")
    out.append(header)
    for c in conditions:
        e = per[c]
        out.append(f"{c:<10}{e['accuracy']:14.1%}{e['baseline_accuracy']:14.1%}"
                   + "".join(f"{e[k]:20.1%}" for k in extra)
                   + f"{e['correct_next']:20.3f}{e['baseline_correct_next']:16.3f}")
    out.append("")
    out.append(f"Accuracy: {data['recogniser']} {data['correct']}/{data['total']} "
               f"({data['accuracy']:.1%}); {data['baseline_recogniser']} "
               f"{data['baseline_correct']}/{data['total']} ({data['baseline_accuracy']:.1%})"
               + "".join(f"; {k[:-9].replace('_', '-')} {data[k]:.1%}"
                         for k in data if k.endswith("_accuracy") and "answered" not in k
                         and k not in ("accuracy", "baseline_accuracy")))
    out.append(f"Verdict right (the name it would say; below its threshold it says it does not "
               f"know): {data['recogniser']} {data['answered_accuracy']:.1%}, "
               f"{data['baseline_recogniser']} {data['baseline_answered_accuracy']:.1%}")
    goal = data.get("goal")
    if goal and protocol == "rotation":
        angles = ", ".join(f"{a}" for a in goal["angles"])
        out.append(f"Goal: >= {goal['target']:.0%} over {angles} degrees together: "
                   f"{data['recogniser']} {goal['accuracy']:.1%} "
                   f"({'met' if goal['met'] else 'not met'}), "
                   f"{data['baseline_recogniser']} {goal['baseline_accuracy']:.1%}"
                   + "".join(f", {k[:-9].replace('_', '-')} {goal[k]:.1%}"
                             for k in goal if k.endswith("_accuracy")
                             and k not in ("accuracy", "baseline_accuracy", "answered_accuracy"))
                   + f"; {data['recogniser']} verdict right {goal['answered_accuracy']:.1%}")
    elif goal:
        out.append(f"Goal: {goal['target']} of {goal['target']} correct: {goal['correct']} "
                   f"({'met' if goal['met'] else 'not met'})")
    if "unknown" in data:
        out.extend(_unknown_lines(data["unknown"]))
    return "\n".join(out)
