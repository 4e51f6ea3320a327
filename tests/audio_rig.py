"""The virtual audio rig for tests: ``kille_voice.audio.rig`` and a pytest fixture.

``rig`` starts a private PulseAudio (virtual microphone ``kille_mic``, virtual speaker
``kille_speaker``) for one test and stops it after; nothing reaches the user's own sound
server. Without PulseAudio installed the tests that need it are skipped with the reason
naming the Debian packages (CI installs them).
"""

from __future__ import annotations

import pytest

from kille_voice.audio.rig import (MISSING, PACKAGES, AudioRig, Recording, RigError,  # noqa: F401
                                   missing_tools, sound_spans)

needs_pulseaudio = pytest.mark.skipif(bool(missing_tools()), reason=MISSING)


@pytest.fixture
def rig(tmp_path):
    with AudioRig(tmp_path / "pa") as started:
        yield started
