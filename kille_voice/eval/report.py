"""``eval report DIR``: every evaluation in one run, as Markdown, CSV and PNG files.

DIR/report.md is the index. For each object protocol: ``objects_<protocol>.md`` (score
matrices in the thesis's Table 4 layout, correct–next per object and condition, accuracy per
condition), ``objects_<protocol>.json`` (what ``eval objects --json`` prints) and three CSV
files (summary, correct-next, matrices); the figures ``baseline_correct_next.png`` (thesis
Figure 10), ``rotation_correct_next.png`` (Figure 11), ``rotation_accuracy.png`` and
``category_correct_next.png`` (Figure 12). Then relations (rendered placements and, with a
sample file, leave-one-out accuracy and the Figures 14–18 scatter plots), agreement (Tables
6, 7, 9, 10 and both kappas) and the ASR accuracy table from ``bench asr --json``.

DIR/report.html is the same index as one self-contained page: the Markdown rendered with
markdown-it-py (raw HTML in it is escaped, since names come from data), every figure inlined
as a base64 PNG, the style inline; links to the detail files stay relative.

``bench asr`` runs one engine per child process, so the progress bar moves once per engine
and shows the seconds the current engine has taken. Tried and dropped: one child for all
engines, during which the bar sat on its last step for minutes.

Everything is written to a scratch directory first and moved into DIR at the end, so a run
that fails leaves DIR as it was.
"""

from __future__ import annotations

import csv
import json
import os
import shutil
import subprocess
import sys
import tempfile
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable, Sequence

import numpy as np

from kille_voice.config import PROJECT_DIR
from kille_voice.errors import KilleError
from kille_voice.eval import agreement, plots, relations
from kille_voice.eval.dataset import (PROTOCOLS, ObjectDataset, SyntheticSettings,
                                      synthetic_views, write_synthetic_dataset)
from kille_voice.eval.objects import ScoreMatrix, protocol_views, run_protocol
from kille_voice.eval.relation_plots import write_thesis_relation_figures
from kille_voice.eval.thesis_tables import load_rounds, table4, table5

CHECKOUT_DATA = PROJECT_DIR / "tests" / "data"
ASR_TIMEOUT_S = 1800


@dataclass(frozen=True)
class ReportSettings:
    """What the report runs; ``None`` data files fall back to the checkout's thesis copies."""

    dataset: str | None = None          # None: render the synthetic dataset
    protocols: tuple[str, ...] = PROTOCOLS
    relations_data: str | None = None
    judgements: str | None = None
    asr: bool = True
    asr_json: str | None = None         # a saved ``bench asr --json`` output
    seed: int = 0
    relations: bool = True
    relations_synthetic: bool = True    # the rendered placements (slow: ~15 s)

    def __post_init__(self) -> None:
        if not self.protocols:
            raise ValueError("name at least one protocol")
        for p in self.protocols:
            if p not in PROTOCOLS:
                raise ValueError(f"unknown protocol {p!r}; choose from {', '.join(PROTOCOLS)}")


# --- small writers ------------------------------------------------------------------------

def md_table(headers: Sequence[str], rows: Sequence[Sequence[Any]]) -> str:
    def cell(v: Any) -> str:
        if isinstance(v, float):
            return f"{v:.3f}"
        return str(v).replace("|", "\\|")
    lines = ["| " + " | ".join(headers) + " |", "|" + "---|" * len(headers)]
    lines += ["| " + " | ".join(cell(v) for v in row) + " |" for row in rows]
    return "\n".join(lines)


def write_csv(path: Path, headers: Sequence[str], rows: Sequence[Sequence[Any]]) -> Path:
    with path.open("w", newline="", encoding="utf-8") as f:
        writer = csv.writer(f)
        writer.writerow(headers)
        writer.writerows(rows)
    return path


def _pct(v: float) -> str:
    return f"{v:.1%}"


# --- object protocols ---------------------------------------------------------------------

PER_KEY = {"baseline": "per_round", "rotation": "per_angle", "category": "per_variant"}
CONDITION = {"baseline": "round", "rotation": "angle (deg)", "category": "shown"}


def _matrix_md(matrix: dict) -> str:
    return ScoreMatrix(tuple(matrix["shown"]), tuple(matrix["scored"]),
                       np.array(matrix["values"], float)).to_markdown()


def objects_section(data: dict, out: Path) -> str:
    """Write objects_<protocol>.{md,json,csv} and the protocol's figures; return Markdown."""
    protocol = data["protocol"]
    per = data[PER_KEY[protocol]]
    conditions = list(per)
    labels = list(data["recognisers"])
    objects = data["objects"]
    stem = f"objects_{protocol}"
    (out / f"{stem}.json").write_text(json.dumps(data, indent=2) + "\n", encoding="utf-8")

    acc_keys = ["accuracy", "baseline_accuracy"] + [k for k in per[conditions[0]]
                                                    if k.endswith("_accuracy") and k not in
                                                    ("accuracy", "baseline_accuracy",
                                                     "answered_accuracy", "hedged_accuracy",
                                                     "back_guess_accuracy", "said_accuracy")]
    acc_names = [data["recogniser"], data["baseline_recogniser"]] + [
        k[:-len("_accuracy")].replace("_", "-") for k in acc_keys[2:]]
    summary_rows = [[c] + [per[c][k] for k in acc_keys] + [per[c]["answered_accuracy"]]
                    + [per[c]["correct_next"], per[c]["baseline_correct_next"]] for c in conditions]
    summary_headers = ([CONDITION[protocol]] + [f"accuracy {n}" for n in acc_names]
                       + [f"verdict right {data['recogniser']}"]
                       + [f"correct-next {data['recogniser']}",
                          f"correct-next {data['baseline_recogniser']}"])
    write_csv(out / f"{stem}_summary.csv", summary_headers, summary_rows)
    cn_rows = [[label, c, name, data["per_object"][name]["by_condition"][label][c]]
               for label in labels for c in conditions for name in objects]
    write_csv(out / f"{stem}_correct_next.csv", ["recogniser", "condition", "object",
                                                 "correct_next"], cn_rows)
    matrix_rows = []
    for label in labels:
        for c, m in data["recognisers"][label]["matrices"].items():
            for shown, row in zip(m["shown"], m["values"]):
                matrix_rows += [[label, c, shown, col, v] for col, v in zip(m["scored"], row)]
    write_csv(out / f"{stem}_matrices.csv", ["recogniser", "condition", "shown", "scored",
                                             "score"], matrix_rows)

    panels = {label: np.array([[data["per_object"][n]["by_condition"][label][c]
                                for c in conditions] for n in objects]) for label in labels}
    figures = []
    if protocol == "baseline":
        figures.append(plots.plot_correct_next_bars(
            objects, conditions, panels, out / "baseline_correct_next.png",
            "Correct – next per object and learning round (cf. thesis Figure 10)"))
    elif protocol == "rotation":
        angles = [int(c) for c in conditions]
        figures.append(plots.plot_rotation_curves(
            objects, angles, panels, out / "rotation_correct_next.png",
            "Correct – next after rotation, one presentation learned (cf. thesis Figure 11)"))
        series = {n: [per[c][k] for c in conditions] for n, k in zip(acc_names, acc_keys)}
        figures.append(plots.plot_accuracy_by_condition(
            [f"{c}°" for c in conditions], series, out / "rotation_accuracy.png",
            "Accuracy per rotation angle", "rotation", goal=data["goal"]["target"]))
    else:
        figures.append(plots.plot_correct_next_bars(
            objects, conditions, panels, out / "category_correct_next.png",
            "Correct – next: trained object and other objects of its category "
            "(cf. thesis Figure 12)"))

    total = (f"**{data['recogniser']}: {data['correct']}/{data['total']} "
             f"({_pct(data['accuracy'])})**, {data['baseline_recogniser']}: "
             f"{data['baseline_correct']}/{data['total']} ({_pct(data['baseline_accuracy'])})")
    total += "".join(f", {n}: {_pct(data[k])}" for n, k in zip(acc_names[2:], acc_keys[2:]))
    total += f"; {data['recogniser']}'s verdict right: {_pct(data['answered_accuracy'])}"
    md = [f"## Object recognition: {protocol} protocol", "",
          f"Dataset: `{data['dataset']}`, {len(objects)} objects. Accuracy: {total}.", ""]
    goal = data.get("goal")
    if protocol == "rotation":
        md += [f"Goal: at least {_pct(goal['target'])} over the {', '.join(map(str, goal['angles']))}° "
               f"views together, after one presentation: {data['recogniser']} "
               f"{_pct(goal['accuracy'])} ({'met' if goal['met'] else 'not met'}); "
               f"{data['baseline_recogniser']} {_pct(goal['baseline_accuracy'])}"
               + "".join(f"; {n} {_pct(goal[k])}" for n, k in zip(acc_names[2:], acc_keys[2:]))
               + f"; {data['recogniser']}'s verdict right {_pct(goal['answered_accuracy'])}.", ""]
        backs = data.get("backs")
        if backs:
            md += [f"The backs ({', '.join(map(str, backs['angles']))}°, goal at least "
                   f"{_pct(backs['target'])}): {data['recogniser']}'s verdict right "
                   f"{backs['answered']} of {backs['views']}; with \"perhaps it is the …, from a "
                   f"side I haven't seen\" naming the right object counted right "
                   f"{backs['back_guess_answered']} of {backs['views']} "
                   f"({'met' if backs['met'] else 'not met'}).", ""]
        md += _never_taught_md(data.get("unknown"))
    elif protocol == "baseline":
        md += [f"Goal: {goal['target']} of {goal['target']} correct: {goal['correct']} "
               f"({'met' if goal['met'] else 'not met'}). The thesis reached 35 of 40 on its "
               "own objects.", ""]
    else:
        md += ["Accuracy counts the other objects of each category only; the `baseline` row "
               "is the trained object itself, for comparison (as in thesis Figure 12). "
               f"With \"I don't know this one; it looks like a …\" naming the right kind "
               f"counted right: {_pct(data['hedged_accuracy'])}.", ""]
    md += [f"### Accuracy and mean correct–next per {CONDITION[protocol]}", "",
           md_table(summary_headers, [[r[0]] + [_pct(v) for v in r[1:2 + len(acc_keys)]]
                                      + r[2 + len(acc_keys):] for r in summary_rows]), "",
           f"Accuracy: the right object scored highest (the thesis's measure). Verdict right: "
           f"what {data['recogniser']} would say was the right name (below its calibrated "
           "threshold it says it does not know instead).", ""]
    for fig in figures:
        md += [f"![{fig.stem}]({fig.name})", ""]
    md += ["Correct–next exactly 0 (no bar, a flat line) means nothing matched at all: "
           "kille-voice then says it does not know, where the thesis's algorithm always "
           "names its best match.", ""]
    for label in labels:
        md += [f"### Correct–next per object: {label}", "",
               md_table(["object"] + conditions + ["mean"],
                        [[n] + [data["per_object"][n]["by_condition"][label][c] for c in conditions]
                         + [float(np.mean([data["per_object"][n]["by_condition"][label][c]
                                           for c in conditions]))] for n in objects]), ""]
    for label in labels:
        for c, m in data["recognisers"][label]["matrices"].items():
            md += [f"### Score matrix: {label}, {CONDITION[protocol]} {c}", "",
                   "Rows: the object shown; columns: the object scored. Correct cell "
                   "underlined, best score in bold.", "", _matrix_md(m), ""]
    (out / f"{stem}.md").write_text("\n".join(md), encoding="utf-8")
    return "\n".join(md[:md.index(f"### Correct–next per object: {labels[0]}")]) \
        + f"\nFull tables: [{stem}.md]({stem}.md), [{stem}.json]({stem}.json), " \
          f"[{stem}_summary.csv]({stem}_summary.csv), " \
          f"[{stem}_correct_next.csv]({stem}_correct_next.csv), " \
          f"[{stem}_matrices.csv]({stem}_matrices.csv).\n"


def _never_taught_md(unknown: dict | None) -> list[str]:
    """The rotation protocol's never-taught check (eval objects' ``unknown``) as a paragraph
    and its named views as a table; nothing when the run did not make the check."""
    if not unknown:
        return []
    left, one = unknown["left_out"], unknown["one_taught"]
    md = [f"Never-taught objects ({unknown['recogniser']}): each object left out of the taught "
          f"set in turn, {left['named']} of its {left['views']} views named as a taught one; "
          f"one object taught in turn, {one['named']} of the others' {one['views']} views "
          "named as it. Each of these names is wrong; \"unknown\" is right.", ""]
    if "back_guessed" in left:
        md += [f"Given a back guess (\"perhaps it is the …\") as well: left out "
               f"{left['back_guessed']} more, one taught {one['back_guessed']} more "
               f"({left['named_or_back_guessed']} of {left['views']} and "
               f"{one['named_or_back_guessed']} of {one['views']} views given a name in all).",
               ""]
    rows = [[variant, n["object"], n["view"], n["answered"]]
            for variant, block in (("left out", left), ("one taught", one))
            for n in block["named_as"]]
    if rows:
        md += [md_table(["check", "object shown", "view", "named as"], rows), ""]
    return md


# --- thesis reference ---------------------------------------------------------------------

def thesis_section(out: Path) -> str:
    """The thesis's own baseline data (Tables 11–14) as its Figure 10, for comparison."""
    path = CHECKOUT_DATA / "thesis_tables_11_14.tsv"
    if not path.is_file():
        return ""
    rounds = load_rounds(path)
    objects = list(rounds[0].shown)
    values = np.array([m.correct_next() for m in rounds]).T
    plots.plot_correct_next_bars(objects, [f"round{i}" for i in range(1, len(rounds) + 1)],
                                 {"thesis's own data (Tables 11-14)": values},
                                 out / "thesis_correct_next.png",
                                 "The thesis's baseline, correct – next (its Figure 10)")
    rows = [[r.shown, r.average, r.standard_deviation, r.correct_next] for r in table5(rounds)]
    write_csv(out / "thesis_table5.csv", ["object", "average", "standard_deviation",
                                          "correct_next"], rows)
    hits = sum(m.correct_count() for m in rounds)
    return "\n".join([
        "## The thesis's own baseline, recomputed", "",
        f"From its raw data (Tables 11–14, `{path.name}`): Table 5 recomputed below; "
        f"{hits} of {sum(len(m.shown) for m in rounds)} raw guesses correct by the highest "
        "score (the thesis's text counts 35). Averaged matrix (Table 4):", "",
        table4(rounds).to_markdown(), "",
        md_table(["object", "average", "standard deviation", "correct–next"], rows), "",
        "![thesis_correct_next](thesis_correct_next.png)", ""])


# --- relations, agreement, ASR --------------------------------------------------------------

def _default(path: str | None, name: str) -> Path | None:
    if path:
        return Path(path)
    candidate = CHECKOUT_DATA / name
    return candidate if candidate.is_file() else None


def relations_section(settings: ReportSettings, out: Path) -> str:
    md = ["## Spatial relations", ""]
    rows: list[list] = []
    if settings.relations_synthetic:
        synthetic = relations.evaluate_synthetic(relations.SyntheticSettings(seed=settings.seed))
        (out / "relations_synthetic.json").write_text(json.dumps(synthetic, indent=2) + "\n",
                                                      encoding="utf-8")
        md += ["### Rendered placements around a landmark (held out)", "",
               md_table(["measure", "kille-voice", "thesis baseline"],
                        [["unambiguous placements", synthetic["heldout_accuracy"],
                          synthetic["baseline_heldout_accuracy"]],
                         ["diagonal (either word right)", synthetic["ambiguous_heldout_accuracy"],
                          synthetic["baseline_ambiguous_heldout_accuracy"]],
                         ["roles reversed (counterpart)", synthetic["reversed_roles_accuracy"],
                          ""]]), ""]
        rows += [["synthetic", k, synthetic[k]] for k in ("heldout_accuracy",
                                                          "baseline_heldout_accuracy")]
    data = _default(settings.relations_data, "table25_relation_samples.tsv")
    if data is not None:
        result = relations.evaluate_file(data)
        (out / "relations_loo.json").write_text(json.dumps(result, indent=2) + "\n",
                                                encoding="utf-8")
        samples = relations.read_relation_samples(data)
        X = np.array([v for _, v in samples], float)
        y = [r for r, _ in samples]
        figures = write_thesis_relation_figures(X, y, out)
        md += [f"### Leave-one-out on `{data}` ({result['n_samples']} samples)", "",
               md_table(["measure", "kille-voice", "thesis baseline (LinearSVC on x, y, z)"],
                        [["exact relation", result["loo_accuracy"], result["baseline_loo_accuracy"]],
                         ["near and close to merged", result["merged_loo_accuracy"],
                          result["baseline_merged_loo_accuracy"]]]), ""]
        md += [f"![{f.stem}]({f.name})" for f in figures] + [""]
        rows += [["loo", k, result[k]] for k in ("loo_accuracy", "baseline_loo_accuracy",
                                                 "merged_loo_accuracy",
                                                 "baseline_merged_loo_accuracy")]
    else:
        md += ["(No relation sample file: pass --relations-data FILE.tsv for leave-one-out "
               "accuracy and the scatter plots.)", ""]
    write_csv(out / "relations.csv", ["set", "measure", "value"], rows)
    return "\n".join(md)


def agreement_section(settings: ReportSettings, out: Path) -> str:
    data = _default(settings.judgements, "table24_judgements.tsv")
    if data is None:
        return ("## Relation agreement\n\n(No judgements file: pass --judgements FILE.tsv.)\n")
    result = agreement.evaluate_file(data)
    (out / "agreement.json").write_text(json.dumps(result, indent=2) + "\n", encoding="utf-8")
    rows = [[pair, k["standard"], k["thesis"]] for pair, k in result["kappa"].items()]
    write_csv(out / "agreement.csv", ["pair", "kappa_standard", "kappa_thesis"], rows)
    return "\n".join([
        "## Relation agreement (thesis Tables 6–10)", "",
        f"Judgements: `{data}`. Cohen's kappa, standard (as sklearn computes it) and by the "
        "thesis's formula (a proportion subtracted from a count):", "",
        md_table(["pair", "kappa (standard)", "kappa (thesis formula)"], rows), "",
        "```", agreement.format_report(result), "```", ""])


ASR_ENGINES = ("sphinx", "sphinx-adapted", "sphinx-plain", "vosk")   # bench asr's default


def run_asr_benchmark(settings: ReportSettings,
                      on_engine: Callable[[str, float | None], None] = lambda name, s: None,
                      command: Sequence[str] = (sys.executable, "-m", "kille_voice", "bench",
                                                "asr", "--json"),
                      engines: Sequence[str] = ASR_ENGINES) -> dict | None:
    """``bench asr --json`` output: from the saved file, or by running it; None if absent.

    One child per engine; ``on_engine(name, seconds)`` hears every second while an engine
    runs (seconds so far) and once when it is done (None), so a progress bar can move.
    """
    if settings.asr_json:
        try:
            return json.loads(Path(settings.asr_json).read_text(encoding="utf-8"))
        except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
            raise KilleError(f"cannot read the ASR results {settings.asr_json}: {exc}.") from None
    import time

    merged: dict | None = None
    deadline = time.monotonic() + ASR_TIMEOUT_S
    for name in engines:
        started = time.monotonic()
        with tempfile.TemporaryFile("w+") as out, tempfile.TemporaryFile("w+") as err:
            # Files, not pipes: a child that prints a lot never blocks on a full pipe.
            child = subprocess.Popen([*command, "--engines", name], stdout=out, stderr=err,
                                     text=True, env={**os.environ, "PYTHONWARNINGS": "ignore"})
            try:
                while True:
                    try:
                        child.wait(timeout=1.0)
                        break
                    except subprocess.TimeoutExpired:
                        if time.monotonic() > deadline:
                            child.kill()
                            child.wait()
                            return {"error": f"bench asr took longer than {ASR_TIMEOUT_S} s"}
                        on_engine(name, time.monotonic() - started)
            finally:
                if child.poll() is None:
                    child.kill()
                    child.wait()
            out.seek(0)
            err.seek(0)
            stdout, stderr = out.read(), err.read()
        on_engine(name, None)
        if child.returncode != 0:
            message = (stderr.strip().splitlines() or ["bench asr is not available"])[-1]
            return {"error": message}
        try:
            part = json.loads(stdout)
        except json.JSONDecodeError:
            return {"error": "bench asr --json printed something that is not JSON"}
        if merged is None:
            merged = part
        else:
            merged.setdefault("engines", {}).update(part.get("engines", {}))
    return merged


ASR_COLUMNS = ("sentence_accuracy", "intent_slot_accuracy", "intent_slot_accuracy_clean",
               "intent_slot_accuracy_noisy", "intent_slot_accuracy_varied",
               "in_grammar_rejected", "non_speech_accepted", "off_grammar_accept_rate", "rtf")
ASR_PLOTTED = ("sentence_accuracy", "intent_slot_accuracy", "intent_slot_accuracy_noisy",
               "intent_slot_accuracy_varied")


def asr_section(settings: ReportSettings, out: Path,
                on_engine: Callable[[str, float | None], None] = lambda name, s: None) -> str:
    """The ``bench asr`` table: one row per engine (its JSON: {"engines": {name: {...}}})."""
    if not settings.asr:
        return ""
    result = run_asr_benchmark(settings, on_engine)
    if result is None or "error" in result:
        reason = result["error"] if result else "not available"
        return f"## Speech recognition\n\n(`bench asr` gave no results: {reason}.)\n"
    engines = result.get("engines") if isinstance(result, dict) else None
    if not isinstance(engines, dict) or not all(isinstance(v, dict) for v in engines.values()):
        return "## Speech recognition\n\n(`bench asr --json` output has no engines table.)\n"
    (out / "asr.json").write_text(json.dumps(result, indent=2) + "\n", encoding="utf-8")
    ran = {name: e for name, e in engines.items() if "skipped" not in e}
    rows = [[name] + [e.get(k, "") if e.get(k) is not None else "" for k in ASR_COLUMNS]
            for name, e in ran.items()]
    write_csv(out / "asr.csv", ["engine"] + list(ASR_COLUMNS), rows)
    md = ["## Speech recognition (`bench asr`)", ""]
    if "files" in result:
        md += [f"{result['files']} audio fixtures in `{result.get('fixtures', '')}`.", ""]
    md += [md_table(["engine"] + list(ASR_COLUMNS), rows), ""]
    md += [f"- {name}: skipped ({e['skipped']})" for name, e in engines.items() if "skipped" in e]
    series = {key.replace("_accuracy", "").replace("_", " ") or key:
              [float(ran[n].get(key) or 0.0) for n in ran] for key in ASR_PLOTTED}
    if ran:
        plots.plot_grouped_accuracy(list(ran), series, out / "asr_accuracy.png",
                                    "Speech recognition accuracy per engine (bench asr)")
        md += ["", "![asr_accuracy](asr_accuracy.png)", ""]
    return "\n".join(md)


# --- the whole report -----------------------------------------------------------------------

def write_report(directory: str | Path, settings: ReportSettings = ReportSettings(),
                 progress: bool = True) -> Path:
    """Run everything the settings ask for and write DIR/report.md and its files."""
    from tqdm import tqdm
    directory = Path(directory)
    if directory.exists() and not directory.is_dir():
        raise KilleError(f"the report directory {directory} is a file.")
    synth = SyntheticSettings(protocols=settings.protocols, seed=settings.seed)
    with tempfile.TemporaryDirectory(prefix="kille-report-") as tmp:
        scratch = Path(tmp) / "report"
        scratch.mkdir()
        if settings.dataset:
            dataset = ObjectDataset.open(settings.dataset)
            for p in settings.protocols:
                dataset.check(p)
            render = 0
        else:
            dataset, render = None, len(synthetic_views(synth))
        views = sum(protocol_views(dataset, p) for p in settings.protocols) if dataset else \
            sum(_synthetic_protocol_views(synth, p) for p in settings.protocols)
        asr_steps = (len(ASR_ENGINES) if not settings.asr_json else 1) if settings.asr else 0
        other_steps = 3 + asr_steps
        with tqdm(total=render + views + other_steps, desc="eval report", unit="step",
                  file=sys.stderr, disable=not progress) as bar:
            step: Callable[[int], None] = bar.update
            if dataset is None:
                dataset = write_synthetic_dataset(Path(tmp) / "dataset", synth, progress=step)
            described = (f"`{settings.dataset}`" if settings.dataset
                         else f"the synthetic dataset (seed {settings.seed})")
            sections = ["# kille-voice evaluation report", "",
                        f"Objects: {described}. "
                        "kille-voice's recogniser (ObjectMatcher, views captured automatically "
                        "from each presentation) beside the thesis's Algorithm 1 "
                        "(ThesisMatcher).", ""]
            for p in settings.protocols:
                bar.set_description(f"objects {p}")
                data = run_protocol(dataset, p, progress=step).to_dict()
                if not settings.dataset:
                    data["dataset"] = f"synthetic (seed {settings.seed})"
                sections.append(objects_section(data, scratch))
            bar.set_description("thesis data")
            sections.append(thesis_section(scratch))
            bar.update(1)
            if settings.relations:
                bar.set_description("relations")
                sections.append(relations_section(settings, scratch))
            bar.update(1)
            bar.set_description("agreement")
            sections.append(agreement_section(settings, scratch))
            bar.update(1)
            if settings.asr:
                bar.set_description("bench asr")
                done_before = bar.n

                def on_engine(name: str, seconds: float | None) -> None:
                    if seconds is None:
                        bar.update(1)
                    else:
                        bar.set_description(f"bench asr {name} ({seconds:.0f} s)")

                sections.append(asr_section(settings, scratch, on_engine))
                bar.update(max(0, done_before + asr_steps - bar.n))   # a saved file, or an error
        markdown = "\n\n".join(s.strip() for s in sections if s) + "\n"
        (scratch / "report.md").write_text(markdown, encoding="utf-8")
        write_html(markdown, scratch)
        directory.mkdir(parents=True, exist_ok=True)
        for item in scratch.iterdir():
            shutil.move(str(item), str(directory / item.name))
    return directory / "report.md"


HTML_STYLE = """
body { font-family: system-ui, sans-serif; max-width: 1100px; margin: 2em auto; padding: 0 1em;
       color: #222; line-height: 1.45; }
h1, h2, h3 { color: #27384a; }
table { border-collapse: collapse; margin: 1em 0; font-size: .9em; display: block;
        overflow-x: auto; }
th, td { border: 1px solid #ccc; padding: .25em .6em; text-align: right; }
th:first-child, td:first-child { text-align: left; }
thead { background: #eef2f6; }
img { max-width: 100%; height: auto; }
pre { background: #f6f6f3; padding: .8em; overflow-x: auto; }
"""


def write_html(markdown: str, directory: Path, name: str = "report.html") -> Path:
    """``markdown`` (whose images are files in ``directory``) as one self-contained page."""
    import base64
    import html

    from markdown_it import MarkdownIt

    parser = MarkdownIt("commonmark", {"html": False}).enable("table")
    tokens = parser.parse(markdown)
    title = "kille-voice evaluation report"
    for token in tokens:
        for child in token.children or ():
            if child.type != "image":
                continue
            src = str(child.attrGet("src") or "")
            path = (directory / src).resolve()
            if path.parent != directory.resolve() or path.suffix.lower() != ".png":
                raise KilleError(f"the report links an image outside its folder: {src}.")
            data = base64.b64encode(path.read_bytes()).decode("ascii")
            child.attrSet("src", f"data:image/png;base64,{data}")
    body = parser.renderer.render(tokens, parser.options, {})
    page = (f"<!doctype html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n"
            f"<title>{html.escape(title)}</title>\n<style>{HTML_STYLE}</style>\n</head>\n"
            f"<body>\n{body}</body>\n</html>\n")
    target = directory / name
    target.write_text(page, encoding="utf-8")
    return target


def _synthetic_protocol_views(synth, protocol: str) -> int:
    per_object = {"baseline": 8, "category": 5 + synth.others,
                  "rotation": 8 + synth.turn_frames}[protocol]
    return per_object * len(synth.objects)
