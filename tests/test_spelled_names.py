"""Issue 12 A: a new name taught by spelling it, never stored without the tutor's yes.

Real PocketSphinx (the engine's grammar decode and the spelling decoder) on real clips of
audio_fixtures/voices/spelled/ (make_spelled.py), the agent's parser, dialogue, rendered
scenes and SQLite store; every lesson is checked on the store afterwards.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from kille_voice.agent import Agent
from kille_voice.asr.spelling import SpellingDecoder, letters_of, spelling_jsgf
from kille_voice.audio.wavio import read_wav
from kille_voice.dialogue.confirm import SPELLED, spelled_utterance
from kille_voice.errors import AudioError
from kille_voice.language.spelled_names import LetterCosts, name_for, nearest_words
from kille_voice.messages import DialogueAct as Act, Utterance, Word
from test_dialogue_scenes import scene_frame

VOICES = Path(__file__).resolve().parent.parent / "audio_fixtures" / "voices"
FIXTURES = VOICES.parent
LAMP = "spelled/006-flite-rms-none-lamp.wav"            # decodes as l a m p
KETTLE = "spelled/000-flite-kal16-none-kettle.wav"      # the loop hears k d t l a, the trie kettle


def manifest() -> dict[str, dict]:
    return {r["file"]: r for r in json.loads((VOICES / "spelled" / "manifest.json").read_text())}


def spoken(text: str, new_names=None) -> Utterance:
    """A naming sentence as the engine returns one whose name the grammar lacks."""
    return Utterance(text=text, words=tuple(Word(w, 0.9) for w in text.split()),
                     confidence=0.9, engine="sphinx", in_grammar=True,
                     new_names=new_names or {})


def names(agent) -> list[tuple[str, int]]:
    return [(o.name, o.samples) for o in agent.store.objects()]


def reply(agent, turn) -> tuple[Act, str]:
    if isinstance(turn, Path):
        (out,) = agent.handle_wav(turn)
    elif isinstance(turn, str):
        (out,) = agent.handle_text(turn)
    else:
        (out,) = agent.handle_utterance(turn)
    return out.act, out.text


@pytest.fixture(scope="module")
def speller():
    return SpellingDecoder()


@pytest.fixture
def agent(tmp_path, speller):
    with Agent.open(tmp_path / "k.sqlite3", engine_kind="sphinx", speller=speller) as a:
        yield a


def asked_for_a_name(agent, scene: str) -> None:
    """A new name the engine could not guess: the agent asks for it."""
    agent.show(scene_frame(scene))
    assert reply(agent, spoken("this is a cap", {"object": ""})) == \
        (Act.ASK_NAME, "Please type the name, or spell it.")
    assert agent.policy.awaits_name()


# ------------------------------------------------------------------ the parts

def test_the_manifest_covers_16_names_in_three_families_clean_and_noisy():
    rows = list(manifest().values())
    assert len({r["name"] for r in rows}) >= 16
    for family in ("flite", "festival", "espeak"):
        ours = [r for r in rows if r["family"] == family]
        assert {r["noise"] for r in ours} >= {"none", "white", "babble"}
        assert all((VOICES / r["file"]).is_file() and (VOICES / r["learn_clip"]).is_file()
                   for r in ours)
        assert all(read_wav(VOICES / r["file"]).dtype == np.int16 for r in ours[:2])


def test_decoded_paths_read_as_letters_with_double_and_the_carrier():
    assert letters_of("spelled k. e. double t. l. e.") == "kettle"
    assert letters_of("it's spelled l.(2) a. m. p.") == "lamp"
    assert letters_of("") == ""
    assert "double <letter>" in spelling_jsgf()


def test_a_clean_spelled_clip_decodes_to_its_letters(speller):
    heard = speller.decode(read_wav(VOICES / LAMP))
    assert heard.letters == "lamp"
    assert np.isfinite(heard.normalised)


def test_silence_spells_nothing(speller):
    heard = speller.decode(np.zeros(16000, dtype=np.int16))
    assert heard.letters == "" and name_for(heard.alternatives) is None


def test_confusable_letters_find_the_dictionary_word():
    # The decoder's letters of voices/spelled/004 (festival ked): d for t, j for a.
    assert name_for(["sdjplar"]).name == "stapler"
    assert nearest_words("lamp", limit=1)[0][1] == "lamp"
    guess = name_for(["zzqxjzqx"])
    assert guess.name and guess.cost >= 0


def test_bad_settings_are_refused():
    with pytest.raises(ValueError):
        LetterCosts(substitute=-1.0)
    with pytest.raises(ValueError):
        LetterCosts(prior=float("nan"))
    with pytest.raises(ValueError):
        SpellingDecoder(nbest=0)


# ------------------------------------------------------------------ lessons

def test_a_spelled_name_is_confirmed_then_stored_and_heard(agent):
    asked_for_a_name(agent, "kettle")
    assert reply(agent, VOICES / LAMP) == (Act.CLARIFY, "Is it called a lamp?")
    assert agent.history[-2].utterance.engine == SPELLED
    assert names(agent) == []                                # nothing before the yes
    assert reply(agent, "yes") == (Act.LEARNED, "Ok, I learned lamp.")
    assert names(agent) == [("lamp", 1)]
    assert "lamp" in agent.grammar().objects                 # heard from now on


def test_the_whole_lesson_by_voice_from_the_learn_clip(agent):
    """As bench spelling plays it: "this is called a lamp" (misheard), no, the spelling."""
    row = manifest()[LAMP]
    agent.show(scene_frame("kettle"))
    act, text = reply(agent, VOICES / row["learn_clip"])
    assert names(agent) == [] and act is Act.CLARIFY, text  # "Did you say '... cup'?"
    assert reply(agent, "no") == \
        (Act.ASK_NAME, "Sorry. What is it called? You can also type or spell it.")
    assert reply(agent, VOICES / LAMP) == (Act.CLARIFY, "Is it called a lamp?")
    assert reply(agent, "yes") == (Act.LEARNED, "Ok, I learned lamp.")
    assert names(agent) == [("lamp", 1)]


def test_no_asks_to_spell_once_more_then_only_for_typing_and_stores_nothing(agent):
    # The tutor meant another name than the one heard: no to each proposal.
    asked_for_a_name(agent, "kettle")
    act, first = reply(agent, VOICES / KETTLE)
    assert act is Act.CLARIFY and first.startswith("Is it called")
    assert reply(agent, "no") == (Act.ASK_NAME, "Sorry. Could you spell it again, or type it?")
    assert names(agent) == []
    act, second = reply(agent, VOICES / KETTLE)
    assert act is Act.CLARIFY and second != first           # a denied name is not proposed
    assert reply(agent, "no") == (Act.ASK_NAME, "Sorry. Please type the name.")
    assert names(agent) == [] and not agent.policy.awaits_name()
    # Spelled again after that: not read as letters, nothing stored.
    agent.handle_wav(VOICES / KETTLE)
    assert agent.history[-2].utterance.engine != SPELLED
    assert names(agent) == []
    assert "kettle" not in agent.grammar().objects


def test_a_typed_name_still_answers_and_a_spoken_sentence_is_no_spelling(agent):
    asked_for_a_name(agent, "kettle")
    # A sentence of the grammar while a name is asked for stays that sentence.
    agent.handle_wav(FIXTURES / "in-36a-yes.wav")
    assert agent.history[-2].utterance.engine == "sphinx"
    assert agent.history[-2].utterance.text == "yes"
    assert names(agent) == []
    asked_for_a_name(agent, "kettle")
    act, text = reply(agent, "kettle")
    assert act is Act.LEARNED and text.startswith("Ok, I learned kettle."), text
    assert names(agent) == [("kettle", 1)]


def test_bad_audio_while_a_name_is_asked_for_changes_nothing(agent, tmp_path):
    asked_for_a_name(agent, "kettle")
    broken = tmp_path / "broken.wav"
    broken.write_bytes(b"RIFF\x00\x00\x00\x00WAVEjunk")
    with pytest.raises(AudioError):
        agent.handle_wav(broken)
    with pytest.raises(AudioError):
        agent.handle_wav(tmp_path / "missing.wav")
    assert names(agent) == [] and agent.policy.awaits_name()
    # A spelling that reads as no name at all asks again and stores nothing.
    assert reply(agent, spelled_utterance("", "")) == \
        (Act.ASK_NAME, "Please type the name, or spell it.")
    assert names(agent) == [] and agent.policy.awaits_name()
    assert reply(agent, VOICES / LAMP) == (Act.CLARIFY, "Is it called a lamp?")
    assert reply(agent, "yes")[0] is Act.LEARNED
    assert names(agent) == [("lamp", 1)]


def test_the_live_path_decodes_a_spelling_through_the_same_function(agent):
    """LiveSession.handle hands its decode to Agent.handle_heard, as handle_audio does."""
    from kille_voice.live.prehear import Prehearing

    asked_for_a_name(agent, "kettle")
    pcm = read_wav(VOICES / LAMP)
    with Prehearing(agent.open_engine, lambda event: None) as prehearing:
        utterance, rejection = prehearing.hear(pcm)      # as LiveSession.handle decodes
    (turn,) = agent.handle_heard(pcm, utterance, rejection)
    assert (turn.act, turn.text) == (Act.CLARIFY, "Is it called a lamp?")
    assert names(agent) == []
    assert reply(agent, "yes") == (Act.LEARNED, "Ok, I learned lamp.")
    assert names(agent) == [("lamp", 1)]


def test_the_bench_fits_the_margin_between_answers_and_spellings():
    from kille_voice.bench.spelling import fit_margin

    def row(text, grammar, spelled):
        return {"text": text, "grammar_normalised": grammar, "spelled_normalised": spelled}

    spelled = [row("", None, -20.0), row("this is a cup", -10.0, -7.0),
               row("yes", -6.0, -1.0), row("no", -5.0, -7.0)]
    answers = [row("yes", -4.0, -5.0), row("this is a box", -8.0, -12.0),
               row("", None, -3.0)]          # refused by the grammar: no sentence to keep
    # The worst accepted answer is at -1, the nearest spelling above it at +3.
    assert fit_margin(spelled, answers) == pytest.approx(1.0)


def test_the_choice_weighs_the_tries_score_when_it_found_a_word():
    from types import SimpleNamespace

    from kille_voice.asr.spelling import SpelledLetters, spelling_wins

    said = SimpleNamespace(text="yes")
    grammar = {"normalised": -10.0}
    # The trie's word scores 4 above the grammar sentence, the loop's letters 4 below.
    word = SpelledLetters(("kettle", "kettde"), -14.0, "k. e. t. t. l. e.", "kettle", -6.0)
    assert word.choice_normalised == -6.0
    assert spelling_wins(said, grammar, word, margin=0.0)
    assert not spelling_wins(said, grammar, word, margin=5.0)
    # No trie word: the loop's score is weighed, whatever the trie's field holds.
    letters = SpelledLetters(("kettde",), -14.0, "k. e. t. d. e.", "", -6.0)
    assert letters.choice_normalised == -14.0
    assert not spelling_wins(said, grammar, letters, margin=0.0)
    assert spelling_wins(said, grammar, letters, margin=-5.0)
    # Too few letters stay no spelling, even with the trie's word.
    short = SpelledLetters(("ye",), 0.0, "y. e.", "ye", 0.0)
    assert not spelling_wins(said, grammar, short, margin=-100.0)
    assert spelling_wins(SimpleNamespace(text=""), {}, word)      # no sentence to keep


def test_the_bench_names_why_a_lesson_missed():
    from types import SimpleNamespace

    from kille_voice.asr.spelling import SpelledLetters
    from kille_voice.bench.spelling import MISS_CAUSES, _miss

    vocabulary = frozenset({"kettle", "apple", "lamp"})
    said = SimpleNamespace(text="it is the gnome")

    def row(name, spelled):
        return {"name": name, "spelled": spelled, "utterance": said,
                "scores": {"normalised": -10.0}}

    heard = SpelledLetters(("kettle", "kdtla"), -14.0, "", "kettle", -6.0)
    other = SpelledLetters(("apple", "auqqle"), -14.0, "", "apple", -6.0)
    loop_only = SpelledLetters(("amlu",), -14.0, "", "", -np.inf)
    missed = {"outcome": "not_stored"}
    # First cause that holds, in MISS_CAUSES' order.
    assert _miss(row("stapler", heard), missed, 0.0, vocabulary)["miss"] == "outside_vocabulary"
    assert _miss(row("lamp", loop_only), missed, 0.0, vocabulary)["miss"] == "trie_no_word"
    assert _miss(row("kettle", other), missed, 0.0, vocabulary)["miss"] == "trie_other_word"
    # The trie heard the name; a margin above its lead over the sentence (4) keeps the
    # sentence: the choice lost it. Under the margin it was taken: it went wrong later.
    assert _miss(row("kettle", heard), missed, 5.0, vocabulary) == {
        "trie_word": "kettle", "taken_as_spelled": False, "miss": "choice"}
    assert _miss(row("kettle", heard), missed, 0.0, vocabulary)["miss"] == "later"
    right = _miss(row("kettle", heard), {"outcome": "right"}, 0.0, vocabulary)
    assert "miss" not in right and right["taken_as_spelled"]
    assert set(MISS_CAUSES) == {"outside_vocabulary", "trie_no_word", "trie_other_word",
                                "choice", "later"}


def test_a_bench_lesson_counts_the_proposals_of_its_spellings(agent):
    """A whole bench lesson through the agent: the flite kettle ("this is a kettle", then
    its spelling read as kettle by the trie) is right after one "Is it called ...?"; the
    store afterwards holds kettle once."""
    from kille_voice.bench.spelling import run_lesson
    from kille_voice.language.grammar import Grammar

    row = manifest()[KETTLE]
    lesson = run_lesson(agent, "kettle", VOICES / row["learn_clip"], VOICES / KETTLE,
                        Grammar.load())
    assert lesson["outcome"] == "right" and lesson["stored"] == [("kettle", 1)]
    assert lesson["confirmations"] == 1 and lesson["spelled_turns"] == 1
    assert names(agent) == [("kettle", 1)]


# ------------------------------------------------------------------ refused twice: spell it

# Its learn clip, "this is called a lamp" (festival ked, white noise), is no grammar sentence.
LAMP_FESTIVAL = "spelled/007-festival-cmu_us_slt_arctic_hts-white-lamp.wav"
REFUSED = "Sorry, I didn't catch that. Could you say it again?"
OFFER = "Sorry, I didn't catch that. If it is a new name, you can type it or spell it."


def refused() -> Utterance:
    """A spoken turn the engine gave no text for (why: the turn's rejection)."""
    return Utterance(text="", words=(), confidence=0.0, engine="sphinx")


def reply_refused(agent, rejection: str) -> tuple[Act, str]:
    (out,) = agent.handle_utterance(refused(), rejection=rejection)
    return out.act, out.text


def test_a_learn_clip_refused_twice_offers_spelling_and_the_spelling_is_stored(agent):
    """Bench spelling's lessons that never reached a spelling: "this is called a lamp"
    (festival, noisy) is no grammar sentence, said twice; the offer, then the spelling
    (flite's: festival's own loses to a grammar sentence under the shipped margin)."""
    row = manifest()[LAMP_FESTIVAL]
    agent.show(scene_frame("kettle"))
    assert reply(agent, VOICES / row["learn_clip"]) == (Act.NOT_UNDERSTOOD, REFUSED)
    assert agent.history[-2].utterance.text == ""           # refused: not in the grammar
    assert not agent.policy.awaits_name()
    assert reply(agent, VOICES / row["learn_clip"]) == (Act.ASK_NAME, OFFER)
    assert agent.policy.awaits_name() and names(agent) == []
    assert reply(agent, VOICES / LAMP) == (Act.CLARIFY, "Is it called a lamp?")
    assert agent.history[-2].utterance.engine == SPELLED
    assert names(agent) == []                                # nothing before the yes
    assert reply(agent, "yes") == (Act.LEARNED, "Ok, I learned lamp.")
    assert names(agent) == [("lamp", 1)]
    assert "lamp" in agent.grammar().objects


def test_the_offer_is_said_once_and_a_no_stores_nothing(agent):
    agent.show(scene_frame("kettle"))
    assert reply_refused(agent, "not_in_grammar") == (Act.NOT_UNDERSTOOD, REFUSED)
    assert reply_refused(agent, "low_confidence") == (Act.ASK_NAME, OFFER)
    # Refused a third time: the name is asked for (typing or spelling), not offered again.
    act, text = reply_refused(agent, "not_in_grammar")
    assert (act, text) != (Act.ASK_NAME, OFFER) and act is Act.ASK_NAME
    assert agent.policy.awaits_name()
    assert reply(agent, VOICES / LAMP) == (Act.CLARIFY, "Is it called a lamp?")
    assert reply(agent, "no") == (Act.ASK_NAME, "Sorry. Could you spell it again, or type it?")
    assert names(agent) == []
    assert reply(agent, "a kettle")[0] is Act.LEARNED       # typed: stored as typed
    assert names(agent) == [("kettle", 1)]


def test_after_the_offer_ordinary_sentences_stay_sentences_and_store_nothing(agent):
    agent.show(scene_frame("kettle"))
    reply_refused(agent, "not_in_grammar")
    assert reply_refused(agent, "not_in_grammar") == (Act.ASK_NAME, OFFER)
    agent.handle_wav(FIXTURES / "in-36a-yes.wav")
    assert agent.history[-2].utterance.engine == "sphinx"
    assert agent.history[-2].utterance.text == "yes"
    assert names(agent) == []
    reply_refused(agent, "not_in_grammar")
    assert reply_refused(agent, "not_in_grammar") == (Act.ASK_NAME, OFFER)
    act, _ = reply(agent, FIXTURES / "in-00a-what_is_this.wav")
    assert agent.history[-2].utterance.engine == "sphinx"
    assert agent.history[-2].utterance.text == "what is this"
    assert act is Act.UNKNOWN and names(agent) == []        # answered, nothing stored


@pytest.mark.parametrize("rejection", ["silence", "no_speech"])
def test_silence_and_noise_are_no_refused_speech(agent, rejection):
    agent.show(scene_frame("kettle"))
    for _ in range(3):
        act, text = reply_refused(agent, rejection)
        assert act is Act.NOT_UNDERSTOOD and text != OFFER
    assert not agent.policy.awaits_name()
    # Nor do they join two refusals into a row.
    reply_refused(agent, "not_in_grammar")
    reply_refused(agent, rejection)
    assert reply_refused(agent, "not_in_grammar") == (Act.NOT_UNDERSTOOD, REFUSED)
    assert names(agent) == []


def test_nothing_in_view_is_no_name_to_offer(agent):
    reply_refused(agent, "low_confidence")
    assert reply_refused(agent, "nothing") == (Act.NOT_UNDERSTOOD, REFUSED)
    assert not agent.policy.awaits_name()



# ------------------------------------------------------------------ asked again: spell it

def test_no_to_what_it_is_thought_to_be_asks_for_the_name_spelled_too(agent):
    agent.show(scene_frame("kettle"))
    assert reply(agent, "this is a mug")[0] is Act.LEARNED
    act, text = reply(agent, "what is this")       # (and perhaps "Could you show me more")
    assert text.startswith("The object is thought to be a mug."), text
    assert reply(agent, "no") == \
        (Act.ASK_NAME, "Sorry. What is it then? You can also type or spell it.")
    assert agent.policy.awaits_name()
    assert reply(agent, VOICES / LAMP) == (Act.CLARIFY, "Is it called a lamp?")
    assert names(agent) == [("mug", 1)]                      # nothing before the yes
    assert reply(agent, "yes") == (Act.LEARNED, "Ok, I learned lamp.")
    assert sorted(names(agent)) == [("lamp", 1), ("mug", 1)]


def test_no_to_did_you_mean_asks_for_the_name_spelled_too(agent):
    agent.show(scene_frame("kettle"))
    assert reply(agent, "this is a box")[0] is Act.LEARNED
    agent.show(scene_frame("kettle", seed=7))
    assert reply(agent, "this is a boox") == (Act.CLARIFY, "Did you mean box?")
    assert reply(agent, "no") == \
        (Act.ASK_NAME, "Sorry. What is it called? You can also type or spell it.")
    assert agent.policy.awaits_name()
    assert reply(agent, VOICES / LAMP) == (Act.CLARIFY, "Is it called a lamp?")
    assert names(agent) == [("box", 1)]
    act, text = reply(agent, "yes")
    assert act is Act.LEARNED and text.startswith("Ok, I learned lamp."), text
    assert sorted(names(agent)) == [("box", 1), ("lamp", 1)]


def test_the_heldout_manifest_spells_each_blind_name_once_with_its_own_learn_clip():
    rows = json.loads((VOICES / "spelled_heldout" / "manifest.json").read_text())
    names = [line.strip() for line in (VOICES.parent / "spelled_heldout_names.txt")
             .read_text().splitlines() if line.strip() and not line.startswith("#")]
    assert [r["name"] for r in rows] == names and len(names) == 48
    assert not set(names) & {r["name"] for r in manifest().values()}   # none tuned on
    for family in ("flite", "festival", "espeak"):
        ours = [r for r in rows if r["family"] == family]
        assert len(ours) == 16 and {r["noise"] for r in ours} >= {"none", "white", "babble"}
        # a carrier is said in clean and in noisy clips alike
        assert {r["noise"] == "none" for r in ours if r["carrier"]} == {True, False}
    for r in rows:
        assert (VOICES / r["file"]).is_file() and (VOICES / r["learn_clip"]).is_file()
        assert r["learn_text"].endswith(" " + r["name"])


def test_a_changing_sentence_heard_sure_while_a_name_is_asked_for_is_asked_about(agent):
    """Spelled letters the grammar forces onto a sentence ("R, A, K, E" heard as "this is a
    shoebox": bench spelling --set heldout) must not store a name unasked."""
    asked_for_a_name(agent, "kettle")
    silence = np.zeros(16000, dtype=np.int16)            # no letters: the sentence stands
    (turn,) = agent.handle_heard(silence, spoken("this is a shoebox"))
    assert turn.act is Act.CLARIFY and "shoebox" in turn.text, turn.text
    assert names(agent) == []
    assert reply(agent, "no")[0] is not Act.LEARNED
    assert names(agent) == []
    # a question heard so is still answered at once
    assert agent.policy.awaits_name()
    (turn,) = agent.handle_heard(silence, spoken("what is this"))
    assert turn.act is not Act.CLARIFY and names(agent) == []
