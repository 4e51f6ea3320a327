"""``bench vocabulary``: the taught names it adds and the report it gives (no timings checked:
the figures are the benchmark's output, not a test's)."""

from __future__ import annotations

import json

import pytest

from kille_voice.bench.vocabulary import bench_clips, taught_names
from kille_voice.cli import main
from kille_voice.language.grammar import Grammar
from kille_voice.language.names import grammar_name


def test_taught_names_are_distinct_new_grammar_words_and_grow_by_prefix():
    grammar = Grammar.load()
    names = taught_names(300, grammar)
    assert len(set(names)) == 300
    assert not set(names) & grammar.vocabulary()
    assert all(grammar_name(n) == n for n in names)
    assert taught_names(50, grammar) == names[:50]
    assert grammar.with_vocabulary(objects=names).objects[-300:] == tuple(names)


def test_clips_of_each_kind_and_skip_gives_other_clips():
    first, other = bench_clips(per_kind=2), bench_clips(per_kind=2, skip=2)
    assert [c["kind"] for c in first] == ["in_grammar"] * 2 + ["off_grammar"] * 2
    assert not {c["file"] for c in first} & {c["file"] for c in other}
    assert all(c["path"].is_file() and c["noise"] == "none" for c in first + other)


def test_the_command_reports_every_count_with_cpu_wall_and_load(capsys):
    assert main(["bench", "vocabulary", "--names", "5,0", "--clips", "1", "--json"]) == 0
    report = json.loads(capsys.readouterr().out)
    assert [row["names"] for row in report["rows"]] == [0, 5]
    assert [row["objects_in_grammar"] for row in report["rows"]] == [
        report["base_objects"], report["base_objects"] + 5]
    assert len(report["load_before"]) == 3
    for row in report["rows"]:
        assert len(row["clips"]) == 2
        assert row["audio_s"] == pytest.approx(sum(c["audio_s"] for c in row["clips"]))
        assert row["cpu_rtf"] == round(row["cpu_s"] / row["audio_s"], 3)


@pytest.mark.parametrize("given,said", [("10,-1", "must be 0 or more"),
                                        (",", "give one or more numbers"),
                                        ("ten", "'ten' is not a whole number")])
def test_bad_counts_are_one_sentence(capsys, given, said):
    with pytest.raises(SystemExit) as refused:       # argparse's usage error: status 2
        main(["bench", "vocabulary", "--names", given])
    assert refused.value.code == 2
    err = capsys.readouterr().err
    assert "Traceback" not in err and said in err
