"""The chat script format: commands, comments, and errors that name file and line."""

from __future__ import annotations

import pytest

from kille_voice.dialogue.script import parse_line, read_script
from kille_voice.errors import KilleError


def test_a_script_is_commands_with_comments_and_blank_lines_skipped(tmp_path):
    path = tmp_path / "s.txt"
    path.write_text("# a session\n\nshow scenes/book scenes/book2\nsay  this is a book \n"
                    "hear $HOME/x.wav\nshow nothing\n   # indented comment\n")
    lines = read_script(path)
    assert [(l.command, l.argument) for l in lines] == [
        ("show", "scenes/book scenes/book2"), ("say", "this is a book"),
        ("hear", "$HOME/x.wav"), ("show", "nothing")]
    assert [l.line for l in lines] == [3, 4, 5, 6]
    assert [str(p) for p in lines[0].paths()] == ["scenes/book", "scenes/book2"]
    assert "$HOME" not in str(lines[2].paths()[0])


def test_an_unknown_command_names_the_file_and_line(tmp_path):
    path = tmp_path / "bad.txt"
    path.write_text("say hello\nshout this is a book\n")
    with pytest.raises(KilleError, match=r"bad\.txt:2: unknown command 'shout'"):
        read_script(path)


def test_show_and_hear_need_an_argument():
    with pytest.raises(KilleError, match="<stdin>:4: 'hear' needs a WAV file"):
        parse_line("hear", line=4)
    with pytest.raises(KilleError, match="'show' needs"):
        parse_line("show   ")


def test_interactive_text_is_a_typed_turn_unless_it_is_a_command():
    assert parse_line("what is this", default="say").command == "say"
    assert parse_line("what is this", default="say").argument == "what is this"
    assert parse_line("show nothing", default="say").command == "show"
    assert parse_line("# nothing", default="say") is None


def test_a_missing_script_is_one_sentence(tmp_path):
    with pytest.raises(KilleError, match="There is no chat script at"):
        read_script(tmp_path / "nope.txt")
