"""``bench live``'s printed table: every row, the closing silence it includes and the load."""

from __future__ import annotations

from kille_voice.bench.live import LiveBenchSettings, format_report

import pytest


def test_the_report_names_each_row_the_silences_and_the_load():
    report = {"wav": "in-01b", "vad_end_silence_ms": 600, "vad_settle_silence_ms": 300,
              "load_average_1min": {"before": 2.5, "after": 3.25},
              "rows": [{"mode": "vad", "objects": 10, "measured": 8, "missed": 0, "p50_ms": 812.0,
                        "p95_ms": 990.0, "max_ms": 1001.0, "printed_p50_ms": 760.0,
                        "heard": "do you know what this is", "under_end_silence": 3},
                       {"mode": "ptt", "objects": 100, "measured": 7, "missed": 1,
                        "p50_ms": None, "p95_ms": None, "max_ms": None, "printed_p50_ms": None,
                        "heard": ""}]}
    text = format_report(report).splitlines()
    assert text[2].split()[:6] == ["vad", "10", "8", "812", "990", "1001"]
    assert text[3].split()[:3] == ["ptt", "100", "7"] and text[3].endswith("(1 missed)")
    assert ("closing silence: 300 ms when the decode in advance (made after that much of it) "
            "is a sure sentence that cannot go on, else 600 ms; answered before 600 ms: "
            "3 of 8 at 10 objects.") in text[4]
    assert text[5] == "Load average (1 min): 2.5 before, 3.25 after."


def test_bench_settings_are_validated():
    with pytest.raises(ValueError, match="objects"):
        LiveBenchSettings(objects=(0,))
    with pytest.raises(ValueError, match="modes"):
        LiveBenchSettings(modes=("loud",))
