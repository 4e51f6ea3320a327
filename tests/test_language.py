"""The language package's two "one of" promises (issue 17.2): one name normaliser with one
length limit for every stage, and one reader of relations.tsv for the grammar and the models."""

from __future__ import annotations

import pytest

from kille_voice.errors import GrammarError
from kille_voice.knowledge.store import StoreError, normalize_name
from kille_voice.language.grammar import Grammar
from kille_voice.language.names import MAX_NAME_LENGTH, NameProblem, clean_name, grammar_name
from kille_voice.language.relations import read_counterparts, read_relation_pairs
from kille_voice.nlu.parse import IntentParser
from kille_voice.perception.relations import load_counterparts

GRAMMAR = ("#JSGF V1.0;\ngrammar g;\npublic <s> = this is a <object> {slot=object} {intent=learn}"
           " | the <object> {slot=target} is <relation> {slot=relation} the <object> "
           "{slot=landmark} {intent=relation};\n")


def _longest_name(length: int) -> str:
    name = "ab"
    while len(name) + 3 <= length:
        name += " ab"
    return name + "c" * (length - len(name))


def test_every_stage_takes_names_up_to_the_one_limit_and_no_longer():
    fits, too_long = _longest_name(MAX_NAME_LENGTH), _longest_name(MAX_NAME_LENGTH + 1)
    assert (len(fits), len(too_long)) == (MAX_NAME_LENGTH, MAX_NAME_LENGTH + 1)
    grammar = Grammar.from_string(GRAMMAR)
    # store, grammar and parser agree on the name that fits ...
    assert clean_name(fits) == normalize_name(fits) == grammar_name(fits) == fits
    assert fits in grammar.with_vocabulary([fits], strict=True).objects
    # ... and on the one a character longer (the grammar allowed 100 until issue 17).
    with pytest.raises(NameProblem):
        clean_name(too_long)
    with pytest.raises(StoreError):
        normalize_name(too_long)
    assert grammar_name(too_long) is None
    assert grammar.unusable_names([fits, too_long]) == [too_long]
    with pytest.raises(GrammarError, match="cannot be an object name"):
        grammar.with_vocabulary([too_long], strict=True)
    parser = IntentParser(grammar)
    assert parser.parse(f"this is a {fits}", known_objects=[fits]).slots == {"object": fits}


def test_the_grammar_spelling_is_the_store_spelling_of_the_same_name():
    for typed in ("  Teddy   Bear ", "PAINT CAN", "t-shirt", "o'neill"):
        assert grammar_name(typed) == clean_name(typed)
    # What the store refuses, the grammar leaves out too, and vice versa for grammar syntax.
    assert grammar_name("bo\x07ok") is None and grammar_name("bo\u200bok") is None
    assert grammar_name("<b>") is None and clean_name("<b>") == "<b>"


def test_a_comment_above_the_header_does_not_make_header_words_relations(tmp_path):
    (tmp_path / "g.jsgf").write_text(GRAMMAR)
    (tmp_path / "relations.tsv").write_text(
        "# relations of my table\nrelation\tcounterpart\nabove\tbelow\nbelow\tabove\n")
    grammar = Grammar.load(tmp_path / "g.jsgf")
    assert grammar.relations == ("above", "below")
    assert grammar.match("the lamp is relation the cup") is None
    # The models read the same lines the same way.
    table = load_counterparts(tmp_path / "relations.tsv")
    assert table == {"above": "below", "below": "above"}
    assert set(table) | set(table.values()) == set(grammar.relations)


def test_the_shipped_table_gives_the_grammar_and_the_models_the_same_relations():
    table = read_counterparts()
    assert set(Grammar.load().relations) == set(table) | set(table.values())


@pytest.mark.parametrize("text, line, message", [
    ("above\tbelow\n", 1, "header"),
    ("# c\n\nrelation\tcounterpart\nabove below\n", 4, "tab"),
    ("relation\tcounterpart\nabove\t<b>\n", 2, "cannot be a relation name"),
])
def test_a_bad_table_is_refused_alike_by_grammar_and_models(tmp_path, text, line, message):
    (tmp_path / "g.jsgf").write_text(GRAMMAR)
    path = tmp_path / "relations.tsv"
    path.write_text(text)
    for read in (read_relation_pairs, load_counterparts,
                 lambda _: Grammar.load(tmp_path / "g.jsgf")):
        with pytest.raises(GrammarError, match=message) as caught:
            read(path)
        assert (caught.value.path, caught.value.line) == (str(path), line)


def test_an_empty_table_is_no_relations_for_the_grammar_and_an_error_for_the_models(tmp_path):
    path = tmp_path / "relations.tsv"
    path.write_text("# nothing yet\n")
    assert read_relation_pairs(path) == []
    with pytest.raises(GrammarError, match="empty"):
        load_counterparts(path)
