"""Object-recognition evaluation: the thesis's measures and its three protocols.

The thesis (section 5.1) judged its recogniser with a score matrix (Table 4: one row per object
shown, one column per object scored) and the *correct–next* measure (section 5.1.2): the score
of the correct object minus the best score of any incorrect one, positive exactly when the
recognition was right. The same two functions compute the thesis's own published tables
(``thesis_tables``) and the protocols here, so the numbers are comparable.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Mapping, Sequence

import numpy as np


def correct_next(scores: Mapping[str, float], correct: str) -> float:
    """Score of ``correct`` minus the highest score of any other name (thesis section 5.1.2).

    A name the recogniser did not score counts as 0; with no other name scored the
    correct score itself is returned (nothing competed with it).
    """
    right = float(scores.get(correct, 0.0))
    others = [float(v) for k, v in scores.items() if k != correct]
    return right - max(others, default=0.0)


@dataclass(frozen=True, eq=False)
class ScoreMatrix:
    """Scores in the thesis's Table 4 layout: ``values[i, j]`` = score of ``scored[j]``
    when ``shown[i]`` was shown. ``shown`` names are the correct answers of their rows."""

    shown: tuple[str, ...]
    scored: tuple[str, ...]
    values: np.ndarray

    def __post_init__(self) -> None:
        values = np.asarray(self.values, dtype=float)
        if values.shape != (len(self.shown), len(self.scored)):
            raise ValueError("values must have one row per shown and one column per scored name")
        object.__setattr__(self, "shown", tuple(self.shown))
        object.__setattr__(self, "scored", tuple(self.scored))
        object.__setattr__(self, "values", values)

    @classmethod
    def from_rows(cls, rows: Sequence[tuple[str, Mapping[str, float]]],
                  scored: Sequence[str]) -> "ScoreMatrix":
        """Build from (shown name, {scored name: score}) pairs; unscored names count 0."""
        values = [[float(scores.get(name, 0.0)) for name in scored] for _, scores in rows]
        return cls(tuple(n for n, _ in rows), tuple(scored),
                   np.array(values, dtype=float).reshape(len(rows), len(scored)))

    @classmethod
    def mean(cls, matrices: Sequence["ScoreMatrix"]) -> "ScoreMatrix":
        """Element-wise average of matrices with the same rows and columns (thesis Table 4)."""
        if not matrices:
            raise ValueError("no score matrices to average")
        first = matrices[0]
        for m in matrices[1:]:
            if m.shown != first.shown or m.scored != first.scored:
                raise ValueError("score matrices to average must have the same rows and columns")
        return cls(first.shown, first.scored, np.mean([m.values for m in matrices], axis=0))

    def row(self, i: int) -> dict[str, float]:
        return {name: float(v) for name, v in zip(self.scored, self.values[i])}

    def correct_next(self) -> list[float]:
        """Correct–next of every row, in row order."""
        return [correct_next(self.row(i), name) for i, name in enumerate(self.shown)]

    def recognised(self) -> list[str]:
        """The best-scoring name of every row (the thesis's bold-face cell)."""
        return [self.scored[int(np.argmax(self.values[i]))] if len(self.scored) else ""
                for i in range(len(self.shown))]

    def correct_count(self) -> int:
        """Rows whose correct name strictly beats every other name (correct–next > 0)."""
        return sum(1 for cn in self.correct_next() if cn > 0)

    def accuracy(self) -> float:
        return self.correct_count() / len(self.shown) if self.shown else 0.0

    def row_averages(self) -> list[float]:
        """Mean score of each row (the 'average' column of thesis Table 5)."""
        return [float(np.mean(r)) if len(r) else 0.0 for r in self.values]

    def to_dict(self) -> dict:
        return {"shown": list(self.shown), "scored": list(self.scored),
                "values": [[round(float(v), 6) for v in r] for r in self.values]}

    def to_markdown(self, digits: int = 3) -> str:
        """The matrix as a Markdown table; the correct cell is underlined, the best in bold."""
        lines = ["| shown \\ scored | " + " | ".join(self.scored) + " |",
                 "|---|" + "---|" * len(self.scored)]
        best = self.recognised()
        for i, name in enumerate(self.shown):
            cells = []
            for j, col in enumerate(self.scored):
                text = f"{self.values[i, j]:.{digits}f}"
                if col == name:
                    text = f"<u>{text}</u>"
                if col == best[i]:
                    text = f"**{text}**"
                cells.append(text)
            lines.append(f"| {name} | " + " | ".join(cells) + " |")
        return "\n".join(lines)
