"""The demo is a chat script (dialogue/script.py format) whose show lines name rendered objects."""

import pytest

from kille_voice.errors import KilleError
from kille_voice.live.demo import DEMO_SCRIPT, demo_lines, scene_objects


def test_the_demo_script_is_show_and_say_lines_in_the_chat_script_format():
    lines = demo_lines()
    said = [line.argument for line in lines if line.command == "say"]
    assert said == ["this is a book", "this is a cup", "what is this",
                    "the cup is to the left of the book", "where are these", "what do you know"]
    shown = [[(o.name, o.position_mm, o.yaw_deg) for o in scene_objects(line)]
             for line in lines if line.command == "show"]
    assert shown[3] == [("cup", (-170.0, 30.0, 840.0), 0.0), ("book", (150.0, 0.0, 860.0), 0.0)]
    assert shown[2] == [("book", (40.0, 0.0, 870.0), 12.0)]


@pytest.mark.parametrize("bad, message", [
    ("show cup@1,2", "<demo>:1: 'cup@1,2' is not NAME@X,Y,Z"),
    ("show cup", "<demo>:1: 'cup' is not NAME@X,Y,Z"),
    ("show cup@1,2,x", "<demo>:1: 'cup@1,2,x' is not NAME@X,Y,Z"),
    ("show cup@nan,0,800", "<demo>:1: 'cup@nan,0,800': "),
    ("hear a.wav", "<demo>:1: the demo script has no recordings to hear."),
    ("dance now", "<demo>:1: unknown command 'dance'"),
])
def test_a_bad_demo_line_is_one_sentence_naming_the_line(bad, message):
    with pytest.raises(KilleError) as caught:
        demo_lines(bad + "\n" + DEMO_SCRIPT)
    assert str(caught.value).startswith(message)
