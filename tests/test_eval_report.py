"""eval report: every table as Markdown and CSV, every figure as a real PNG."""

import csv
import json
from pathlib import Path

import cv2
import numpy as np
import pytest

from kille_voice.cli import main
from kille_voice.errors import KilleError
from kille_voice.eval.dataset import SyntheticSettings, write_synthetic_dataset
from kille_voice.eval.report import ReportSettings, write_report

OBJECTS = ("book", "shoebox")
DATA = Path(__file__).parent / "data"


@pytest.fixture(scope="module")
def dataset_dir(tmp_path_factory):
    root = tmp_path_factory.mktemp("report-data")
    write_synthetic_dataset(root, SyntheticSettings(objects=OBJECTS, turn_frames=3, others=1,
                                                    protocols=("baseline", "rotation")))
    return root


@pytest.fixture(scope="module")
def asr_json(tmp_path_factory):
    path = tmp_path_factory.mktemp("asr") / "asr.json"
    # the layout `bench asr --json` prints
    path.write_text(json.dumps({"fixtures": "audio_fixtures", "files": 3, "engines": {
        "sphinx": {"engine": "sphinx", "sentence_accuracy": 0.9, "intent_slot_accuracy": 0.95,
                   "intent_slot_accuracy_noisy": 0.8, "rtf": 0.1},
        "vosk": {"engine": "vosk", "sentence_accuracy": 0.5, "intent_slot_accuracy": None},
        "sphinx-plain": {"skipped": "not installed"}}}))
    return path


@pytest.fixture(scope="module")
def relation_samples(tmp_path_factory):
    """Three samples of each relation from the thesis's Table 25 (leave-one-out on all 48
    takes seconds; the report's plumbing is the same)."""
    lines = (DATA / "table25_relation_samples.tsv").read_text().splitlines()
    kept, seen = [lines[0]], {}
    for line in lines[1:]:
        relation = line.split("\t")[0]
        if seen.get(relation, 0) < 3:
            seen[relation] = seen.get(relation, 0) + 1
            kept.append(line)
    path = tmp_path_factory.mktemp("relations") / "samples.tsv"
    path.write_text("\n".join(kept) + "\n")
    return path


@pytest.fixture(scope="module")
def report(dataset_dir, asr_json, relation_samples, tmp_path_factory):
    out = tmp_path_factory.mktemp("report") / "out"
    index = write_report(out, ReportSettings(dataset=str(dataset_dir),
                                             protocols=("baseline", "rotation"),
                                             relations_synthetic=False,
                                             relations_data=str(relation_samples),
                                             asr_json=str(asr_json)), progress=False)
    return out, index


def png_has_content(path):
    image = cv2.imread(str(path))
    assert image is not None, f"{path} is not a readable PNG"
    assert image.shape[0] > 200 and image.shape[1] > 300
    # not a blank canvas: a plot has ink of several colours
    assert image.std() > 10
    colours = np.unique(image[::3, ::3].reshape(-1, 3), axis=0)
    assert len(colours) > 20


def test_report_index_links_every_section(report):
    out, index = report
    assert index == out / "report.md"
    text = index.read_text()
    for heading in ("## Object recognition: baseline protocol",
                    "## Object recognition: rotation protocol",
                    "## The thesis's own baseline, recomputed", "## Spatial relations",
                    "## Relation agreement", "## Speech recognition"):
        assert heading in text
    for link in ("baseline_correct_next.png", "rotation_correct_next.png",
                 "rotation_accuracy.png", "thesis_correct_next.png", "relations_all.png",
                 "asr_accuracy.png", "objects_rotation.md"):
        assert f"({link})" in text
        assert (out / link).is_file()
    assert "sphinx-plain: skipped (not installed)" in text


def test_figures_are_real_plots(report):
    out, _ = report
    figures = sorted(out.glob("*.png"))
    assert {p.name for p in figures} >= {"baseline_correct_next.png", "rotation_correct_next.png",
                                         "rotation_accuracy.png", "thesis_correct_next.png",
                                         "relations_all.png", "relations_left_right.png",
                                         "asr_accuracy.png"}
    for p in figures:
        png_has_content(p)


def test_csv_tables_agree_with_the_json(report):
    out, _ = report
    data = json.loads((out / "objects_rotation.json").read_text())
    with (out / "objects_rotation_summary.csv").open() as f:
        rows = list(csv.DictReader(f))
    assert [r["angle (deg)"] for r in rows] == list(data["per_angle"])
    for r in rows:
        assert float(r["accuracy kille-voice"]) == pytest.approx(
            data["per_angle"][r["angle (deg)"]]["accuracy"])
    with (out / "objects_baseline_correct_next.csv").open() as f:
        rows = list(csv.DictReader(f))
    assert len(rows) == 2 * 4 * len(OBJECTS)          # recognisers x rounds x objects
    baseline = json.loads((out / "objects_baseline.json").read_text())
    for r in rows:
        assert float(r["correct_next"]) == pytest.approx(
            baseline["per_object"][r["object"]]["by_condition"][r["recogniser"]][r["condition"]])
    with (out / "agreement.csv").open() as f:
        kappas = {r["pair"]: r for r in csv.DictReader(f)}
    # the thesis's two volunteers: its formula gives 0.529, the standard kappa 0.431
    assert float(kappas["volunteers"]["kappa_thesis"]) == pytest.approx(0.529, abs=0.001)
    assert float(kappas["volunteers"]["kappa_standard"]) == pytest.approx(0.431, abs=0.001)
    with (out / "asr.csv").open() as f:
        asr = {r["engine"]: r for r in csv.DictReader(f)}
    assert set(asr) == {"sphinx", "vosk"}
    assert float(asr["vosk"]["sentence_accuracy"]) == 0.5
    assert float(asr["sphinx"]["intent_slot_accuracy_noisy"]) == 0.8
    assert asr["vosk"]["intent_slot_accuracy"] == ""
    loo = json.loads((out / "relations_loo.json").read_text())
    assert loo["n_samples"] == 18


def test_markdown_tables_carry_the_score_matrices(report):
    out, _ = report
    text = (out / "objects_baseline.md").read_text()
    assert "### Score matrix: kille-voice, round round1" in text
    assert "| shown \\ scored | book | shoebox |" in text
    assert "<u>" in text


def test_a_failing_report_leaves_the_directory_alone(dataset_dir, tmp_path, capsys):
    out = tmp_path / "out"
    with pytest.raises(KilleError, match="category"):
        # the dataset has no other* views, so the category protocol cannot run
        write_report(out, ReportSettings(dataset=str(dataset_dir), protocols=("category",),
                                         relations=False, asr=False), progress=False)
    assert not out.exists()
    assert main(["eval", "report", str(out), "--dataset", str(dataset_dir),
                 "--protocols", "baseline,spin", "--no-asr"]) == 2
    assert "unknown protocol 'spin'" in capsys.readouterr().err
    assert not out.exists()
    with pytest.raises(KilleError, match="ASR results"):
        write_report(out, ReportSettings(dataset=str(dataset_dir), protocols=("baseline",),
                                         relations=False, asr_json=str(tmp_path / "none.json")),
                     progress=False)
    assert not out.exists()


def test_report_html_is_one_self_contained_page_with_the_plots_inline(report):
    import base64
    import re

    out, index = report
    page = (out / "report.html").read_text(encoding="utf-8")
    markdown = index.read_text(encoding="utf-8")
    linked = re.findall(r"!\[[^\]]*\]\(([^)]+\.png)\)", markdown)
    sources = re.findall(r'<img src="([^"]+)"', page)
    assert linked and len(sources) == len(linked)
    for name, src in zip(linked, sources):
        assert src.startswith("data:image/png;base64,")
        assert base64.b64decode(src.split(",", 1)[1]) == (out / name).read_bytes()
    # Nothing else is fetched: no scripts, style sheets or remote addresses.
    assert "<script" not in page and "<link" not in page and "http://" not in page
    assert page.count("<table>") == markdown.count("\n|---|")     # every table a table
    assert "<h2>Speech recognition (<code>bench asr</code>)</h2>" in page
    assert '<a href="objects_rotation.md">' in page          # detail files stay beside it


def test_report_html_escapes_markup_from_the_data(tmp_path):
    from kille_voice.eval.report import write_html

    page = write_html('# Report\n\n| name |\n|---|\n| <img src=x onerror="alert(1)"> |\n',
                      tmp_path).read_text()
    assert "<img" not in page and "&lt;img src=x" in page
    with pytest.raises(KilleError, match="outside its folder"):
        write_html("![x](../elsewhere.png)\n", tmp_path)


def test_bench_asr_progress_moves_while_each_engine_runs(tmp_path):
    """The report runs bench asr one engine per child and hears about it every second.
    The child here is a stand-in that takes 2.5 s per engine and prints bench asr's JSON
    layout; the real bench takes minutes, which is the point of the progress."""
    import sys

    from kille_voice.eval.report import ReportSettings, run_asr_benchmark

    child = tmp_path / "slow_bench.py"
    child.write_text(
        "import json, sys, time\n"
        "name = sys.argv[sys.argv.index('--engines') + 1]\n"
        "time.sleep(2.5)\n"
        "print(json.dumps({'files': 3, 'engines': {name: {'engine': name, "
        "'sentence_accuracy': 0.5}}}))\n")
    heard = []
    result = run_asr_benchmark(ReportSettings(), lambda name, s: heard.append((name, s)),
                               command=(sys.executable, str(child)), engines=("a", "b"))
    assert sorted(result["engines"]) == ["a", "b"] and result["files"] == 3
    for name in ("a", "b"):
        ticks = [s for n, s in heard if n == name]
        assert ticks[-1] is None                          # done
        assert len(ticks) >= 3 and all(s >= 0.9 for s in ticks[:-1])   # ticked while running
    failing = tmp_path / "failing.py"
    failing.write_text("import sys\nprint('no engines here', file=sys.stderr)\nsys.exit(2)\n")
    assert run_asr_benchmark(ReportSettings(), command=(sys.executable, str(failing)),
                             engines=("a",)) == {"error": "no engines here"}


def test_the_rotation_section_reports_the_never_taught_check_from_its_json(report):
    """The report's rotation section carries eval objects' never-taught counts, the same
    numbers as objects_rotation.json (issue 14: unknown objects still refused)."""
    out, _ = report
    data = json.loads((out / "objects_rotation.json").read_text())
    left, one = data["unknown"]["left_out"], data["unknown"]["one_taught"]
    assert left["views"] > 0 and one["views"] == left["views"] * (len(OBJECTS) - 1)
    text = (out / "objects_rotation.md").read_text()
    assert (f"{left['named']} of its {left['views']} views named as a taught one" in text)
    assert (f"{one['named']} of the others' {one['views']} views named as it" in text)
    for named in left["named_as"] + one["named_as"]:
        assert f"| {named['object']} | {named['view']} | {named['answered']} |" in text
