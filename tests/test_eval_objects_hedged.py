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


def _rotation_result(right_at: set[str]):
    from kille_voice.eval.objects import ProtocolResult
    shown = ("cup", "book")
    conditions = tuple(f"yaw{a:03d}" for a in (0, 45, 90, 135, 180, 225, 270, 315))
    matrices = {c: ScoreMatrix(shown, shown, np.eye(2) * (0.5 if c in right_at else 0.0))
                for c in conditions}
    result = RecogniserResult("kille-voice", matrices, 4,
                              answers={c: shown if c in right_at else (None, None)
                                       for c in conditions})
    thesis = RecogniserResult("thesis", matrices, 2)
    return ProtocolResult("rotation", "x", shown, conditions, conditions,
                          {"kille-voice": result, "thesis": thesis}, "kille-voice", "thesis").to_dict()


def test_both_generators_side_by_side(capsys):
    from kille_voice.cli import main
    from kille_voice.eval.commands import format_side_by_side, side_by_side
    table = side_by_side({"synthetic": _rotation_result({"yaw000", "yaw045", "yaw315"}),
                          "studio": _rotation_result({"yaw000"})})
    assert table["synthetic"]["per_condition"]["45"] == 1.0
    assert table["studio"]["per_condition"]["45"] == 0.0
    assert table["synthetic"]["goal_accuracy"] == 0.5 and table["studio"]["goal_accuracy"] == 0.0
    text = format_side_by_side(table)
    assert "synthetic" in text and "studio" in text and "accuracy 90" in text
    assert main(["eval", "objects", "--both", "--keep", "somewhere"]) == 2
    assert "--keep takes one dataset" in capsys.readouterr().err
