"""The trained intent parser (issue 13.1): templates from the grammar and paraphrases.txt,
an out-of-domain class, slots from the template fit, a meaningful confidence, the typo
suggestion and ``bench nlu``. Real sklearn training, real spaCy where installed."""

from __future__ import annotations

import json

import pytest

from kille_voice.language.grammar import Grammar
from kille_voice.bench.nlu import read_rows, run_nlu_bench, score, session_names
from kille_voice.cli import main
from kille_voice.errors import DataFileError, GrammarError
from kille_voice.nlu.align import RELATION_MARK, align
from kille_voice.nlu.model import training_set
from kille_voice.nlu.parse import CHANGING, IntentParser, ParserSettings
from kille_voice.nlu.suggest import suggest, word_distance
from kille_voice.nlu.templates import expand_pattern, grammar_templates, read_paraphrases


@pytest.fixture(scope="module")
def parser() -> IntentParser:
    return IntentParser(Grammar.load(), nlp="auto")


def reading(intent):
    return None if intent is None else (intent.name, dict(intent.slots))


# The issue's own examples of what other people type.
ISSUE_EXAMPLES = [
    ("what do you reckon this is", "recognize", {}),
    ("would you kindly forget the kettle", "forget", {"object": "kettle"}),
    ("the thing on the table is a kettle", "learn", {"object": "kettle"}),
    ("spot on", "correct", {}),
    ("i have to go now", "bye", {}),
    ("how do these stand", "where_these", {}),
]


@pytest.mark.parametrize("text,intent,slots", ISSUE_EXAMPLES)
def test_the_issues_paraphrases(parser, text, intent, slots):
    assert reading(parser.parse(text)) == (intent, slots)


@pytest.mark.parametrize("text", ["switch off the radio", "i like pizza", "turn on the lights",
                                  "what time is it", "tell me a joke", "hello there",
                                  "blah blah", "my phone is broken"])
def test_out_of_domain_sentences_are_refused(parser, text):
    assert parser.parse(text) is None


def test_confidence_scale(parser):
    assert parser.parse("this is a book").confidence == 1.0            # grammar sentence
    assert parser.parse("spot on").confidence == 0.95                  # paraphrase line
    free = parser.parse("ok so this one here is a stapler")
    assert reading(free) == ("learn", {"object": "stapler"})
    assert ParserSettings().floor <= free.confidence <= 0.94
    # A knowledge-changing reading of a name nobody taught is less sure than of a known one.
    known = parser.parse("could you please forget the gnome", known_objects=["gnome"])
    unknown = parser.parse("could you please forget the dragon")
    assert known.name == unknown.name == "forget"
    assert unknown.confidence < known.confidence


def test_explain_says_how_a_sentence_was_read(parser):
    assert parser.explain("this is a book").how == "grammar"
    assert parser.explain("nope").how == "paraphrase"
    free = parser.explain("would you kindly forget the kettle")
    assert free.how == "model" and free.template and free.probabilities["forget"] > 0.5
    assert parser.explain("switch off the radio").intent is None


def test_a_sentence_added_to_the_grammar_is_understood_in_other_words(tmp_path):
    """The parser trains from whatever the grammar says: a new intent phrasing in the
    grammar becomes a template, and close paraphrases of it are read too."""
    text = open(Grammar.load().path, encoding="utf-8").read()
    grown = text.replace("<bye> = [thank you] (goodbye | bye)",
                         "<bye> = [thank you] (goodbye | bye)\n      | (cheerio | ta ta) mate")
    assert grown != text
    path = tmp_path / "kille.jsgf"
    path.write_text(grown, encoding="utf-8")
    paraphrases = tmp_path / "p.txt"
    paraphrases.write_text("ood\tswitch off the radio\nlearn\tthis is {object}\n", encoding="utf-8")
    parser = IntentParser(Grammar.load(path), nlp="rules", paraphrases=paraphrases)
    assert parser.parse("cheerio mate").confidence == 1.0
    assert reading(parser.parse("well cheerio then mate")) == ("bye", {})


def test_paraphrase_file_format(tmp_path):
    good = tmp_path / "good.txt"
    good.write_text("# a note\n\nlearn\t(this | that) is [called] {object}\nood\tturn it up\n",
                    encoding="utf-8")
    templates = read_paraphrases(good)
    assert {t.words for t in templates if t.intent == "learn"} == {
        ("this", "is", "{object}"), ("that", "is", "{object}"),
        ("this", "is", "called", "{object}"), ("that", "is", "called", "{object}")}
    assert expand_pattern("what's {any}") == [("what", "is", "{any}")]
    for body, message in [("teach\tthis is {object}", "not an intent"),
                          ("learn this is {object}", "intent<TAB>template"),
                          ("learn\tthis is {thing}", "not a slot"),
                          ("learn\tthis is <object>", "have no meaning"),
                          ("learn\t(this | that is {object}", "not closed")]:
        bad = tmp_path / "bad.txt"
        bad.write_text("# first line\n" + body + "\n", encoding="utf-8")
        with pytest.raises(GrammarError, match=message) as caught:
            read_paraphrases(bad)
        assert caught.value.line == 2 and caught.value.path == str(bad)


def test_the_shipped_training_data_covers_every_intent_and_ood():
    templates = grammar_templates(Grammar.load()) + read_paraphrases()
    intents = {t.intent for t in templates}
    from kille_voice.messages import INTENTS

    assert set(INTENTS) - {"choose", "help", "check_relation"} <= intents
    assert "ood" in intents
    texts, labels = training_set(templates, ["book"], ["near"])
    assert len(texts) == len(labels) and not any("{" in t for t in texts)


def test_the_template_fit_finds_slots_and_prefers_names_without_command_words():
    fit = align(["the", "cup", "that", "i", "bought", "is", RELATION_MARK + "near", "the",
                 "book"], ("the", "{target}", "is", "{relation}", "the", "{landmark}"))
    assert fit.spans == {"target": (1, 5), "relation": (6, 7), "landmark": (8, 9)}
    assert fit.cost < 0.1
    words = "would you kindly forget the kettle".split()
    fit = align(words, ("forget", "{object}"), frozenset({"would", "you", "forget"}))
    assert words[slice(*fit.spans["object"])] == ["the", "kettle"]
    assert align(["hello"], ("the", "{relation}")) is None


def test_two_names_side_by_side_need_a_known_one_to_split(parser):
    assert reading(parser.parse("call the boss box", known_objects=["boss"])) == (
        "rename", {"source": "boss", "target": "box"})
    assert parser.parse("call the lamp box") is None


@pytest.mark.parametrize("typed,meant", [
    ("thsi is a bok", "this is a book"), ("waht is this", "what is this"),
    ("forgett the gnome", "forget the gnome"),
    ("the bottel is to the lfet of the book", "the bottle is to the left of the book"),
])
def test_suggest_finds_the_grammar_sentence_behind_typos(parser, typed, meant):
    assert suggest(typed, Grammar.load()) == meant
    assert parser.suggest(typed) == meant


@pytest.mark.parametrize("typed", ["this is a book", "i like pizza", "this is a zorblax",
                                   "", "x" * 5000, "qwrt zxcv plmk jhgf"])
def test_suggest_says_nothing_when_there_is_nothing_to_fix(typed):
    assert suggest(typed, Grammar.load()) is None


def test_word_distance():
    assert word_distance("bok", "book") == 0.5          # a doubled letter typed once
    assert word_distance("thsi", "this") == 1.0         # two letters swapped
    assert word_distance("box", "box") == 0.0


def test_suggest_uses_taught_names(parser):
    assert parser.suggest("thsi is a zorblax", known_objects=["zorblax"]) == "this is a zorblax"


def test_bench_nlu_scores_per_author_with_ood(tmp_path, capsys):
    folder = tmp_path / "heldout"
    folder.mkdir()
    (folder / "ann.tsv").write_text(
        "text\tintent\tslots\n"
        "this is a book\tlearn\tobject=book\n"
        "where is the cup\twhere_is\tobject=cup\n"
        "forget the gnome\tforget\tobject=box\n"          # a wrong expectation: counted wrong
        "the cup is near the box\trelation\ttarget=box;relation=near;landmark=cup\n"
        "switch off the radio\tood\t\n"
        "the cup is behind the box\tood\t\n", encoding="utf-8")
    (folder / "bob.tsv").write_text("what is this\trecognize\t\nturn on the lights\tnone\t-\n",
                                    encoding="utf-8")
    report = run_nlu_bench(folder, nlp="rules")
    ann, bob = report["authors"]["ann"], report["authors"]["bob"]
    assert (ann["in_domain"], ann["out_of_domain"]) == (4, 2)
    assert ann["intent_slot_accuracy"] == pytest.approx(2 / 4, abs=1e-4)
    assert ann["intent_accuracy"] == 1.0
    # grammar sentences, so sure: a relation with its roles swapped, and one said of nothing
    assert ann["relations_unasked"] == {"wrong": 1, "ood": 1}
    # "forget the gnome" is a grammar sentence (acted on at once) and not what ann meant:
    # a change she did not mean, made without asking
    assert ann["wrong_changes_unasked"] == 1
    assert bob["intent_slot_accuracy"] == 1.0 and bob["ood_false_accepts"] == 0
    assert bob["wrong_changes_unasked"] == 0
    assert ann["ood_answers_unasked"] == 0
    assert report["overall"]["sentences"] == 8
    assert report["overall"]["relations_unasked"] == {"wrong": 1, "ood": 1}
    assert report["overall"]["ms_per_sentence"] > 0
    assert report["tuned_on"].endswith("nlu_dev.tsv")
    assert main(["bench", "nlu", "--heldout", str(folder), "--nlp", "rules", "--json"]) == 0
    printed = json.loads(capsys.readouterr().out)
    assert set(printed["authors"]) == {"ann", "bob"}
    with pytest.raises(DataFileError):
        run_nlu_bench(tmp_path / "nowhere")
    (folder / "bad.tsv").write_text("this is a book\tlearn\tobject\n", encoding="utf-8")
    with pytest.raises(DataFileError, match="bad.tsv:1"):
        read_rows(folder / "bad.tsv")


def test_bench_nlu_counts_yes_and_no_read_where_they_were_not_meant(tmp_path):
    # An aside that is a grammar "yes" is read as one at 1.0: acted on without a question
    # wherever a yes reinforces something (dialogue.confirm.ANSWERS).
    folder = tmp_path / "heldout"
    folder.mkdir()
    (folder / "cy.tsv").write_text("text\tintent\tslots\nyes\tood\t\nno\tdeny\t\n",
                                   encoding="utf-8")
    overall = run_nlu_bench(folder, nlp="rules")["overall"]
    assert overall["ood_answers_unasked"] == 1
    assert overall["answers_below_threshold"] == {"count": 0, "right": 0}


def test_bench_nlu_session_knows_the_names_a_tutor_refers_to(tmp_path):
    """--session: a file is one tutor's session; the names its sentences forget, place or
    look for were taught before and are known, the name a lesson teaches is not."""
    folder = tmp_path / "heldout"
    folder.mkdir()
    (folder / "cy.tsv").write_text(
        "text\tintent\tslots\n"
        "this is a thermos\tlearn\tobject=thermos\n"
        "forget the thermos, is not mine is from my roommate\tforget\tobject=thermos\n"
        "forget the quiz, I study tomorrow\tood\t\n", encoding="utf-8")
    rows = read_rows(folder / "cy.tsv")
    assert session_names(rows) == ("thermos",)
    alone = run_nlu_bench(folder, nlp="rules")
    session = run_nlu_bench(folder, nlp="rules", session=True)
    assert alone["session"] is False and session["session"] is True
    # A forget of a name never taught is likelier a remark: refused beside one
    assert alone["authors"]["cy"]["intent_slot_accuracy"] == 0.5
    assert session["authors"]["cy"]["intent_slot_accuracy"] == 1.0
    assert session["overall"]["intent_slot_accuracy"] == 1.0
    # the quiz was never taught, so its forget is still no change made unasked
    assert session["overall"]["ood_harmful_unconfirmed"] == 0


def test_dev_split_is_read_well_and_no_changing_reading_of_ood_is_sure(parser):
    """The split the settings were tuned on: a regression guard, not the reported figure
    (that is the held-out split, see bench nlu)."""
    from kille_voice.bench.nlu import default_dev_file

    rows = read_rows(default_dev_file())
    report = score(parser, rows)
    assert report["intent_slot_accuracy"] >= 0.9
    for row in rows:
        if row.intent is None:
            intent = parser.parse(row.text)
            assert intent is None or intent.name not in CHANGING or intent.confidence < 0.8
