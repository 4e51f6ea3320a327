"""SIGKILL ``kille-voice learn NAME DIR`` during a presentation: none of its views or all.

Issue 16: on 13 views, a kill once the first sample appeared left 1-2 views in 5 of 5
trials. These runs use the real command line on rendered frames and a real SQLite file.
"""

from __future__ import annotations

import json
import sys

from kille_voice.bench import crash
from kille_voice.cli import main


def test_bench_soak_kills_presentations_and_none_is_left_partial(capsys, tmp_path):
    code = main(["bench", "soak", "--json", "--kills", "0", "--turns", "0",
                 "--presentation-kills", "3", "--dir", str(tmp_path)])
    report = json.loads(capsys.readouterr().out)["presentations"]
    assert code == 0
    assert report["kills"] == 3 and report["views_per_presentation"] == 13
    assert report["partial_presentations"] == 0 and report["integrity"] == "ok"
    assert report["left_none"] + report["left_complete"] == 3
    assert set(report["by_moment"]) == set(crash.KILL_MOMENTS)


# A learner that stores each view in its own transaction, as `learn` did before issue 16.
_ONE_VIEW_AT_A_TIME = """
import sys, time
from kille_voice.bench.crash import sample_features
from kille_voice.knowledge.store import KnowledgeStore
with KnowledgeStore(sys.argv[1]) as store:
    for seq in range(13):
        store.learn("gnome", sample_features(seq))
        time.sleep(0.15)
"""


def test_the_kill_loop_notices_a_partial_presentation(tmp_path, monkeypatch):
    """The check can fail: per-view transactions, killed at the first sample, are partial."""
    monkeypatch.setattr(crash, "_learn_command",
                        lambda frames, db: [sys.executable, "-c", _ONE_VIEW_AT_A_TIME, str(db)])
    monkeypatch.setattr(crash, "render_presentation", lambda folder, views=13: folder)
    report = crash.kill_presentations(tmp_path, kills=1)      # kill 0: at the first sample
    assert report.views_per_presentation == 13
    assert report.partial_presentations == 1, report.to_dict()
