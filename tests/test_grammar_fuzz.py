"""Fuzzing the grammar loader and matcher: any file either loads or raises GrammarError
(naming the file), and a loaded grammar answers every question without raising."""

from __future__ import annotations

import itertools

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from kille_voice.language import jsgf
from kille_voice.language.grammar import Grammar
from kille_voice.errors import GrammarError

FUZZ = settings(max_examples=150, deadline=None,
                suppress_health_check=[HealthCheck.function_scoped_fixture,
                                       HealthCheck.too_slow])

# Pieces of JSGF, so that random files get past the tokenizer and into the parser.
PIECES = ["#JSGF V1.0;", "grammar g;", "public", "<s>", "<t>", "<object>", "<relation>",
          "<NULL>", "<VOID>", "=", ";", "|", "(", ")", "[", "]", "*", "+", "{intent=bye}",
          "{intent=learn}", "{slot=object}", "{slot=target}", "{oops}", "hello", "box",
          '"two words"', "/5/", "//note\n", "/*", "*/", "\n", "import <x.*>;", "<", ">", "{",
          "}", "\"", "\u00e9t\u00e9", "\U0001f600"]

jsgf_soup = st.lists(st.sampled_from(PIECES), max_size=40).map(" ".join)
well_formed_start = st.lists(st.sampled_from(PIECES), max_size=25).map(
    lambda parts: "#JSGF V1.0;\ngrammar g;\npublic <s> = " + " ".join(parts))


def check_loaded(grammar: Grammar, probe: str) -> None:
    """A grammar that loaded must be usable everywhere without raising."""
    sentences = list(itertools.islice(grammar.sentences(), 30))
    for sentence in sentences[:5]:
        # A tagged grammar's sentence has its Intent, a plain grammar's is a transcript.
        heard = grammar.heard(sentence)
        assert heard is not None
        assert (grammar.match(sentence) is not None) == grammar.tagged
    assert grammar.match(probe) is None or grammar.match(probe).name
    grammar.vocabulary()
    text = grammar.to_jsgf()
    again = Grammar.from_string(text)           # what we write, we can read back
    assert list(itertools.islice(again.sentences(), 30)) == sentences


@FUZZ
@given(text=st.one_of(st.text(max_size=300), jsgf_soup, well_formed_start), probe=st.text())
def test_any_grammar_file_loads_or_raises_grammar_error(tmp_path_factory, text, probe):
    path = tmp_path_factory.mktemp("g") / "fuzz.jsgf"
    path.write_text(text, encoding="utf-8")
    try:
        grammar = Grammar.load(path)
    except GrammarError as exc:
        assert exc.path == str(path)
        assert str(exc).startswith(str(path))
        return
    check_loaded(grammar, probe)


@FUZZ
@given(data=st.binary(max_size=300))
def test_random_bytes_load_or_raise_grammar_error(tmp_path_factory, data):
    path = tmp_path_factory.mktemp("g") / "bytes.jsgf"
    path.write_bytes(data)
    try:
        Grammar.load(path)
    except GrammarError as exc:
        assert exc.path == str(path)


@FUZZ
@given(text=st.text())
def test_default_grammar_match_never_raises(text):
    result = GRAMMAR.match(text)
    assert result is None or result.confidence == 1.0


@FUZZ
@given(objects=st.lists(st.text(max_size=30), max_size=5),
       relations=st.lists(st.text(max_size=30), max_size=3), probe=st.text(max_size=60))
def test_growing_with_any_names_never_breaks_the_grammar(objects, relations, probe):
    grown = GRAMMAR.with_vocabulary(objects=objects, relations=relations)
    grown.match(probe)
    jsgf.parse_jsgf(grown.to_jsgf())          # still valid JSGF
    for name in grown.objects[len(GRAMMAR.objects):]:
        assert grown.match(f"this is a {name}").slots == {"object": name}


GRAMMAR = Grammar.load()
with open(GRAMMAR.path, encoding="utf-8") as handle:
    DEFAULT_TEXT = handle.read()


def test_very_long_input_is_not_a_sentence():
    assert GRAMMAR.match("this is a book " * 7000) is None          # ~100k characters
    assert GRAMMAR.match("x" * 100_000) is None


@pytest.mark.parametrize("text", [
    "public <s> = " + "(" * 5000 + "a" + ")" * 5000 + " {intent=bye};",
    "public <s> = a" + "*" * 5000 + " {intent=bye};",
    "public <s> = " + " ".join(["word"] * 5000) + " {intent=bye};",
    "public <s> = <r0> {intent=bye};\n" + "\n".join(f"<r{i}> = <r{i + 1}>;"
                                                    for i in range(3000)) + "\n<r3000> = hi;",
])
def test_deep_or_huge_grammars_are_refused_or_work(tmp_path, text):
    path = tmp_path / "deep.jsgf"
    path.write_text("#JSGF V1.0;\ngrammar deep;\n" + text)
    try:
        grammar = Grammar.load(path)
    except GrammarError as exc:
        assert exc.path == str(path) and exc.line is not None
        return
    # A long flat sentence is fine: it loads, expands and matches.
    sentence = next(grammar.sentences())
    assert grammar.match(sentence) is None or grammar.match(sentence).name == "bye"
    Grammar.from_string(grammar.to_jsgf())


@FUZZ
@given(objects=st.text(max_size=200), relations=st.text(max_size=200))
def test_any_vocabulary_files_load_or_raise_grammar_error(tmp_path_factory, objects, relations):
    folder = tmp_path_factory.mktemp("v")
    (folder / "kille.jsgf").write_text(DEFAULT_TEXT, encoding="utf-8")
    (folder / "objects.txt").write_text(objects, encoding="utf-8")
    (folder / "relations.tsv").write_text(relations, encoding="utf-8")
    try:
        grammar = Grammar.load(folder / "kille.jsgf")
    except GrammarError as exc:
        assert exc.path in (str(folder / "objects.txt"), str(folder / "relations.tsv"))
        assert exc.line is not None
        return
    for name in grammar.objects:
        assert grammar.match(f"where is the {name}").slots == {"object": name}
