"""The one grammar source: every thesis sentence maps to its intent and slots, it grows,
PocketSphinx loads what it writes, and syntax errors name their file and line."""

from __future__ import annotations

import pytest

from kille_voice.language.grammar import THESIS_RELATIONS, Grammar
from kille_voice.language.names import normalize_words
from kille_voice.errors import GrammarError
from kille_voice.messages import INTENTS

THESIS_OBJECTS = ("apple", "banana", "bear", "book", "bottle", "box", "cap", "car", "cup",
                  "gnome", "paint can", "shoe", "shoebox")

# Issue 3 section 1, the thesis dialogues (Table 1, section 3.3, Appendix A) and what the
# dialogue needs; each with the intent and slots it must give.
SENTENCES = [
    ("what is this", "recognize", {}),
    ("What is this?", "recognize", {}),
    ("Do you know what this is?", "recognize", {}),
    ("this is a book", "learn", {"object": "book"}),
    ("This is an apple.", "learn", {"object": "apple"}),
    ("this is the paint can", "learn", {"object": "paint can"}),
    ("that is a gnome", "learn", {"object": "gnome"}),
    ("it is a shoebox", "learn", {"object": "shoebox"}),
    ("that is correct", "correct", {}),
    ("Correct.", "correct", {}),
    ("yes", "correct", {}),
    ("no", "deny", {}),
    ("That is not what I said.", "wrong", {}),
    ("I said a book.", "relabel", {"object": "book"}),
    ("I meant box", "relabel", {"object": "box"}),
    ("Forget gnome.", "forget", {"object": "gnome"}),
    ("forget about the gnome", "forget", {"object": "gnome"}),
    ("The bottle is to the left of the book.", "relation",
     {"target": "bottle", "relation": "to the left of", "landmark": "book"}),
    ("The box is to the left of the gnome.", "relation",
     {"target": "box", "relation": "to the left of", "landmark": "gnome"}),
    ("the paint can is close to the shoe", "relation",
     {"target": "paint can", "relation": "close to", "landmark": "shoe"}),
    ("the cup is in front of the car", "relation",
     {"target": "cup", "relation": "in front of", "landmark": "car"}),
    ("where are these", "where_these", {}),
    ("where is the book", "where_is", {"object": "book"}),
    ("what do you know", "knowledge", {}),
    ("when I said cap I meant cup", "merge", {"source": "cap", "target": "cup"}),
    ("call the cap a cup", "rename", {"source": "cap", "target": "cup"}),
    ("goodbye", "bye", {}),
    ("What's this?", "recognize", {}),
    ("  THAT'S   correct!! ", "correct", {}),
]


@pytest.fixture(scope="module")
def grammar() -> Grammar:
    return Grammar.load()


@pytest.mark.parametrize("text,intent,slots", SENTENCES)
def test_every_thesis_sentence_gives_its_intent_and_slots(grammar, text, intent, slots):
    result = grammar.match(text)
    assert result is not None, text
    assert (result.name, dict(result.slots)) == (intent, slots)
    assert result.confidence == 1.0


@pytest.mark.parametrize("text", ["", "   ", "blah", "this is a", "this is a spaceship",
                                  "the book is above the cup", "what is this book",
                                  "this is a book please do it", "[unk]", "?!"])
def test_text_outside_the_grammar_is_none(grammar, text):
    assert grammar.match(text) is None


def test_default_vocabulary_is_the_thesis_objects_and_relations(grammar):
    assert grammar.objects == THESIS_OBJECTS
    assert set(grammar.relations) == set(THESIS_RELATIONS)


def test_every_intent_is_reachable_and_every_sentence_matches(grammar):
    sentences = list(grammar.sentences())
    assert len(sentences) == len(set(sentences))
    seen = set()
    for sentence in sentences:
        intent = grammar.match(sentence)
        assert intent is not None, sentence
        seen.add(intent.name)
    assert seen == set(INTENTS)
    assert grammar.phrases() == sentences


def test_slot_names_are_those_the_policy_expects(grammar):
    expected = {"learn": {"object"}, "relabel": {"object"}, "forget": {"object"},
                "where_is": {"object"}, "merge": {"source", "target"},
                "rename": {"source", "target"}, "relation": {"target", "relation", "landmark"},
                "choose": {"which"}, "check_relation": {"target", "relation", "landmark"}}
    for sentence in grammar.sentences():
        intent = grammar.match(sentence)
        slots = set(intent.slots)
        if intent.name == "learn":
            slots.discard("which")            # "the left one is a cup" (issue 12 B)
        assert slots == expected.get(intent.name, set()), sentence


def test_grammar_grows_with_a_new_object_and_relation(grammar):
    assert grammar.match("this is a coffee mug") is None
    assert grammar.match("the book is on top of the box") is None
    grown = grammar.with_vocabulary(objects=["Coffee  Mug", "boss"], relations=["on top of"])
    assert grammar.match("this is a coffee mug") is None          # the old value is unchanged
    assert grown.match("This is a coffee mug.").slots == {"object": "coffee mug"}
    assert grown.match("the coffee mug is on top of the box").slots == {
        "target": "coffee mug", "relation": "on top of", "landmark": "box"}
    assert grown.match("when I said boss I meant box").slots == {"source": "boss",
                                                                 "target": "box"}
    assert "coffee mug" in grown.objects and "on top of" in grown.relations
    assert {"coffee", "mug", "top"} <= grown.vocabulary()
    assert "this is a coffee mug" in grown.phrases()
    assert "<object> = apple" in grown.to_jsgf() and "coffee mug" in grown.to_jsgf()
    assert grown.with_vocabulary(objects=["boss"]) is grown


def test_a_bad_vocabulary_name_is_left_out_or_refused_when_strict(grammar):
    bad_names = ["", "   ", "book; public <x> = y", "<object>", "a|b"]
    assert grammar.unusable_names(bad_names + ["box"]) == bad_names
    grown = grammar.with_vocabulary(objects=bad_names + ["lamp"], relations=["{intent=bye}"])
    assert grown.objects == grammar.objects + ("lamp",)
    assert grown.relations == grammar.relations
    assert "<x>" not in grown.to_jsgf()
    for bad in bad_names:
        with pytest.raises(GrammarError):
            grammar.with_vocabulary(objects=[bad], strict=True)
    with pytest.raises(GrammarError):
        grammar.with_vocabulary(relations=["{intent=bye}"], strict=True)


def test_pocketsphinx_loads_the_generated_jsgf(grammar):
    import pocketsphinx

    decoder = pocketsphinx.Decoder(lm=None, logfn="/dev/null")
    grown = grammar.with_vocabulary(objects=["coffee mug"], relations=["on top of"])
    decoder.add_jsgf_string("kille", grown.to_jsgf())
    decoder.activate_search("kille")
    assert decoder.current_search() == "kille"
    # The words of the grammar are all in PocketSphinx's bundled dictionary.
    missing = [w for w in grown.vocabulary() if decoder.lookup_word(w) is None]
    assert missing == []


def test_pocketsphinx_decodes_a_spoken_grammar_sentence(grammar, tmp_path):
    """Real audio through the real decoder on our grammar gives a sentence we can match."""
    import subprocess
    import wave

    import numpy as np
    import pocketsphinx

    wav = tmp_path / "say.wav"
    subprocess.run(["espeak-ng", "-v", "en-us", "-s", "140", "-w", str(wav),
                    "what do you know"], check=True)
    with wave.open(str(wav)) as w:
        rate, pcm = w.getframerate(), np.frombuffer(w.readframes(w.getnframes()), np.int16)
    pcm16k = np.interp(np.arange(0, len(pcm), rate / 16000), np.arange(len(pcm)),
                       pcm).astype(np.int16)
    decoder = pocketsphinx.Decoder(lm=None, logfn="/dev/null")
    decoder.add_jsgf_string("kille", grammar.to_jsgf())
    decoder.activate_search("kille")
    decoder.start_utt()
    decoder.process_raw(pcm16k.tobytes(), full_utt=True)
    decoder.end_utt()
    assert decoder.hyp() is not None
    intent = grammar.match(decoder.hyp().hypstr)
    assert intent is not None and intent.name == "knowledge"


def test_vocabulary_files_are_read_beside_the_grammar(tmp_path):
    (tmp_path / "g.jsgf").write_text(
        "#JSGF V1.0;\ngrammar g;\npublic <s> = this is a <object> {slot=object} "
        "{intent=learn} | the <object> {slot=target} is <relation> {slot=relation} the "
        "<object> {slot=landmark} {intent=relation};\n")
    (tmp_path / "objects.txt").write_text("# mine\nTeddy Bear\n\nlamp\n")
    (tmp_path / "relations.tsv").write_text("relation\tcounterpart\nabove\tbelow\n")
    g = Grammar.load(tmp_path / "g.jsgf")
    assert g.objects == ("teddy bear", "lamp")
    assert g.relations == ("above", "below")
    assert g.match("the lamp is below the teddy bear").slots == {
        "target": "lamp", "relation": "below", "landmark": "teddy bear"}


def test_a_grammar_may_list_its_own_objects(tmp_path):
    g = Grammar.from_string("grammar g; <object> = ball | red car;\n"
                            "public <s> = kick the <object> {slot=object} {intent=learn};")
    assert g.objects == ("ball", "red car")
    assert g.match("kick the red car").slots == {"object": "red car"}


def test_repeats_and_null_match(tmp_path):
    g = Grammar.from_string("grammar g; public <s> = (please)* what is this <NULL> "
                            "{intent=recognize} | yes+ {intent=correct};")
    assert g.match("please please what is this").name == "recognize"
    assert g.match("yes yes yes").name == "correct"
    assert "what is this" in g.phrases() and "please what is this" in g.phrases()


BROKEN = [
    ("public <s> = this is a <object> {slot=object} {intent=learn}\n", 3, "';'"),
    ("public <s> = (this is a <object> {intent=learn};\n", 3, "not closed"),
    ("public <s> = this is | | that {intent=learn};\n", 3, "expected a word"),
    ("public <s> = this is <thing> {intent=learn};\n", 3, "<thing>"),
    ("public <s> = this is {intent=teach};\n", 3, "no known intent"),
    ("public <s> = this is {color=red} | hi {intent=bye};\n", 3, "not a tag"),
    ("<s> = hello;\n", 3, "no public rule"),
    ("import <other.*>;\npublic <s> = hi {intent=bye};\n", 3, "other.jsgf"),
    ("import other;\npublic <s> = hi {intent=bye};\n", 3, "write an import"),
    ("public <s> = " + " | ".join(f"w{i}" for i in range(1001)) + ";\n", 3, "alternatives"),
    ("public <s> = hi <t> {intent=bye};\n<t> = again <s>;\n", 3, "themselves"),
    ("public <s> = hi {intent=bye};\n<s> = again;\n", 4, "twice"),
    ("public <s> = hello | bye {intent=bye};\n", 3, "no {intent=NAME} tag"),
    ("public <s> = hi {intent=bye};\n/* unclosed\n", 4, "never closed"),
    ("public <s> = hi <bad name> {intent=bye};\n", 3, "valid rule name"),
]


@pytest.mark.parametrize("body,line,words", BROKEN)
def test_a_syntax_error_names_file_and_line(tmp_path, body, line, words):
    path = tmp_path / "broken.jsgf"
    path.write_text("#JSGF V1.0;\ngrammar broken;\n" + body)
    with pytest.raises(GrammarError) as caught:
        Grammar.load(path)
    assert caught.value.path == str(path)
    assert caught.value.line == line
    assert str(caught.value).startswith(f"{path}:{line}: ")
    assert words in str(caught.value)


def test_bad_vocabulary_files_name_file_and_line(tmp_path):
    (tmp_path / "g.jsgf").write_text("grammar g; public <s> = hi <object> [<relation>] "
                                     "{intent=bye};")
    (tmp_path / "objects.txt").write_text("ball\n<evil>\n")
    with pytest.raises(GrammarError) as caught:
        Grammar.load(tmp_path / "g.jsgf")
    assert (caught.value.path, caught.value.line) == (str(tmp_path / "objects.txt"), 2)
    (tmp_path / "objects.txt").write_text("ball\n")
    (tmp_path / "relations.tsv").write_text("relation\tcounterpart\nabove\n")
    with pytest.raises(GrammarError) as caught:
        Grammar.load(tmp_path / "g.jsgf")
    assert (caught.value.path, caught.value.line) == (str(tmp_path / "relations.tsv"), 2)


def test_missing_and_unreadable_files_are_grammar_errors(tmp_path):
    with pytest.raises(GrammarError, match="no such file"):
        Grammar.load(tmp_path / "nope.jsgf")
    (tmp_path / "bin.jsgf").write_bytes(b"\xff\xfe\x00bad")
    with pytest.raises(GrammarError, match="not UTF-8"):
        Grammar.load(tmp_path / "bin.jsgf")
    with pytest.raises(GrammarError, match="directory"):
        Grammar.load(tmp_path)
    with pytest.raises(GrammarError, match="file name"):
        Grammar.load("bad\x00name.jsgf")


def test_normalisation():
    assert normalize_words("What's THIS?!") == ["what", "is", "this"]
    assert normalize_words("that\u2019s  a\tbook.") == ["that", "is", "a", "book"]
    assert normalize_words("") == []


def test_compact_phrases_keep_every_word_pair_and_grow_linearly(grammar):
    def pairs(phrases):
        out = set()
        for phrase in phrases:
            words = ["<s>"] + phrase.split() + ["</s>"]
            out |= set(zip(words, words[1:]))
        return out

    small = grammar.with_vocabulary(objects=[f"thing{i}" for i in range(10)])
    large = grammar.with_vocabulary(objects=[f"thing{i}" for i in range(40)] + ["coffee mug"])
    for g in (small, large):
        full, compact = g.phrases(), g.phrases(compact=True)
        assert set(compact) <= set(full)
        assert pairs(compact) == pairs(full)
        assert all(g.match(p) is not None for p in compact)
    growth_full = len(large.phrases()) / len(small.phrases())
    growth_compact = len(large.phrases(compact=True)) / len(small.phrases(compact=True))
    assert growth_compact < 2.5 < growth_full


def test_grammar_words_are_spelled_as_input_is_normalised():
    g = Grammar.from_string("grammar g; public <s> = What's THIS \U0001f600 {intent=recognize}"
                            " | that's right! {intent=correct};")
    assert list(g.sentences()) == ["what is this", "that is right"]
    assert g.match("what's this").name == "recognize"
    assert g.match("That is right").name == "correct"
    assert "what is this" in g.to_jsgf()


def test_several_public_rules_become_one_search_for_pocketsphinx():
    import pocketsphinx

    g = Grammar.from_string("grammar two; public <a> = hello there {intent=bye};\n"
                            "public <b> = what is (this | that) {intent=recognize};")
    text = g.to_jsgf()
    assert text.count("public ") == 1
    assert sorted(Grammar.from_string(text).sentences()) == sorted(g.sentences())
    decoder = pocketsphinx.Decoder(lm=None, logfn="/dev/null")
    decoder.add_jsgf_string("two", text)
    assert g.match("what is that").name == "recognize" and g.match("hello there").name == "bye"


@pytest.mark.parametrize("text, goes_on", [
    ("what is this", False), ("this is a book", False), ("forget the book", False),
    ("the book is to the left of the cup", False), ("bye", False),
    ("yes", True),                     # "yes it is", "yes that is correct"
    ("this is a", True), ("the book is", True), ("the book", True),
    ("what is the kettle", False),     # no sentence starts so: nothing to wait for
    ("", False),
])
def test_a_sentence_goes_on_only_where_a_longer_sentence_starts_with_it(grammar, text,
                                                                       goes_on):
    assert grammar.continues(text) is goes_on


def test_a_taught_name_that_another_name_starts_with_keeps_the_sentence_open():
    grammar = Grammar.load().with_taught_names(["coffee", "coffee cup"])
    assert grammar.match("this is a coffee") is not None
    assert grammar.continues("this is a coffee")          # ... cup
    assert not grammar.continues("this is a coffee cup")
    alone = Grammar.load().with_taught_names(["coffee"])
    assert alone.match("this is a coffee") is not None and not alone.continues("this is a coffee")
