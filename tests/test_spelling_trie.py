"""The letter trie of asr.spelling (issue 12 A): a grammar that can only spell words of the
LM's vocabulary, with the free letter loop kept for names the vocabulary lacks."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from kille_voice.asr.spelling import SpellingDecoder, letter_trie_fsg
from kille_voice.audio.wavio import read_wav
from kille_voice.language.spelled_names import spelling_vocabulary

LAMP = (Path(__file__).resolve().parent.parent / "audio_fixtures" / "voices" / "spelled"
        / "006-flite-rms-none-lamp.wav")


def transitions(fsg, tmp_path) -> list[tuple[int, int, float, str]]:
    """(from, to, probability, word) of each arc of ``fsg`` as PocketSphinx writes it."""
    path = tmp_path / "trie.fsg"
    fsg.writefile(str(path))
    out = []
    for line in path.read_text().splitlines():
        parts = line.split()
        if parts and parts[0] == "TRANSITION":
            out.append((int(parts[1]), int(parts[2]), float(parts[3]),
                        parts[4] if len(parts) > 4 else ""))
    return out


def test_the_vocabulary_is_the_likeliest_plain_words_of_3_to_12_letters():
    words = spelling_vocabulary(500)
    assert len(words) == 500
    probs = [p for _, p in words]
    assert probs == sorted(probs, reverse=True)
    assert all(w.isalpha() and w.islower() and 3 <= len(w) <= 12 for w, _ in words)
    assert spelling_vocabulary(100) == words[:100]
    for bad in (0, -5, True, "20k", 2.5):
        with pytest.raises(ValueError):
            spelling_vocabulary(bad)


def test_the_trie_spells_only_its_words_with_double_and_the_carrier(tmp_path):
    import pocketsphinx

    vocabulary = [("kettle", math.log(0.5)), ("kettles", math.log(0.1)),
                  ("key", math.log(0.4))]
    arcs = transitions(letter_trie_fsg(pocketsphinx.LogMath(), 5.0, vocabulary, 0.5),
                       tmp_path)
    words = {w for *_, w in arcs}
    assert words >= {"k.", "e.", "t.", "l.", "s.", "y.", "double", "spelled", "it", "is"}
    assert not words & {"a.", "b.", "z."}            # no letter the words do not have
    # Shared prefixes share states: one "k." arc from the root, t or y (or "double t") after "ke".
    assert sum(w == "k." for *_, w in arcs) == 1
    after_ke = {w for s, _, _, w in arcs if s == next(
        t for s0, t, _, w0 in arcs if w0 == "e." and s0 == next(
            t1 for _, t1, _, w1 in arcs if w1 == "k."))}
    assert after_ke == {"t.", "y.", "double"}      # "double t." for kettle's tt
    # Walking each word's letters reaches a state with an empty arc to the final state.
    def walk(letters: str) -> int:
        state = 0
        for c in letters:
            state = next(t for s, t, _, w in arcs if s == state and w == f"{c}.")
        return state
    ends = {s for s, _, _, w in arcs if w == ""}
    assert {walk("kettle"), walk("kettles"), walk("key")} <= ends
    assert walk("kett") not in ends


def test_weighted_arcs_prefer_the_likelier_word(tmp_path):
    import pocketsphinx

    vocabulary = [("key", math.log(0.9)), ("kettle", math.log(0.1))]
    arcs = transitions(letter_trie_fsg(pocketsphinx.LogMath(), 1.0, vocabulary, 1.0),
                       tmp_path)
    ke = [t for s, t, _, w in arcs if w == "e."][0]
    towards = {w: p for s, _, p, w in arcs if s == ke}
    assert towards["y."] > towards["t."]
    flat = transitions(letter_trie_fsg(pocketsphinx.LogMath(), 1.0, vocabulary, 0.0),
                       tmp_path)
    assert {p for *_, p, w in flat if w} == {1.0}


def test_bad_vocabulary_sizes_are_refused():
    for bad in (-1, 1.5, "big", 10**7):
        with pytest.raises(ValueError):
            SpellingDecoder(vocabulary_size=bad)


def test_a_name_outside_the_vocabulary_is_still_heard_by_the_free_loop():
    speller = SpellingDecoder(vocabulary_size=300)       # "lamp" is not among them
    vocabulary = {w for w, _ in speller.vocabulary()}
    assert "lamp" not in vocabulary
    assert speller.trie_build_seconds is None            # nothing built before a decode
    heard = speller.decode(read_wav(LAMP))
    assert speller.trie_build_seconds is not None
    assert heard.lexicon_word == "" or heard.lexicon_word in vocabulary
    assert "lamp" in heard.alternatives
    assert np.isfinite(heard.normalised)


def test_a_clean_spelled_clip_decodes_to_its_word_through_the_trie():
    speller = SpellingDecoder()
    heard = speller.decode(read_wav(LAMP))
    assert heard.lexicon_word == "lamp" and heard.letters == "lamp"
    # The trie's path has its own normalised score, the one the choice weighs; the free
    # loop's stays in ``normalised``.
    assert np.isfinite(heard.lexicon_normalised) and np.isfinite(heard.normalised)
    assert heard.lexicon_normalised != heard.normalised
    assert heard.choice_normalised == heard.lexicon_normalised


def test_without_the_trie_the_choice_weighs_the_loops_score():
    heard = SpellingDecoder(vocabulary_size=0).decode(read_wav(LAMP))
    assert heard.lexicon_word == "" and heard.lexicon_normalised == -math.inf
    assert heard.letters == "lamp"
    assert np.isfinite(heard.normalised) and heard.choice_normalised == heard.normalised


# --- the words of things (WordNet's lexicographer files) ----------------------------------

WORDNET_LINES = """\
  1 This software and database is being provided to you, the LICENSEE, by Princeton
  2 University under the following license.
03623556 06 n 02 kettle 0 boiler 0 001 @ 03241335 n 0000 | a metal pot for stewing
15237044 28 n 01 summer 0 000 | the warmest season of the year
07739125 13 n 01 apple 0 000 | fruit with red or yellow or green skin
10001217 18 n 01 tutor 0 000 | a person who gives private instruction
04043411 06 n 01 radio_receiver 0 000 | an electronic receiver
"""


def test_thing_nouns_are_the_one_word_nouns_of_the_files_of_things(tmp_path):
    from kille_voice.language.spelled_names import is_thing_word, thing_nouns

    (tmp_path / "data.noun").write_text(WORDNET_LINES, encoding="latin-1")
    nouns = thing_nouns(tmp_path)
    # artifacts and food, not times or people; a collocation is no word to spell
    assert nouns == frozenset({"kettle", "boiler", "apple"})
    assert is_thing_word("kettles", nouns) and is_thing_word("apples", nouns)
    assert not is_thing_word("summers", nouns)
    assert thing_nouns(tmp_path / "missing") == frozenset()


def test_the_things_vocabulary_keeps_names_of_things_and_drops_other_words():
    from kille_voice.language.spelled_names import thing_nouns

    if not thing_nouns():
        pytest.fail("WordNet's data.noun is missing: apt-get install wordnet-base "
                    "(the README's set-up command installs it)")
    things = spelling_vocabulary(20_000, "things")
    words = {w for w, _ in things}
    # the misses bench spelling read: words heard instead of the names, none a thing
    assert not words & {"summer", "insomnia", "eviction", "bother", "lived"}
    assert {"kettle", "stapler", "lamp", "headphones"} <= words
    frequent = [w for w, _ in spelling_vocabulary(200_000)]
    order = [w for w in frequent if w in words]
    assert [w for w, _ in things] == order[:len(things)]      # the LM's order kept
    with pytest.raises(ValueError):
        spelling_vocabulary(100, "nouns")


def test_the_speller_falls_back_to_the_frequent_words_without_wordnet(monkeypatch):
    import kille_voice.asr.spelling as spelling

    monkeypatch.setattr(spelling, "thing_nouns", lambda: frozenset())
    speller = SpellingDecoder(vocabulary_size=300)
    assert speller.vocabulary_kind == "frequent"
    assert speller.vocabulary() == spelling_vocabulary(300)
    with pytest.raises(ValueError, match="vocabulary_kind"):
        SpellingDecoder(vocabulary_kind="nouns")
