"""A small grammar must not stall decoding (issue 16.5): identical alternatives are merged
before PocketSphinx sees them, a grammar too large to search in real time is refused with
one sentence naming its file and line, and the largest grammars the loader accepts decode a
1 s recording in less than its duration (real PocketSphinx, the bundled model)."""

from __future__ import annotations

import re
import time
from pathlib import Path

import pytest

from kille_voice.language.grammar import (MAX_ALTERNATIVES, MAX_DECODER_WORDS, MAX_WORD_PAIRS,
                                     Grammar)
from kille_voice.audio.wavio import read_wav
from kille_voice.errors import GrammarError
from kille_voice.cli import main

ONE_SECOND = Path(__file__).resolve().parent.parent / "audio_fixtures" / "human" / "cards" / "001.wav"


def dictionary_words(count: int) -> list[str]:
    """Distinct words PocketSphinx can pronounce (so no guessing of pronunciations)."""
    from kille_voice.language.pronunciation import default_dictionary_path

    words = []
    with open(default_dictionary_path(), encoding="utf-8", errors="replace") as handle:
        for line in handle:
            word = line.split(" ", 1)[0]
            if re.fullmatch(r"[a-z]{3,}", word) and (not words or words[-1] != word):
                words.append(word)
                if len(words) == count:
                    break
    return words


def grammar_file(tmp_path: Path, body: str) -> Path:
    path = tmp_path / "big.jsgf"
    path.write_text(f"#JSGF V1.0;\ngrammar big;\n\npublic <s> = {body};\n", encoding="utf-8")
    return path


def test_identical_alternatives_are_merged_before_the_decoder(tmp_path):
    grammar = Grammar.load(grammar_file(tmp_path, " | ".join(["hello"] * 10_000)))
    assert list(grammar.sentences()) == ["hello"]
    assert grammar.to_jsgf().count("hello") == 1


@pytest.mark.parametrize("body,what", [
    (" | ".join(f"w{i}" for i in range(MAX_ALTERNATIVES + 1)), "alternatives"),
    ("(" + " | ".join(f"a{i}" for i in range(50)) + ") (" +
     " | ".join(f"b{i}" for i in range(50)) + ")", "transitions"),
    (" ".join(f"(w{i} | v{i})" for i in range(MAX_DECODER_WORDS // 2 + 1)), "words"),
])
def test_a_grammar_too_large_to_decode_in_real_time_is_one_sentence_with_file_and_line(
        tmp_path, capsys, body, what):
    path = grammar_file(tmp_path, body)
    with pytest.raises(GrammarError, match=what) as caught:
        Grammar.load(path)
    assert (caught.value.path, caught.value.line) == (str(path), 4)
    assert str(caught.value).count(". ") == 0
    # The command line says the same, exit status 2, no traceback.
    assert main(["transcribe", "--engine", "sphinx", "--grammar", str(path),
                 str(ONE_SECOND)]) == 2
    err = capsys.readouterr().err
    assert f"{path}:4:" in err and "Traceback" not in err


def largest_accepted() -> dict[str, str]:
    """The biggest grammar of each shape the loader takes: one wide group, two groups in a
    row (word pairs at the limit), and kille.jsgf as shipped."""
    wide = dictionary_words(MAX_ALTERNATIVES)
    side = int(MAX_WORD_PAIRS ** 0.5)
    pair_words = dictionary_words(2 * side)
    return {
        "wide": " | ".join(wide),
        "pairs": "(" + " | ".join(pair_words[:side]) + ") (" + " | ".join(pair_words[side:]) + ")",
    }


@pytest.mark.parametrize("shape", ["wide", "pairs", "kille"])
def test_the_largest_accepted_grammars_decode_a_second_of_speech_in_real_time(tmp_path, shape):
    from kille_voice.asr.sphinx_engine import SphinxEngine

    if shape == "kille":
        grammar = Grammar.load()
    else:
        grammar = Grammar.load(grammar_file(tmp_path, largest_accepted()[shape]))
    pcm = read_wav(ONE_SECOND)
    duration = len(pcm) / 16_000
    assert 0.9 < duration < 1.2
    with SphinxEngine(grammar) as engine:
        started = time.perf_counter()
        engine.transcribe(pcm)
        seconds = time.perf_counter() - started
    print(f"{shape}: {seconds:.2f} s to decode {duration:.2f} s")
    assert seconds < duration


def test_rules_that_double_each_other_are_refused_at_once(tmp_path):
    """<r1> = <r0> <r0>; <r2> = <r1> <r1>; ... is 2^40 words: refused by counting, in
    linear time, before anything walks its sentences."""
    rules = "".join(f"<r{k}> = <r{k - 1}> <r{k - 1}>;\n" for k in range(1, 41))
    path = tmp_path / "double.jsgf"
    path.write_text("#JSGF V1.0;\ngrammar d;\npublic <s> = <r40>;\n<r0> = hi | ho;\n" + rules,
                    encoding="utf-8")
    started = time.perf_counter()
    with pytest.raises(GrammarError, match="words"):
        Grammar.load(path)
    assert time.perf_counter() - started < 5
