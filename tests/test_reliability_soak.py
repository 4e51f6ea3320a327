"""``kille-voice bench soak`` at test size: a few kills, a couple of script rounds."""

from __future__ import annotations

import json

from kille_voice.bench.soak import SoakSettings, soak
from kille_voice.cli import main
from kille_voice.knowledge.store import KnowledgeStore


def test_bench_soak_command_reports_kills_integrity_and_turns(capsys, tmp_path):
    code = main(["bench", "soak", "--json", "--kills", "2", "--turns", "30", "--block", "10",
                 "--presentation-kills", "0",
                 "--dir", str(tmp_path)])
    report = json.loads(capsys.readouterr().out)
    assert code == 0
    crash, turns = report["crash"], report["soak"]
    assert crash["kills"] == 2 and crash["integrity"] == "ok"
    assert crash["lost_samples"] == 0 and crash["damaged_samples"] == 0
    assert crash["returned_samples"] >= 2
    assert turns["turns"] == 30 and [b["turns"] for b in turns["blocks"]] == [10, 20, 30]
    assert all(b["p99_ms"] >= b["p50_ms"] > 0 for b in turns["blocks"])
    assert turns["rss_start_mb"] > 0 and turns["integrity"] == "ok"
    # The script really went through the dialogue: it learned, recognised, merged, forgot.
    for act in ("learned", "merged", "forgot", "relation_learned", "knowledge"):
        assert turns["acts"].get(act, 0) >= 1, (act, turns["acts"])
    assert (tmp_path / "soak.sqlite3").exists() and (tmp_path / "crash.sqlite3").exists()


def test_soak_keeps_the_store_bounded(tmp_path):
    per_round = 12                             # turns in one round of script_round
    result = soak(tmp_path / "k.sqlite3", SoakSettings(turns=4 * per_round, block=per_round))
    stored = [b["samples_stored"] for b in result["blocks"]]
    assert max(stored) <= 8                    # forgetting keeps pace with learning
    with KnowledgeStore(tmp_path / "k.sqlite3") as store:
        assert store.integrity_check() == "ok"
        assert len(store.objects()) <= 2
