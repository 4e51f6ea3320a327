"""Any JSGF grammar PocketSphinx reads (issue 13.3): the header's case, grammars without
tags (plain transcripts), imports between files of one folder, and the project's names only
where the grammar has <object>/<relation>. Real human recordings with their own grammars
(audio_fixtures/human/, from Debian's pocketsphinx-testdata) are decoded end to end."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from kille_voice.language.grammar import Grammar
from kille_voice.cli import main
from kille_voice.errors import GrammarError

HUMAN = Path(__file__).resolve().parent.parent / "audio_fixtures" / "human"


def write(folder: Path, name: str, text: str) -> Path:
    path = folder / name
    path.write_text(text, encoding="utf-8")
    return path


def test_the_header_version_may_be_lower_case(tmp_path):
    grammar = Grammar.load(write(tmp_path, "g.jsgf", "#JSGF v1.0;\ngrammar g;\n"
                                 "public <s> = hello {intent=bye};\n"))
    assert grammar.match("hello").name == "bye"
    with pytest.raises(GrammarError, match="header"):
        Grammar.load(write(tmp_path, "h.jsgf", "#JSGF V2.0;\ngrammar g;\npublic <s> = hi;\n"))


def test_a_grammar_without_tags_gives_plain_transcripts_and_no_project_names(tmp_path):
    grammar = Grammar.load(HUMAN / "cards" / "cards.gram")
    assert not grammar.tagged
    assert grammar.objects == () and grammar.relations == ()
    assert grammar.heard("ten of clubs").text == "ten of clubs"
    assert grammar.heard("Ten of Clubs!").text == "ten of clubs"
    assert grammar.heard("ten of clubs").name is None
    assert grammar.heard("of clubs ten") is None and grammar.match("ten of clubs") is None
    text = grammar.to_jsgf()
    assert "<object>" not in text and "<relation>" not in text
    assert "book" not in grammar.vocabulary()
    # Teaching names changes nothing in a grammar that has no place for them.
    assert grammar.with_vocabulary(["zorblax"]) is grammar
    # Its own tags (not kille-voice's) are fine in a plain grammar.
    tagged = Grammar.load(write(tmp_path, "t.jsgf", "#JSGF V1.0;\ngrammar t;\n"
                                "public <s> = (red {color} | blue) ball;\n"))
    assert tagged.heard("red ball").text == "red ball"


def test_project_names_go_only_where_the_grammar_has_their_rules(tmp_path):
    only_objects = Grammar.load(write(tmp_path, "o.jsgf", "#JSGF V1.0;\ngrammar o;\n"
                                      "public <s> = find <object> {slot=object} {intent=where_is};\n"))
    assert "book" in only_objects.objects and only_objects.relations == ()
    assert only_objects.match("find the book") is None
    assert only_objects.match("find book").slots == {"object": "book"}
    assert "<relation>" not in only_objects.to_jsgf()


def test_imports_between_grammar_files_of_one_folder(tmp_path):
    write(tmp_path, "digits.jsgf", "#JSGF V1.0;\ngrammar digits;\n"
          "public <digit> = one | two | three;\n<secret> = four;\n"
          "public <pair> = <digit> <digit>;\n")
    write(tmp_path, "colours.gram", "#JSGF V1.0;\ngrammar colours;\n"
          "public <colour> = red | green;\n")
    main_file = write(tmp_path, "main.jsgf", "#JSGF V1.0;\ngrammar main;\n"
                      "import <digits.*>;\nimport <colours.colour>;\n"
                      "public <s> = call <digit> | dial <digits.pair> | paint <colour>;\n")
    grammar = Grammar.load(main_file)
    sentences = set(grammar.sentences())
    assert {"call one", "dial two three", "paint green"} <= sentences
    assert not any("four" in s for s in sentences)
    # What PocketSphinx is given is one self-contained file that reads back the same.
    again = Grammar.from_string(grammar.to_jsgf())
    assert set(again.sentences()) == sentences


@pytest.mark.parametrize("files,error", [
    ({"main.jsgf": "import <nowhere.*>;\npublic <s> = hi;\n"}, "nowhere.jsgf"),
    ({"main.jsgf": "import <other.*>;\npublic <s> = hi <x>;\n",
      "other.jsgf": "#JSGF V1.0;\ngrammar other;\nimport <main.*>;\npublic <x> = yo;\n"},
     "circle"),
    ({"main.jsgf": "import <other.hidden>;\npublic <s> = hi <hidden>;\n",
      "other.jsgf": "#JSGF V1.0;\ngrammar other;\npublic <x> = yo;\n<hidden> = no;\n"},
     "no public rule"),
])
def test_import_errors_name_the_file_and_line(tmp_path, files, error):
    for name, body in files.items():
        head = "" if body.startswith("#JSGF") else "#JSGF V1.0;\ngrammar main;\n"
        write(tmp_path, name, head + body)
    with pytest.raises(GrammarError, match=error) as caught:
        Grammar.load(tmp_path / "main.jsgf")
    assert caught.value.line is not None
    with pytest.raises(GrammarError, match="load it from a file"):
        Grammar.from_string("#JSGF V1.0;\ngrammar g;\nimport <x.*>;\npublic <s> = hi;\n")


def _human_cases():
    manifest = json.loads((HUMAN / "manifest.json").read_text(encoding="utf-8"))
    return [(entry["file"], entry["grammar"], entry["text"]) for entry in manifest
            if entry.get("grammar")]


def test_real_human_recordings_decode_with_their_own_grammars(capsys):
    """Debian's pocketsphinx-testdata: five card games and the turtle sentence, each with
    the grammar its speakers read from; the plain PocketSphinx decoder gets 6 of 6."""
    cases = _human_cases()
    assert len(cases) >= 6
    got = {}
    for grammar in sorted({g for _, g, _ in cases}):
        files = [str(HUMAN / f) for f, g, _ in cases if g == grammar]
        assert main(["transcribe", "--engine", "sphinx", "--json", "--grammar",
                     str(HUMAN / grammar), *files]) == 0
        for line in capsys.readouterr().out.splitlines():
            record = json.loads(line)
            got[record["file"]] = record["text"]
    wrong = [(f, got[str(HUMAN / f)], text) for f, _, text in cases if got[str(HUMAN / f)] != text]
    assert wrong == []


def test_many_grammars_importing_each_other_are_read_once_each_and_bounded(tmp_path):
    """Twenty files that each import all the earlier ones: read once each (not 2^20 times);
    more grammars than the bound is one sentence naming the importing file and line."""
    import time

    for k in range(20):
        imports = "".join(f"import <g{i}.*>;\n" for i in range(k))
        body = f"w{k}" + (f" | <r{k - 1}>" if k else "")
        write(tmp_path, f"g{k}.jsgf", f"#JSGF V1.0;\ngrammar g{k};\n{imports}"
              f"public <r{k}> = {body};\n")
    started = time.perf_counter()
    grammar = Grammar.load(tmp_path / "g19.jsgf")
    assert time.perf_counter() - started < 10
    assert {f"w{i}" for i in range(20)} <= set(grammar.sentences())
    for k in range(20, 40):
        write(tmp_path, f"g{k}.jsgf", f"#JSGF V1.0;\ngrammar g{k};\nimport <g{k - 1}.*>;\n"
              f"public <r{k}> = w{k} | <r{k - 1}>;\n")
    with pytest.raises(GrammarError, match="grammars are imported") as caught:
        Grammar.load(tmp_path / "g39.jsgf")
    assert caught.value.path.endswith(".jsgf") and caught.value.line >= 3
