"""Issue 12's lessons, checked on what the agent ends up knowing, not on its replies alone.

Each scripted lesson in tests/scripts/ runs through the real ``chat --script`` command on
rendered scenes (real segmentation, SIFT, matcher, SQLite store). Afterwards the store is
opened and checked: the names and view counts, which view went to which name (the
history table's ``learned`` events and each sample's stored view), and that every object,
shown alone, is recognised under its own name.
"""

from __future__ import annotations

import pytest

from kille_voice.dialogue.scene import StoreRecognizer
from kille_voice.knowledge.store import KnowledgeStore
from kille_voice.perception.pipeline import Perceiver
from test_chat_scripts import chat_json, check, stage  # noqa: F401  (stage is a fixture)
from test_dialogue_scenes import scene_frame


@pytest.fixture(scope="module")
def perceiver():
    return Perceiver()


def recognised_alone(store: KnowledgeStore, perceiver, scene: str) -> str | None:
    view = perceiver.perceive(scene_frame(scene))
    assert len(view.regions) == 1
    return StoreRecognizer(store).predict(view.features[0]).name


def learned_events(store: KnowledgeStore) -> dict[int, str]:
    """sample id -> the name it was learned under, from the history table."""
    return {e["payload"]["sample"]: e["payload"]["name"] for e in store.history(1000)
            if e["kind"] == "learned"}


def run_lesson(stage, capsys, monkeypatch, tmp_path, script):
    db = tmp_path / "k.sqlite3"
    turns = chat_json(stage, capsys, monkeypatch, script, db)
    check(turns, script)
    return db


def test_two_objects_in_view_each_name_goes_to_its_own_object(stage, capsys, monkeypatch,
                                                              tmp_path, perceiver):
    db = run_lesson(stage, capsys, monkeypatch, tmp_path, "two_objects.txt")
    with KnowledgeStore(db) as store:
        assert [(o.name, o.samples) for o in store.objects()] == [("book", 1), ("cup", 1)]
        (cup,), (book,) = store.samples("cup"), store.samples("book")
        # The cup stood on the left, the book on the right (camera x, mm).
        assert cup.view["centroid_mm"][0] < 0 < book.view["centroid_mm"][0]
        assert learned_events(store)[cup.id] == "cup"
        assert learned_events(store)[book.id] == "book"
        assert recognised_alone(store, perceiver, "cup") == "cup"
        assert recognised_alone(store, perceiver, "book") == "book"


def test_left_right_other_and_bigger_pick_the_object_meant(stage, capsys, monkeypatch,
                                                           tmp_path, perceiver):
    db = run_lesson(stage, capsys, monkeypatch, tmp_path, "which_one.txt")
    with KnowledgeStore(db) as store:
        assert [(o.name, o.samples) for o in store.objects()] == [("book", 1), ("bottle", 1)]
        (bottle,), (book,) = store.samples("bottle"), store.samples("book")
        assert bottle.view["centroid_mm"][0] > 0                 # "the one on the right"
        # "the bigger one" of cup and book, once both were forgotten: the book (right).
        assert book.view["centroid_mm"][0] > 0 and book.view["regions"] == 2
        # The "is it really a cup?" that was answered no stored nothing anywhere.
        assert "cup" not in [e["payload"].get("name") for e in store.history(1000)
                             if e["kind"] == "learned" and e["payload"]["sample"] > book.id]
        assert recognised_alone(store, perceiver, "bottle") == "bottle"
        assert recognised_alone(store, perceiver, "book") == "book"


def test_repair_after_unlearning_relearns_the_same_view(stage, capsys, monkeypatch, tmp_path,
                                                        perceiver):
    db = run_lesson(stage, capsys, monkeypatch, tmp_path, "repair_unlearn.txt")
    with KnowledgeStore(db) as store:
        assert [(o.name, o.samples) for o in store.objects()] == [("book", 1), ("gnome", 1)]
        (book,), (gnome,) = store.samples("book"), store.samples("gnome")
        events = store.history(1000)
        bottle_sample = next(e["payload"]["sample"] for e in events
                             if e["kind"] == "learned" and e["payload"]["name"] == "bottle")
        assert {"name": "bottle", "sample": bottle_sample} in [
            e["payload"] for e in events if e["kind"] == "unlearned"]
        # The book's sample is the one taught first, untouched; the gnome has the view that
        # was taken back from "bottle" (the gnome scene), not the book's.
        assert learned_events(store)[book.id] == "book" and book.id < bottle_sample < gnome.id
        gnome_view = perceiver.perceive(scene_frame("gnome")).features[0]
        assert len(gnome.features) == len(gnome_view)
        assert (gnome.features.descriptors == gnome_view.descriptors).all()
        assert "bottle" not in store
        assert recognised_alone(store, perceiver, "book") == "book"
        assert recognised_alone(store, perceiver, "gnome") == "gnome"


def test_no_then_a_typed_name_relabels_the_view_taken_back(stage, capsys, monkeypatch,
                                                           tmp_path, perceiver):
    db = run_lesson(stage, capsys, monkeypatch, tmp_path, "repair_deny_typed.txt")
    with KnowledgeStore(db) as store:
        assert [(o.name, o.samples) for o in store.objects()] == [("book", 1), ("gnome", 1)]
        assert recognised_alone(store, perceiver, "book") == "book"
        assert recognised_alone(store, perceiver, "gnome") == "gnome"


def test_no_to_did_you_mean_after_a_typo_asks_for_the_name_again(stage, capsys, monkeypatch,
                                                                  tmp_path):
    db = run_lesson(stage, capsys, monkeypatch, tmp_path, "typo_name.txt")
    with KnowledgeStore(db) as store:
        assert [(o.name, o.samples) for o in store.objects()] == [("box", 1), ("shoebox", 1)]
        assert "boox" not in store
        # The shoebox sample is the view shown when "boox" was typed (scenes/box2).
        (shoebox,) = store.samples("shoebox")
        assert shoebox.view["centroid_mm"][0] < 0      # box2 stands at x = -30 mm


def test_a_typed_typo_of_a_grammar_name_is_asked_about_in_an_empty_store(
        stage, capsys, monkeypatch, tmp_path, perceiver):
    db = run_lesson(stage, capsys, monkeypatch, tmp_path, "typo_of_a_grammar_name.txt")
    with KnowledgeStore(db) as store:
        assert [(o.name, o.samples) for o in store.objects()] == [
            ("boss", 1), ("cup", 1), ("shoebox", 1)]
        assert "cuo" not in store and "banan" not in store and "banana" not in store
        assert recognised_alone(store, perceiver, "book") == "cup"   # the view "cuo" named


def test_one_object_named_twice_in_one_scene_is_asked_about(stage, capsys, monkeypatch,
                                                            tmp_path, perceiver):
    db = run_lesson(stage, capsys, monkeypatch, tmp_path, "one_object_two_names.txt")
    with KnowledgeStore(db) as store:
        assert [(o.name, o.samples) for o in store.objects()] == [("bottle", 2)]
        assert "cup" not in store and "box" not in store
        assert recognised_alone(store, perceiver, "book") == "bottle"


def test_a_name_whose_last_view_is_unlearned_leaves_every_listing(stage, capsys, monkeypatch,
                                                                  tmp_path):
    # "that is not what I said" after the only view of a name that relation samples still
    # mention: the name is gone from knowledge list, "what do you know" and the grammar.
    from kille_voice.agent import Agent
    from kille_voice.cli import main

    db = tmp_path / "k.sqlite3"
    monkeypatch.chdir(stage)
    with Agent.open(db, engine_kind=None) as agent:
        for scene, name in (("book", "book"), ("kettle", "kettle")):
            agent.show(scene_frame(scene))
            agent.handle_text(f"this is a {name}")
        assert "kettle" in agent.grammar().objects          # a taught name is in the grammar
        agent.show(scene_frame("kettle_book"))
        assert agent.handle_text("the kettle is to the left of the book")[0].act.value == \
            "relation_learned"
        # The kettle's only view is the last thing learned: take it back.
        assert agent.handle_text("that is not what I said")[0].act.value == "unlearned"
        assert [o.name for o in agent.store.objects()] == ["book"]
        assert len(agent.store.relation_samples()) == 1      # the relation sample stays
        assert agent.handle_text("what do you know")[0].text == (
            "I know book (1 view), and the relations 'to the left of' (1 sample).")
        assert "kettle" not in agent.grammar().objects
    capsys.readouterr()
    assert main(["knowledge", "list", "--db", str(db)]) == 0
    listing = capsys.readouterr().out
    assert "book" in listing and "kettle" not in listing


def test_a_relation_lesson_against_the_earlier_one_is_asked_about(stage, capsys, monkeypatch,
                                                                   tmp_path):
    # "left" said with the bottle on the right, after a lesson that put it on the left: the
    # question comes first, "no" stores nothing, and the right lesson is stored as said.
    db = run_lesson(stage, capsys, monkeypatch, tmp_path, "relation_against_earlier.txt")
    with KnowledgeStore(db) as store:
        samples = [(s.relation, s.target, s.landmark, s.vector[0])
                   for s in store.relation_samples()]
    assert [s[:3] for s in samples] == [("to the left of", "bottle", "book"),
                                        ("to the right of", "bottle", "book")]
    assert samples[0][3] < 0 < samples[1][3]      # the bottle's x: left, then right


def test_yes_to_a_relation_against_the_earlier_one_stores_it_as_said(tmp_path):
    from kille_voice.agent import Agent
    from kille_voice.messages import DialogueAct

    with Agent.open(tmp_path / "k.sqlite3", engine_kind=None) as agent:
        for name in ("book", "bottle"):
            agent.show(scene_frame(name))
            agent.handle_text(f"this is a {name}")
        agent.show(scene_frame("bottle_book"))
        agent.handle_text("the bottle is to the left of the book")
        agent.show(scene_frame("book_bottle"))
        (asked,) = agent.handle_text("the bottle is to the left of the book")
        assert asked.act is DialogueAct.CLARIFY
        assert len(agent.store.relation_samples()) == 1        # nothing stored yet
        (stored,) = agent.handle_text("yes")
        assert stored.act is DialogueAct.RELATION_LEARNED
        relations = [s.relation for s in agent.store.relation_samples()]
        assert relations == ["to the left of", "to the left of"]


def _bottle_left_of_book_three_times(agent) -> list:
    """The book and the bottle taught, then "the bottle is to the left of the book" three
    times with it on the left; the three lessons' acts."""
    for name in ("book", "bottle"):
        agent.show(scene_frame(name))
        agent.handle_text(f"this is a {name}")
    agent.show(scene_frame("bottle_book"))
    return [agent.handle_text("the bottle is to the left of the book")[0].act
            for _ in range(3)]


def test_the_side_of_three_earlier_lessons_asks_about_a_swapped_word(tmp_path):
    # The model's own check off (share 1): three lessons put the bottle on the left of the
    # book; "left" said with it on the right is asked about, and "no" stores nothing.
    from kille_voice.agent import Agent
    from kille_voice.dialogue.settings import DialogueSettings
    from kille_voice.messages import DialogueAct

    settings = DialogueSettings(relation_contradiction_share=1.0)
    with Agent.open(tmp_path / "k.sqlite3", engine_kind=None, settings=settings) as agent:
        assert _bottle_left_of_book_three_times(agent) == [DialogueAct.RELATION_LEARNED] * 3
        agent.show(scene_frame("book_bottle"))
        (asked,) = agent.handle_text("the bottle is to the left of the book")
        assert asked.act is DialogueAct.CLARIFY
        (declined,) = agent.handle_text("no")
        assert declined.act is DialogueAct.ERROR
        assert [s.relation for s in agent.store.relation_samples()] == ["to the left of"] * 3
        # said as it is, the lesson is stored at once
        (stored,) = agent.handle_text("the bottle is to the right of the book")
        assert stored.act is DialogueAct.RELATION_LEARNED
        assert len(agent.store.relation_samples()) == 4


def test_without_the_side_check_the_same_swap_is_stored_unasked(tmp_path):
    # The control: both checks off, the swapped word goes into the store as said.
    from kille_voice.agent import Agent
    from kille_voice.dialogue.settings import DialogueSettings
    from kille_voice.messages import DialogueAct

    settings = DialogueSettings(relation_contradiction_share=1.0, relation_side_lessons=0)
    with Agent.open(tmp_path / "k.sqlite3", engine_kind=None, settings=settings) as agent:
        _bottle_left_of_book_three_times(agent)
        agent.show(scene_frame("book_bottle"))
        (turn,) = agent.handle_text("the bottle is to the left of the book")
        assert turn.act is DialogueAct.RELATION_LEARNED
        assert len(agent.store.relation_samples()) == 4


def test_a_relation_read_loosely_is_asked_about_before_it_is_stored(tmp_path):
    # A relation lesson stores a sample of the two objects in view: read from free text
    # below confirm_changes_below, it is asked about first, as a name is (rule 1).
    from kille_voice.agent import Agent
    from kille_voice.messages import DialogueAct

    text = "bottle on the left of the book"
    with Agent.open(tmp_path / "k.sqlite3", engine_kind=None) as agent:
        loose = agent._get_parser().parse(text, ["book", "bottle"])
        assert loose.name == "relation" and \
            loose.confidence < agent.policy.settings.confirm_changes_below
        for name in ("book", "bottle"):
            agent.show(scene_frame(name))
            agent.handle_text(f"this is a {name}")
        agent.show(scene_frame("bottle_book"))
        (asked,) = agent.handle_text(text)
        assert asked.act is DialogueAct.CLARIFY
        assert "the bottle is to the left of the book" in asked.text
        assert agent.store.relation_samples() == []
        agent.handle_text("no")
        assert agent.store.relation_samples() == []           # "no": nothing stored
        agent.handle_text(text)
        (stored,) = agent.handle_text("yes")
        assert stored.act is DialogueAct.RELATION_LEARNED
        assert [(s.relation, s.target, s.landmark) for s in agent.store.relation_samples()] \
            == [("to the left of", "bottle", "book")]
