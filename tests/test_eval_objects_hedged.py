"""The category protocol counts "I don't know this one; it looks like a cup" as right."""

from __future__ import annotations

import numpy as np

from kille_voice.eval.objects import RecogniserResult, ScoreMatrix


def test_hedged_answers_count_only_when_unknown_and_right():
    shown = ("cup", "book", "ball", "shoe")
    matrix = ScoreMatrix(shown, shown, np.zeros((4, 4)))
    result = RecogniserResult(
        "kille-voice", {"other1": matrix}, samples=4,
        answers={"other1": ("cup", None, None, "book")},
        # right name; hedged right; hedged wrong; a wrong name is not rescued by a hedge
        hedges={"other1": (None, "book", "cup", "shoe")})
    assert result.answered_correctly(["other1"]) == 0.25
    assert result.hedged_correctly(["other1"]) == 0.5
    assert RecogniserResult("x", {"other1": matrix}, 0).hedged_correctly(["other1"]) == 0.0
