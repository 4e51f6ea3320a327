"""Push-to-talk and typing in one terminal, on a real pseudo-terminal in cbreak mode."""

from __future__ import annotations

import io
import os
import pty
import queue
import termios
import threading
import time

from kille_voice.audio.capture import PushToTalk
from kille_voice.live.inputs import TerminalKeys


def test_space_on_an_empty_line_is_push_to_talk_and_other_keys_type():
    inputs: queue.Queue = queue.Queue()
    echo = io.StringIO()
    keys = TerminalKeys(io.StringIO(), inputs, PushToTalk(), echo)
    keys.key(" ", 0.0)
    assert keys.ptt.talking and "[listening" in echo.getvalue()
    keys.ptt.tick(1.0)
    keys.key(" ", 2.0)                       # a second tap ends the utterance
    assert not keys.ptt.talking and keys.ptt.take_ended() == 1
    for t, char in enumerate("what iz\x7fs this"):
        keys.key(char, 3.0 + t)
    assert not keys.ptt.talking              # spaces inside a line are just spaces
    keys.key("\r", 30.0)
    item = inputs.get_nowait()
    assert (item.kind, item.text, item.source) == ("text", "what is this", "typed")
    keys.key("\x04", 31.0)
    assert inputs.get_nowait().kind == "eof"


def test_terminal_is_put_in_cbreak_mode_and_restored():
    master, slave = pty.openpty()
    stream = os.fdopen(slave, "r")
    try:
        before = termios.tcgetattr(slave)
        inputs: queue.Queue = queue.Queue()
        stop = threading.Event()
        with TerminalKeys(stream, inputs, PushToTalk(), io.StringIO()) as keys:
            assert not termios.tcgetattr(slave)[3] & termios.ICANON
            reader = threading.Thread(target=keys.run, args=(stop,), daemon=True)
            reader.start()
            os.write(master, b" ")             # space first: push-to-talk, not text
            deadline = time.monotonic() + 5
            while not keys.ptt.talking and time.monotonic() < deadline:
                time.sleep(0.02)
            assert keys.ptt.talking
            os.write(master, b" forget book\r")
            item = inputs.get(timeout=5)
            assert item.text == "forget book"
            stop.set()
            reader.join(timeout=5)
        assert termios.tcgetattr(slave)[3] == before[3]
    finally:
        stream.close()
        os.close(master)
