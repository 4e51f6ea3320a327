"""DialoguePolicy on a real SQLite store and real perception of rendered scenes.

Intents are given as the typed messages the parser would produce (the parser has its own
tests); everything below the policy is real: segmentation, SIFT, the matcher, the store,
the relation model.
"""

from __future__ import annotations

import pytest

from kille_voice.agent import typed_utterance
from kille_voice.dialogue.policy import DialoguePolicy
from kille_voice.dialogue.settings import DialogueSettings
from kille_voice.events import EventRecorder
from kille_voice.knowledge.store import KnowledgeStore
from kille_voice.messages import DialogueAct as Act, Intent, Utterance, Word
from kille_voice.perception.pipeline import Perceiver
from test_dialogue_scenes import scene_frame


@pytest.fixture(scope="module")
def views():
    perceiver = Perceiver()
    cache = {}

    def view(name):
        if name not in cache:
            cache[name] = perceiver.perceive(scene_frame(name))
        return cache[name]

    return view


@pytest.fixture
def store(tmp_path):
    with KnowledgeStore(tmp_path / "k.sqlite3") as s:
        yield s


def say(policy, views, scene, name, text=None, utterance=None, **slots):
    intent = Intent(name, slots) if name else None
    utterance = utterance or typed_utterance(text or name or "")
    return policy.respond(intent, utterance, views(scene) if scene else None)


def test_learn_then_recognise_a_new_view_and_admit_what_is_unknown(store, views):
    policy = DialoguePolicy(store)
    assert policy.greet().act is Act.GREET
    assert say(policy, views, "book", "recognize").act is Act.UNKNOWN
    turn = say(policy, views, "book", "learn", object="book")
    assert (turn.act, turn.text) == (Act.LEARNED, "Ok, I learned book.")
    assert [(o.name, o.samples) for o in store.objects()] == [("book", 1)]
    turn = say(policy, views, "book2", "recognize")
    # One view only: the agent asks for more (its first question, within the budget).
    assert turn.act is Act.ASK_MORE_SAMPLES
    assert turn.text == "The object is thought to be a book. Could you show me more of book?"
    assert turn.objects[0].name == "book"
    turn = say(policy, views, "box", "recognize")
    assert (turn.act, turn.text) == (Act.UNKNOWN, "I don't know what this is.")


def test_correct_reinforces_the_recognised_object_with_the_view_seen(store, views):
    policy = DialoguePolicy(store)
    say(policy, views, "book", "learn", object="book")
    say(policy, views, "book2", "recognize")
    turn = say(policy, views, "book2", "correct")
    assert (turn.act, turn.text) == (Act.REINFORCED, "Ok, I learned book.")
    assert store.objects()[0].samples == 2
    # Nothing recognised any more: a second "correct" stores nothing.
    revision = store.revision
    assert say(policy, views, "book2", "correct").act is Act.ERROR
    assert store.revision == revision


def test_no_after_a_recognition_asks_for_the_name(store, views):
    policy = DialoguePolicy(store)
    say(policy, views, "book", "learn", object="book")
    say(policy, views, "book2", "recognize")
    assert say(policy, views, "book2", "deny").act is Act.ASK_NAME
    assert store.objects()[0].samples == 1


def test_initiative_is_at_most_one_unsolicited_question_every_n_turns(store, views):
    policy = DialoguePolicy(store, DialogueSettings(initiative_every=3))
    say(policy, views, "book", "learn", object="book")             # turn 1
    acts = [say(policy, views, "book2", "recognize").act for _ in range(5)]   # turns 2-6
    assert acts == [Act.ASK_MORE_SAMPLES, Act.RECOGNIZED, Act.RECOGNIZED,
                    Act.ASK_MORE_SAMPLES, Act.RECOGNIZED]


def test_a_well_known_object_is_recognised_without_questions(store, views):
    policy = DialoguePolicy(store, DialogueSettings(min_samples=1, small_margin=0.0))
    say(policy, views, "book", "learn", object="book")
    say(policy, views, "box", "learn", object="box")
    turn = say(policy, views, "book2", "recognize")
    assert (turn.act, turn.text) == (Act.RECOGNIZED, "The object is thought to be a book.")
    assert [o.name for o in turn.objects][:2] == ["book", "box"]


def test_with_two_unknown_objects_in_view_the_agent_asks_which_one_is_meant(store, views):
    # Issue 12 B: the thesis took the central region; with two objects placed alike that
    # was a coin toss. Now the agent asks, and learns the region the tutor picks.
    policy = DialoguePolicy(store)
    turn = say(policy, views, "book_box", "learn", object="book")
    assert (turn.act, turn.text) == (Act.CLARIFY,
                                     "Which one do you mean \u2014 the left one or the right one?")
    assert store.objects() == []
    turn = say(policy, views, "book_box", "choose", which="left")
    assert (turn.act, turn.text) == (Act.LEARNED, "Ok, I learned book.")
    stored = store.samples("book")[0]
    left = min(views("book_box").regions, key=lambda r: r.centroid_mm[0])
    assert stored.view["bbox"] == [int(v) for v in left.bbox]


def test_relation_learned_from_two_recognised_objects_then_described(store, views):
    policy = DialoguePolicy(store)
    for scene, name in (("box", "box"), ("box2", "box"), ("gnome", "gnome"), ("gnome2", "gnome")):
        say(policy, views, scene, "learn", object=name)
    turn = say(policy, views, "box_gnome", "recognize")
    # Issue 12 B: an answer for each object, left to right, not a question back.
    assert (turn.act, turn.text) == (Act.RECOGNIZED,
                                     "The left one is a box and the right one is a gnome.")
    turn = say(policy, views, "box_gnome", "relation", target="box",
               relation="to the left of", landmark="gnome")
    assert (turn.act, turn.relation) == (Act.RELATION_LEARNED, "to the left of")
    assert turn.text == "Okay, this relation is called 'to the left of'."
    [sample] = store.relation_samples()
    assert (sample.target, sample.landmark) == ("box", "gnome")
    assert sample.vector[0] < -200          # box centre left of gnome centre, in mm
    turn = say(policy, views, "box_gnome", "recognize")
    assert (turn.act, turn.text) == (Act.RELATION_DESCRIBED,
                                     "The left one is a box and the right one is a gnome. "
                                     "The box is to the left of the gnome.")
    # Swapped placement: answered through the counterpart relation.
    turn = say(policy, views, "gnome_box", "where_these")
    assert turn.act is Act.RELATION_DESCRIBED
    assert turn.relation == "to the right of"
    assert turn.text == "The box is to the right of the gnome."
    turn = say(policy, views, "gnome_box", "where_is", object="gnome")
    assert turn.text == "The gnome is to the left of the box."
    # "correct" after a description reinforces the relation.
    assert say(policy, views, "gnome_box", "correct").act is Act.REINFORCED
    assert len(store.relation_samples()) == 2


def test_unlearn_last_relearn_and_forget(store, views):
    policy = DialoguePolicy(store)
    say(policy, views, "book", "learn", object="gnome")
    turn = say(policy, views, "book", "wrong")
    assert (turn.act, turn.text) == (Act.UNLEARNED, "Ok, sorry. I forgot about it.")
    assert store.objects() == []
    say(policy, views, "book", "learn", object="gnome")
    turn = say(policy, views, "book", "relabel", object="book")
    assert (turn.act, turn.text) == (Act.RELABELED, "Ok, I learned book.")
    assert [o.name for o in store.objects()] == ["book"]
    say(policy, views, "gnome", "learn", object="gnome")
    turn = say(policy, views, None, "forget", object="gnome")
    assert (turn.act, turn.text) == (Act.FORGOT, "Ok, I forgot all gnomes.")
    assert [o.name for o in store.objects()] == ["book"]


def test_a_name_that_sounds_like_a_known_one_is_confirmed_then_merged_later(store, views):
    policy = DialoguePolicy(store)
    say(policy, views, "box", "learn", object="boss")      # the thesis's mishearing
    turn = say(policy, views, "box2", "learn", object="box")
    assert (turn.act, turn.text) == (Act.CLARIFY, "Did you mean boss?")
    assert store.samples("boss") and len(store.samples()) == 1      # nothing stored yet
    turn = say(policy, views, "box2", "deny")
    assert turn.act is Act.LEARNED
    assert sorted(o.name for o in store.objects()) == ["boss", "box"]
    turn = say(policy, views, None, "merge", source="boss", target="box")
    assert (turn.act, turn.text) == (Act.MERGED, "Ok, everything I knew as boss is now box.")
    assert [(o.name, o.samples) for o in store.objects()] == [("box", 2)]


def test_yes_to_did_you_mean_stores_under_the_known_name(store, views):
    policy = DialoguePolicy(store)
    say(policy, views, "box", "learn", object="box")
    assert say(policy, views, "box2", "learn", object="boss").act is Act.CLARIFY
    assert say(policy, views, "box2", "correct").act is Act.LEARNED
    assert [(o.name, o.samples) for o in store.objects()] == [("box", 2)]


def test_a_name_heard_with_low_confidence_is_confirmed_before_storing(store, views):
    policy = DialoguePolicy(store)
    heard = Utterance("this is a box", words=(Word("this", 0.9), Word("is", 0.9),
                                               Word("a", 0.9), Word("box", 0.3)),
                      confidence=0.7, engine="sphinx", in_grammar=True)
    turn = say(policy, views, "box", "learn", utterance=heard, object="box")
    assert (turn.act, turn.text) == (Act.CLARIFY, "Did you say box?")
    assert store.objects() == []
    turn = say(policy, views, "box", "deny")
    assert turn.act is Act.ASK_NAME and store.objects() == []
    say(policy, views, "box", "learn", utterance=heard, object="box")
    # "I said a box" answers the question too.
    turn = say(policy, views, "box", "relabel", object="box")
    assert turn.act is Act.LEARNED and [o.name for o in store.objects()] == ["box"]


def heard(text: str) -> Utterance:
    """A sure decode of ``text`` whose words (the name's too) were all heard clearly."""
    return Utterance(text, words=tuple(Word(w, 0.95) for w in text.split()), confidence=0.95,
                     engine="sphinx", in_grammar=True)


def test_a_spoken_new_name_for_an_object_recognised_surely_is_asked_about(store, views):
    """Rule 1: a new name heard for the book the recogniser is sure of is asked about; a
    typed one is the tutor's word and stored, as the thesis's dialogues do."""
    policy = DialoguePolicy(store, DialogueSettings(min_samples=1, small_margin=0.0))
    say(policy, views, "book", "learn", object="book")
    say(policy, views, "box", "learn", object="box")
    policy = DialoguePolicy(store, DialogueSettings(min_samples=1, small_margin=0.0))
    turn = say(policy, views, "book2", "learn", utterance=heard("this is a gnome"),
               object="gnome")
    assert (turn.act, turn.text) == (Act.CLARIFY,
                                     "I know this as the book. Is it really a gnome?")
    assert say(policy, views, "book2", "deny").act is Act.ERROR
    assert [(o.name, o.samples) for o in store.objects()] == [("book", 1), ("box", 1)]
    say(policy, views, "book2", "learn", utterance=heard("this is a gnome"),
        object="gnome")
    turn = say(policy, views, "book2", "correct")
    assert (turn.act, turn.text) == (Act.LEARNED, "Ok, I learned gnome.")
    assert [(o.name, o.samples) for o in store.objects()] == [
        ("book", 1), ("box", 1), ("gnome", 1)]
    policy = DialoguePolicy(store, DialogueSettings(min_samples=1, small_margin=0.0))
    turn = say(policy, views, "book2", "learn", object="cup")
    assert (turn.act, turn.text) == (Act.LEARNED, "Ok, I learned cup.")


def test_a_spoken_known_name_against_a_sure_recognition_is_asked_about(store, views):
    """Rule 1: "this is a box" heard (sure) as "this is a book" for the box the recogniser
    is sure of would store the box's view as the book."""
    policy = DialoguePolicy(store, DialogueSettings(min_samples=1, small_margin=0.0))
    say(policy, views, "book", "learn", object="book")
    say(policy, views, "box", "learn", object="box")
    policy = DialoguePolicy(store, DialogueSettings(min_samples=1, small_margin=0.0))
    turn = say(policy, views, "box", "learn", utterance=heard("this is a book"), object="book")
    assert (turn.act, turn.text) == (Act.CLARIFY, "I know this as the box. Is it really a book?")
    assert say(policy, views, "box", "deny").act is Act.ERROR
    assert [(o.name, o.samples) for o in store.objects()] == [("book", 1), ("box", 1)]
    # the same name as recognised is no disagreement: stored at once
    turn = say(policy, views, "box", "learn", utterance=heard("this is a box"), object="box")
    assert turn.act is Act.LEARNED
    assert [(o.name, o.samples) for o in store.objects()] == [("book", 1), ("box", 2)]


def test_rename_and_merge_into_a_known_name(store, views):
    policy = DialoguePolicy(store)
    say(policy, views, "box", "learn", object="boss")
    turn = say(policy, views, None, "rename", source="boss", target="crate")
    assert (turn.act, turn.text) == (Act.RENAMED, "Ok, from now on I call the boss a crate.")
    say(policy, views, "book", "learn", object="book")
    turn = say(policy, views, None, "rename", source="crate", target="book")
    assert turn.act is Act.MERGED
    assert [(o.name, o.samples) for o in store.objects()] == [("book", 2)]


def test_what_do_you_know_lists_objects_counts_and_relations(store, views):
    policy = DialoguePolicy(store)
    turn = say(policy, views, None, "knowledge")
    assert turn.act is Act.KNOWLEDGE and "don't know anything" in turn.text
    for scene, name in (("book", "book"), ("book2", "book"), ("box", "box")):
        say(policy, views, scene, "learn", object=name)
    store.add_relation_sample("near", "book", "box", (100.0, 0.0, 0.0))
    turn = say(policy, views, None, "knowledge")
    assert turn.text == ("I know book (2 views) and box (1 view), "
                         "and the relations 'near' (1 sample).")
    assert [(o.name, o.score) for o in turn.objects] == [("book", 2.0), ("box", 1.0)]


def test_goodbye_ends_the_session(store, views):
    policy = DialoguePolicy(store)
    assert not policy.finished
    assert say(policy, views, None, "bye").act is Act.GOODBYE
    assert policy.finished


def test_a_new_scene_of_known_objects_prompts_one_question(store, views):
    policy = DialoguePolicy(store, DialogueSettings(initiative_every=2))
    say(policy, views, "bottle", "learn", object="bottle")
    say(policy, views, "book", "learn", object="book")
    turn = policy.notice(views("bottle_book"))
    assert turn is not None and turn.act is Act.ASK_RELATION
    assert "bottle" in turn.text and "book" in turn.text
    assert policy.notice(views("bottle_book")) is None          # asked once per scene
    assert policy.notice(views("book")) is None                 # one object: nothing to ask


def test_every_turn_reports_dialogue_perception_and_knowledge_events(store, views):
    events = EventRecorder()
    policy = DialoguePolicy(store, events=events)
    say(policy, views, "book", "learn", object="book")
    say(policy, views, "book", "recognize")
    assert events.kinds() == [
        ("dialogue", "start"), ("knowledge", "start"), ("knowledge", "end"), ("dialogue", "end"),
        ("dialogue", "start"), ("perception", "start"), ("perception", "end"),
        ("dialogue", "end")]
    assert events.events[3].payload["act"] == "learned"
    assert events.events[2].payload["sample"] == store.samples()[0].id


def test_settings_are_validated():
    with pytest.raises(ValueError):
        DialogueSettings(initiative_every=0)
    with pytest.raises(ValueError):
        DialogueSettings(confirm_below=1.5)
    with pytest.raises(ValueError):
        DialogueSettings(min_samples=0)


def test_repairs_undo_this_sessions_sample_not_one_another_process_stored_since(tmp_path,
                                                                                views):
    db = tmp_path / "shared.sqlite3"
    with KnowledgeStore(db) as mine, KnowledgeStore(db) as theirs:
        policy = DialoguePolicy(mine)
        other = DialoguePolicy(theirs)
        say(policy, views, "book", "learn", object="gnome")
        say(other, views, "box", "learn", object="box")          # another session, later
        turn = say(policy, views, None, "relabel", object="book")
        assert turn.act is Act.RELABELED
        assert sorted((o.name, o.samples) for o in mine.objects()) == [("book", 1), ("box", 1)]
        assert say(policy, views, None, "wrong").act is Act.UNLEARNED
        assert [(o.name, o.samples) for o in theirs.objects()] == [("box", 1)]


def test_no_right_after_learning_takes_the_sample_back(store, views):
    policy = DialoguePolicy(store)
    say(policy, views, "box", "learn", object="boss")
    turn = say(policy, views, "box", "deny")
    assert (turn.act, turn.text) == (Act.UNLEARNED,
                                     "Ok, sorry. I forgot about it. What is it called?")
    assert store.objects() == []
    assert say(policy, views, "box", "deny").act is Act.ERROR     # nothing left to deny
