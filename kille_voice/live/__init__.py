"""``kille-voice run``: the live agent (see ``live/session.py`` for the threads and why).

- ``camera.py``: the camera thread (read, perceive, recognise, publish; reconnect);
- ``inputs.py``: the input threads (typed lines, terminal keys, the microphone);
- ``session.py``: session set-up and the dialogue loop;
- ``demo.py``: the demo, a chat script played through the same agent.
"""

from kille_voice.live.camera import SETTLE_FRAMES, CameraWorker
from kille_voice.live.inputs import Heard, TerminalKeys, listen, read_lines
from kille_voice.live.session import LiveSession, RunSettings

__all__ = ["SETTLE_FRAMES", "CameraWorker", "Heard", "LiveSession", "RunSettings",
           "TerminalKeys", "listen", "read_lines"]
