"""The thesis's published Tables 4 and 5 follow from its raw data (Tables 11–14)."""

from pathlib import Path

import numpy as np
import pytest

from kille_voice.errors import DataFileError
from kille_voice.eval.objects import ScoreMatrix, correct_next
from kille_voice.eval.thesis_tables import load_rounds, table4, table5

DATA = Path(__file__).parent / "data" / "thesis_tables_11_14.tsv"
NAMES = ("apple", "banana", "bear", "book", "cap", "car", "cup", "paint", "shoe", "shoebox")

# Thesis Table 4 as published (three decimals).
TABLE_4 = """
.343 .227 .076 .046 .099 .058 .126 .074 .053 .166
.201 .357 .058 .035 .085 .087 .148 .066 .046 .124
.080 .121 .260 .074 .089 .091 .120 .099 .074 .136
.142 .233 .074 .496 .114 .197 .246 .130 .085 .220
.122 .208 .076 .049 .146 .096 .103 .083 .061 .114
.104 .183 .053 .067 .077 .414 .119 .076 .069 .149
.099 .145 .063 .066 .091 .052 .330 .094 .054 .120
.119 .140 .075 .076 .083 .147 .121 .221 .062 .111
.078 .123 .070 .056 .079 .116 .124 .076 .319 .103
.190 .332 .099 .188 .145 .305 .313 .166 .111 .376
"""
# Thesis Table 5 as published: average, standard deviation, correct-next.
TABLE_5 = {
    "apple": (.127, .099, .116), "banana": (.121, .101, .155), "bear": (.114, .059, .123),
    "book": (.94, .122, .250), "cap": (.106, .053, -.062), "car": (.131, .110, .231),
    "cup": (.111, .088, .185), "paint": (.115, .051, .075), "shoe": (.114, .076, .196),
    "shoebox": (.222, .115, .044),
}
# Table 4 is rounded to 3 decimals (error <= .0005); a published difference of two
# rounded cells, itself rounded, can be off by up to .0015 from the exact one.
CELL = 0.0005 + 1e-9
DIFFERENCE = 0.0015 + 1e-9
# Table 5's averages were taken over Table 4's rounded cells (<= .0005 off), then rounded.
AVERAGE = 0.001 + 1e-9


def published_table_4():
    return np.array([[float(v) for v in line.split()] for line in TABLE_4.strip().splitlines()])


def test_raw_data_has_four_rounds_of_ten_objects():
    rounds = load_rounds(DATA)
    assert len(rounds) == 4
    for m in rounds:
        assert m.shown == NAMES and m.scored == NAMES
        assert m.values.shape == (10, 10)


def test_table_4_is_the_average_of_the_four_rounds():
    mean = table4(load_rounds(DATA))
    assert np.abs(mean.values - published_table_4()).max() <= CELL


def test_table_5_correct_next_column():
    rows = table5(load_rounds(DATA))
    assert [r.shown for r in rows] == list(NAMES)
    for r in rows:
        assert r.correct_next == pytest.approx(TABLE_5[r.shown][2], abs=DIFFERENCE), r.shown


def test_table_5_correct_next_is_the_protocol_measure_on_the_averaged_rows():
    mean = table4(load_rounds(DATA))
    for i, r in enumerate(table5(load_rounds(DATA))):
        assert r.correct_next == correct_next(mean.row(i), r.shown)
    # the cap was the one object the thesis's averaged matrix got wrong (taken for a banana)
    assert [name for name, cn in zip(NAMES, mean.correct_next()) if cn <= 0] == ["cap"]
    assert mean.recognised()[NAMES.index("cap")] == "banana"


def test_table_5_average_and_deviation_columns():
    for r in table5(load_rounds(DATA)):
        average, deviation, _ = TABLE_5[r.shown]
        if r.shown == "book":
            # the thesis prints ".94": a dropped digit of .194, which the raw data gives
            assert r.average == pytest.approx(.194, abs=AVERAGE)
        else:
            assert r.average == pytest.approx(average, abs=AVERAGE), r.shown
        assert r.standard_deviation == pytest.approx(deviation, abs=DIFFERENCE), r.shown


def test_correct_next_examples_from_the_thesis_text():
    # Tables 2 and 3 of the thesis
    assert correct_next({"apple": .8, "banana": .2, "car": .7}, "apple") == pytest.approx(.1)
    assert correct_next({"apple": .5, "banana": .7, "car": .4}, "apple") == pytest.approx(-.2)
    # an unscored correct name scores 0
    assert correct_next({"banana": .3}, "apple") == pytest.approx(-.3)


def test_score_matrix_counts_ties_as_wrong():
    m = ScoreMatrix(("a", "b"), ("a", "b"), np.array([[.5, .5], [.1, .4]]))
    assert m.correct_next() == [0.0, pytest.approx(.3)]
    assert m.correct_count() == 1 and m.accuracy() == 0.5


def test_malformed_table_names_the_file(tmp_path):
    bad = tmp_path / "scores.tsv"
    bad.write_text("round\tshown\ta\tb\n1\ta\t.1\n")
    with pytest.raises(DataFileError, match="scores.tsv line 2"):
        load_rounds(bad)
    bad.write_text("round\tshown\ta\n1\ta\tlots\n")
    with pytest.raises(DataFileError, match="not a number"):
        load_rounds(bad)
