"""The parser's shortcuts (issue 13.1: < 5 ms a sentence) read every sentence as the long way
does: free readings worked out once per text, comma parts of a sure clause only asked of the
grammar, the whole text not read again beside a clause as sure as any free reading, and
template fits that cannot win left out."""

from __future__ import annotations

import pytest

from kille_voice.bench.nlu import default_dev_file, default_heldout_dir, read_rows
from kille_voice.nlu import align as align_module
from kille_voice.nlu.align import align
from kille_voice.nlu.parse import IntentParser

# Tuned-on rows only (the dev split and writers E, G, H, whose texts have many clauses and
# comma parts); writers I and J are the blind check and stay out of tests.
WRITERS = ("author_e.tsv", "author_g.tsv", "author_h.tsv")


def _texts() -> list[str]:
    rows = read_rows(default_dev_file())
    for name in WRITERS:
        rows += read_rows(default_heldout_dir() / name)
    return [row.text for row in rows]


def _summary(reading) -> tuple:
    intent = reading.intent
    return (None if intent is None else (intent.name, dict(intent.slots), intent.confidence,
                                         intent.text),
            reading.how, reading.refused, reading.template, reading.looseness,
            dict(reading.probabilities))


class LongWayParser(IntentParser):
    """The parser with its shortcuts turned off: every piece read in full, every time."""

    def __init__(self, *args, **kwargs):
        super().__init__(*args, **kwargs)
        self.shortcuts_skipped = 0

    def _free_could_beat(self, words, confidence):
        if not super()._free_could_beat(words, confidence):
            self.shortcuts_skipped += 1
        return True

    def _grammar_part(self, part, grammar):
        self.shortcuts_skipped += 1
        return self._read_part(part, grammar)

    def _free_text_once(self, words, grammar):
        return self._free_text(words, grammar.objects, grammar.relations)

    def _could_read_as(self, part, intents, grammar):
        if not super()._could_read_as(part, intents, grammar):
            self.shortcuts_skipped += 1
        return True

    def _doc(self, text):
        # The whole pipeline, lemmatizer included, for every parse (no partial pipelines).
        return self._nlp(text)

    def _tagged_doc(self, text):
        return self._doc(text)


@pytest.fixture(scope="module")
def texts() -> list[str]:
    return _texts()


@pytest.mark.parametrize("nlp", ["rules", "auto"])
def test_shortcuts_read_as_the_long_way(texts, nlp):
    quick, long_way = IntentParser(nlp=nlp), LongWayParser(nlp=nlp)
    known = ("paint can", "shoebox")
    for text in texts:
        assert _summary(quick.explain(text)) == _summary(long_way.explain(text)), text
        assert _summary(quick.explain(text, known)) == _summary(
            long_way.explain(text, known)), text
    # The comparison means something only where a shortcut was taken.
    assert long_way.shortcuts_skipped > 0


def test_a_shared_slot_cache_changes_no_fit():
    sentences = [s.split() for s in (
        "would you kindly forget the kettle", "call the big red box a crate please",
        "the cup that i bought is near the \x00near lamp", "this is a a a a spanner")]
    templates = [tuple(t.split()) for t in (
        "forget {object}", "call {source} a {target}", "{object} is {relation} {object}",
        "this is a {object}", "i said {object}")]
    command_words = frozenset({"forget", "call", "is", "you"})
    for words in sentences:
        shared: dict = {}
        for template in templates:
            alone = align(words, template, command_words)
            assert align(words, template, command_words, shared) == alone


def test_template_shape_is_worked_out_from_the_template():
    is_slot, fixed = align_module._template_shape(("call", "{source}", "a", "{target}"))
    assert is_slot == (False, True, False, True)
    assert fixed == 2
