"""The thesis's own baseline data (Appendix B, Tables 11–14) and the tables derived from it.

The file format is tab-separated with ``#`` comment lines: a header
``round  shown  <scored name> ...`` and one line per (round, shown object). From the four
rounds the thesis derived Table 4 (the element-wise average) and Table 5 (per shown object:
the row average, the standard deviation of the row's values over the four rounds, and the
correct–next of the averaged row); ``table4`` and ``table5`` recompute them with the same
``correct_next`` the evaluation protocols use.
"""

from __future__ import annotations

import csv
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from kille_voice.errors import DataFileError
from kille_voice.eval.objects import ScoreMatrix


@dataclass(frozen=True)
class Table5Row:
    shown: str
    average: float
    standard_deviation: float
    correct_next: float


def load_rounds(path: str | Path) -> list[ScoreMatrix]:
    """One ``ScoreMatrix`` per learning round, in round order; DataFileError when malformed."""
    path = Path(path)
    try:
        lines = [ln for ln in path.read_text(encoding="utf-8").splitlines()
                 if ln.strip() and not ln.startswith("#")]
    except (OSError, UnicodeDecodeError) as exc:
        raise DataFileError(f"cannot read the score table {path}: {exc}.") from exc
    rows = list(csv.reader(lines, delimiter="\t"))
    if not rows or rows[0][:2] != ["round", "shown"] or len(rows[0]) < 3:
        raise DataFileError(f"{path} must start with a header 'round<TAB>shown<TAB><names>...'.")
    scored = tuple(rows[0][2:])
    by_round: dict[int, list[tuple[str, dict[str, float]]]] = {}
    for number, row in enumerate(rows[1:], start=2):
        if len(row) != len(rows[0]):
            raise DataFileError(f"{path} line {number} has {len(row)} fields, "
                                f"the header has {len(rows[0])}.")
        try:
            round_no = int(row[0])
            values = [float(v) for v in row[2:]]
        except ValueError as exc:
            raise DataFileError(f"{path} line {number} has a value that is not a number.") from exc
        by_round.setdefault(round_no, []).append((row[1], dict(zip(scored, values))))
    matrices = [ScoreMatrix.from_rows(by_round[r], scored) for r in sorted(by_round)]
    if any(m.shown != matrices[0].shown for m in matrices):
        raise DataFileError(f"{path}: every round must list the same shown objects in the same order.")
    return matrices


def table4(rounds: list[ScoreMatrix]) -> ScoreMatrix:
    """Thesis Table 4: the score matrix averaged over the learning rounds."""
    return ScoreMatrix.mean(rounds)


def table5(rounds: list[ScoreMatrix]) -> list[Table5Row]:
    """Thesis Table 5, one row per shown object."""
    mean = table4(rounds)
    stacked = np.stack([m.values for m in rounds])          # round x shown x scored
    averages = mean.row_averages()
    cns = mean.correct_next()
    return [Table5Row(shown=name, average=averages[i],
                      # the thesis's deviation is over all the row's values in every round
                      standard_deviation=float(np.std(stacked[:, i, :], ddof=1)),
                      correct_next=cns[i])
            for i, name in enumerate(mean.shown)]
