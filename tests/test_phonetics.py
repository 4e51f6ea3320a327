"""Pronunciations from the real PocketSphinx dictionary and real espeak-ng, and the
sound-alike check the dialogue uses to catch misheard names."""

from __future__ import annotations

import shutil

import pytest

from kille_voice.language.phonetics import phonetic_distance, sounds_like
from kille_voice.language.pronunciation import (ARPABET, Pronouncer, default_dictionary_path,
                                                espeak_phones, ipa_to_arpabet, letter_to_sound,
                                                pronunciation, read_dictionary)


def test_dictionary_words_come_from_pocketsphinx_dictionary():
    assert default_dictionary_path() is not None
    assert pronunciation("box") == ("B", "AA", "K", "S")
    assert pronunciation("boss") == ("B", "AA", "S")
    assert pronunciation("Gnome") == ("N", "OW", "M")
    assert pronunciation("paint can") == ("P", "EY", "N", "T", "K", "AE", "N")
    assert Pronouncer().lookup("box")[1] == "dictionary"


def test_unknown_words_are_generated_by_espeak_ng():
    assert shutil.which("espeak-ng")
    phones, source = Pronouncer().lookup("zorblax")
    assert source == "espeak-ng"
    assert phones == ("Z", "AO", "R", "B", "L", "AE", "K", "S")
    # An option-like word is read as text on stdin, not as a flag (help text is long).
    assert 0 < len(espeak_phones("--help")) < 12


def test_without_dictionary_or_espeak_letter_rules_still_answer(tmp_path):
    bare = Pronouncer(dictionary_path=tmp_path / "none.dict", use_espeak=False)
    phones, source = bare.lookup("box")
    assert source == "rules" and phones == ("B", "AA", "K", "S")
    assert letter_to_sound("chip") == ("CH", "IH", "P")
    assert letter_to_sound("ball") == ("B", "AE", "L")


def test_every_phone_is_plain_arpabet_without_stress():
    for word in ["box", "zorblax", "café", "r2d2", "tupperware", "Ångström", "naïve"]:
        phones = pronunciation(word)
        assert phones, word
        assert set(phones) <= ARPABET, (word, phones)
    for word in ["", "!!!", "   "]:
        assert pronunciation(word) == ()


def test_a_custom_dictionary_file_is_read(tmp_path):
    path = tmp_path / "my.dict"
    path.write_text("kille K IH1 L EH0\nkille(2) K IH L\n;;; comment\nbad\n")
    assert read_dictionary(path) == {"kille": ("K", "IH", "L", "EH")}
    assert Pronouncer(path, use_espeak=False).lookup("Kille") == (("K", "IH", "L", "EH"),
                                                                   "dictionary")


def test_ipa_mapping():
    assert ipa_to_arpabet("bˈɑːks") == ("B", "AA", "K", "S")
    assert ipa_to_arpabet("ʃˈuːbɑːks") == ("SH", "UW", "B", "AA", "K", "S")
    assert ipa_to_arpabet("") == ()


def test_distance_is_small_for_sound_alikes_and_large_otherwise():
    assert phonetic_distance("boss", "box") == pytest.approx(0.25)
    assert phonetic_distance("box", "box") == 0.0
    assert phonetic_distance("cap", "cat") < phonetic_distance("cap", "car")
    assert phonetic_distance("banana", "shoebox") > 0.6
    assert phonetic_distance(("B", "AA"), ("B", "AA")) == 0.0
    assert phonetic_distance("", "box") == 1.0
    assert phonetic_distance("boss", "box") == phonetic_distance("box", "boss")


def test_sounds_like_finds_box_for_boss():
    known = ["apple", "book", "box", "bottle", "gnome"]
    assert sounds_like("boss", known) == "box"
    assert sounds_like("cap", ["cat", "banana"]) == "cat"
    assert sounds_like("banana", known) is None
    assert sounds_like("box", known) is None       # the same name is not a sound-alike
    assert sounds_like("boss", []) is None
    assert sounds_like("boss", known, threshold=0.1) is None
