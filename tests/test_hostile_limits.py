"""Issue 16's hostile inputs through the real command line, each in its own process.

The cases are kille_voice.bench.hostile's (the same ones ``kille-voice bench hostile``
reports); here every one must be refused cleanly: the expected exit status, no traceback,
one sentence, no file left behind, and a peak resident size (the child's own VmHWM) within
500 MB of an idle process. Times are not asserted (the machine is shared).
"""

from __future__ import annotations

import pytest

from kille_voice.bench import hostile

MIB = 1 << 20
MAX_ABOVE_IDLE_MB = 500


@pytest.fixture(scope="module")
def idle_mb(tmp_path_factory):
    return hostile.idle_rss_mb(tmp_path_factory.mktemp("idle"))


def _light_cases():
    return [c for c in hostile.cases() if not c.heavy]


@pytest.mark.parametrize("case", _light_cases(), ids=[c.name for c in _light_cases()])
def test_each_hostile_input_is_refused_cleanly(case, tmp_path, idle_mb):
    outcome = hostile.run_case(case, tmp_path)
    detail = (outcome.rc, outcome.stderr[-400:], outcome.new_files)
    assert outcome.expected_rc and outcome.no_traceback and outcome.one_sentence, detail
    assert outcome.rc == 0 or not outcome.new_files, detail
    assert outcome.peak_rss_mb - idle_mb < MAX_ABOVE_IDLE_MB, outcome.peak_rss_mb


def test_a_gzip_bomb_is_refused_while_inflating_within_bounded_memory(tmp_path, idle_mb):
    """300 MiB of 'exported' text (above the 256 MiB limit) in a gzip file of ~300 KB."""
    case = hostile.Case("exported bomb", "2", lambda d: [
        "knowledge", "import", hostile._gzip_stream(
            d / "b.kvk", b'{"format": "kille-voice-knowledge", "version": 1, "exported": "',
            b"a", 300 * MIB, b'", "objects": []}'), "--db", "k.sqlite3"])
    outcome = hostile.run_case(case, tmp_path)
    assert outcome.clean, (outcome.rc, outcome.stderr[-300:], outcome.new_files)
    assert "compression bomb" in outcome.stderr
    assert outcome.peak_rss_mb - idle_mb < MAX_ABOVE_IDLE_MB


def test_the_peak_reader_sees_a_child_that_allocates(tmp_path):
    """The memory bound can fail: a child holding 300 MB reports at least that."""
    import os
    import subprocess
    import sys
    import tempfile
    from pathlib import Path

    with tempfile.TemporaryDirectory() as scratch:
        peak_file = Path(scratch) / "peak"
        code = hostile._PEAK_WRAPPER.replace(
            "from kille_voice.cli import main\nsys.exit(main(sys.argv[1:]))",
            "block = bytearray(300 * 1024 * 1024)\nblock[::4096] = b'x' * len(block[::4096])")
        subprocess.run([sys.executable, "-c", code], check=True,
                       env=dict(os.environ, KILLE_PEAK_FILE=str(peak_file)))
        assert int(peak_file.read_text()) / 1024 > 300


def test_a_recording_may_be_longer_than_one_presentation(tmp_path):
    """The 300-frame cap is for one presentation or scene, not for a recorded camera."""
    from kille_voice.frames import MAX_FRAMES
    from kille_voice.sources.recorded import RecordedSource

    for i in range(MAX_FRAMES + 50):
        (tmp_path / f"f{i:04d}.rgb.png").touch()
    with RecordedSource(tmp_path, loop=False) as source:
        assert len(source) == MAX_FRAMES + 50
