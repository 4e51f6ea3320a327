"""The one name normaliser and terminal escaping (issue 16, item 6)."""

from __future__ import annotations

import os

import pytest

from kille_voice.cli import main
from kille_voice.knowledge.store import KnowledgeStore, normalize_name
from kille_voice.errors import StoreError
from kille_voice.language.names import (MAX_NAME_LENGTH, NameProblem, clean_name, has_bad_characters,
                               plain_name, terminal_text)


@pytest.mark.parametrize("raw, clean", [
    ("  Paint  Can ", "paint can"), ("BOOK", "book"), ("Cafe\u0301", "caf\u00e9"),
    ("a\u00a0b", "a b"), ("tab\tand\nnewline", "tab and newline"), ("x" * MAX_NAME_LENGTH,
                                                                   "x" * MAX_NAME_LENGTH)])
def test_clean_names(raw, clean):
    assert clean_name(raw) == clean
    assert normalize_name(raw) == clean                 # the store uses the same one


@pytest.mark.parametrize("raw, reason", [
    ("bo\x07ok", "control"), ("a\x1bb", "control"), ("a\x7fb", "control"),
    ("a\x85b", "control"), ("a\x9bb", "control"), ("a\x1cb", "control"),   # split() eats \x1c
    ("caf\udce9", "not UTF-8"), ("b\u202eook", "direction"), ("b\u2066ook", "direction"),
    ("bo\u200bok", "invisible"), ("bo\u200dok", "invisible"), ("\ufeffbook", "invisible"),
    ("bo\u00adok", "invisible"), ("", "empty"), ("   ", "empty"),
    ("x" * (MAX_NAME_LENGTH + 1), "at most"), ("x" * 10**6, "at most")])
def test_hostile_names_are_refused_with_one_sentence(raw, reason):
    with pytest.raises(NameProblem, match=reason) as info:
        clean_name(raw)
    assert str(info.value).endswith(".") and "\n" not in str(info.value)
    assert not any(ch in str(info.value) for ch in "\x07\x1b\u202e\u200b")   # shown escaped
    with pytest.raises(StoreError):
        normalize_name(raw)


def test_plain_name_never_raises_and_has_bad_characters_agrees():
    assert plain_name(None) == "" and plain_name(" Paint  CAN ") == "paint can"
    assert has_bad_characters("bo\x07ok") and has_bad_characters("a\u202eb")
    assert not has_bad_characters("this is a book\n")


def test_terminal_text_escapes_what_would_drive_the_terminal():
    text = terminal_text("\x1b[31mred\x07 \u202eevil\u200b\nnext\tline")
    assert text == "\\x1b[31mred\\x07 \\u202eevil\\u200b\nnext\tline"
    assert terminal_text("caf\udce9") == "caf\\udce9"     # printable on any terminal
    terminal_text("caf\udce9").encode("utf-8")


def test_this_is_a_bo_bell_ok_learns_nothing(tmp_path, capsys):
    from test_dialogue_scenes import write_scenes
    write_scenes(tmp_path, ["book"])
    script = tmp_path / "s.txt"
    script.write_text("show scenes/book\nsay this is a bo\x07ok\nsay this is a \x1b[31mred\n"
                      "say this is a bo\u200bok\n")
    db = tmp_path / "k.sqlite3"
    old = os.getcwd()
    os.chdir(tmp_path)
    try:
        assert main(["chat", "--script", str(script), "--db", str(db)]) == 0
    finally:
        os.chdir(old)
    capsys.readouterr()
    with KnowledgeStore(db) as store:
        assert store.objects() == []                   # not "bo", not "31mred", not "bo ok"


def test_a_taught_name_is_stored_normalised(tmp_path, capsys):
    from test_dialogue_scenes import write_scenes
    write_scenes(tmp_path, ["book"])
    db = tmp_path / "k.sqlite3"
    assert main(["learn", "  Cafe\u0301  Mug ", str(tmp_path / "scenes" / "book"),
                 "--db", str(db)]) == 0
    assert "Learned caf\u00e9 mug" in capsys.readouterr().out
    with KnowledgeStore(db) as store:
        assert [o.name for o in store.objects()] == ["caf\u00e9 mug"]


def test_the_live_terminal_escapes_what_the_page_typed():
    """The agent echoed ESC[31m typed on the live page to its terminal raw (issue 16)."""
    import io
    from kille_voice.live.session import LiveSession
    out = io.StringIO()
    LiveSession(out=out, stdin=io.StringIO()).say_line("U: \x1b[31mred\u202e")
    assert out.getvalue() == "U: \\x1b[31mred\\u202e\n"
