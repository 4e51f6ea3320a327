"""eval agreement: thesis Tables 6, 7, 9, 10 and both kappas from Table 24's raw data."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from sklearn.metrics import cohen_kappa_score

from kille_voice.cli import main
from kille_voice.errors import DataFileError
from kille_voice.eval.agreement import (evaluate_file, read_judgements, standard_kappa,
                                        thesis_kappa)

TABLE24 = Path(__file__).parent / "data" / "table24_judgements.tsv"


@pytest.fixture(scope="module")
def result():
    return evaluate_file(TABLE24)


def test_volunteer_kappas_are_the_thesis_numbers(result):
    # Thesis section 5.2.3: 0.52866 by its own formula; the standard kappa is 0.431.
    assert result["kappa"]["volunteers"]["thesis"] == pytest.approx(0.52866, abs=5e-5)
    assert result["kappa"]["volunteers"]["standard"] == pytest.approx(0.431, abs=5e-4)
    # Table 7 (close and near merged): thesis 0.59107.
    assert result["kappa"]["volunteers_merged"]["thesis"] == pytest.approx(0.59107, abs=5e-5)


def test_table6_is_the_printed_matrix(result):
    table = result["tables"]["table6"]
    assert table["labels"] == ["behind", "front", "left", "right", "close", "near"]
    assert table["matrix"] == [[3, 0, 1, 1, 0, 0], [0, 5, 1, 2, 1, 0], [1, 0, 2, 0, 0, 0],
                               [0, 0, 0, 3, 0, 0], [0, 2, 0, 1, 4, 0], [0, 1, 0, 2, 2, 0]]
    assert table["column_totals"] == [4, 8, 4, 9, 7, 0]
    assert table["agreements"] == 17
    assert table["chance_agreement"] == pytest.approx(0.17578, abs=5e-6)
    assert table["by_chance"][0] == pytest.approx(4 / 32 * 5 / 32)


def test_volunteers_against_the_system(result):
    t9, t10 = result["tables"]["table9"], result["tables"]["table10"]
    assert t9["n"] == 64 and t10["n"] == 64
    assert t9["column_totals"][t9["labels"].index("front")] == 24
    # The standard kappa is near chance; the thesis formula inflates it to about 0.25.
    assert abs(t9["kappa_standard"]) < 0.1
    assert 0.2 < t9["kappa_thesis"] < 0.3
    assert t10["kappa_thesis"] > t9["kappa_thesis"]
    assert "close/near" in t10["labels"] and "near" not in t10["labels"]


def test_reversed_answers_read_as_counterparts():
    counterpart = evaluate_file(TABLE24, reversed_as="counterpart")
    t9 = counterpart["tables"]["table9"]
    # Reading "left (reversed)" as "right" gives the column totals printed in Table 9.
    assert t9["column_totals"] == [10, 24, 6, 10, 8, 6]
    assert counterpart["system_reversed_answers"] == 2


def test_kappa_formulas():
    a = ["x", "x", "y", "y", "z"]
    b = ["x", "y", "y", "y", "z"]
    assert standard_kappa(a, b) == pytest.approx(cohen_kappa_score(a, b))
    # 4 agreements, chance (2*1 + 2*3 + 1*1) / 25 = 0.36
    assert thesis_kappa(a, b) == pytest.approx((4 - 0.36) / (5 - 0.36))
    assert standard_kappa(["a"] * 3, ["a"] * 3) == 1.0


def test_table8_from_the_agreement_columns(result):
    assert result["table8"]["volunteer1"]["guesses"] == 32
    assert result["table8"]["volunteer1"]["correct"] + \
        result["table8"]["volunteer1"]["incorrect"] == 32


def test_cli_json_and_text(capsys):
    assert main(["eval", "agreement", "--data", str(TABLE24), "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert set(data["kappa"]) == {"volunteers", "volunteers_merged", "volunteers_vs_system",
                                  "volunteers_vs_system_merged"}
    assert main(["eval", "agreement", "--data", str(TABLE24)]) == 0
    out = capsys.readouterr().out
    for title in ("Table 6", "Table 7", "Table 9", "Table 10"):
        assert title in out
    assert "standard (sklearn): 0.431" in out and "0.529" in out


@pytest.mark.parametrize("text, message", [
    ("position\tvolunteer1\tvolunteer2\tsystem\tmood\n1\tfront\tfront\tnear\thappy\n",
     "unknown column(s) mood"),
    ("position\tvolunteer1\tsystem\n1\tfront\tnear\n", "volunteer2 are missing"),
    ("", "empty"),
    ("volunteer1\tvolunteer2\tsystem\n", "no judgements"),
    ("volunteer1\tv1_agrees_with_system\tvolunteer2\tsystem\nfront\tyes\tfront\tnear\n",
     "must be 0 or 1"),
    ("volunteer1\tvolunteer2\tsystem\nfront\tnear\n", "expected 3"),
])
def test_bad_judgement_files_name_the_file(tmp_path, capsys, text, message):
    path = tmp_path / "judgements.tsv"
    path.write_text(text)
    with pytest.raises(DataFileError) as info:
        read_judgements(path)
    assert str(path) in str(info.value) and message in str(info.value)
    assert main(["eval", "agreement", "--data", str(path)]) == 2
    err = capsys.readouterr().err
    assert str(path) in err and "Traceback" not in err
