"""Active learning (issue 14.1): after a lesson whose views show one side only, the agent
asks once for the back ("Could you show me the back of the book too?"); the tutor turns
the object and names it again, and the back is stored under the same name.

Frames come from the drivable synthetic camera (``SceneControl``: ``:turn book 180``), the
store is a real SQLite file, and the question's premise is checked on the store itself
(``perception.views.side_coverage`` of the stored views).
"""

from __future__ import annotations

import pytest

from kille_voice.agent import Agent
from kille_voice.dialogue.replies import phrase
from kille_voice.knowledge.store import KnowledgeStore
from kille_voice.messages import DialogueAct as Act
from kille_voice.perception.pipeline import Perceiver
from kille_voice.perception.views import SideSettings, side_coverage
from kille_voice.sources.synthetic import SceneObject, SyntheticSource

BACK_OF_BOOK = phrase("ask_other_side", name="book")


def camera(*objects: SceneObject) -> SyntheticSource:
    return SyntheticSource(objects=list(objects), seed=5)


def lesson(agent: Agent, text: str, frames: int = 3):
    """The tutor holds the object up (the camera takes ``frames`` frames of it) and names
    it, as in a live session."""
    for _ in range(frames):
        agent.look()
    [turn] = agent.handle_text(text)
    return turn


def stored_sides(store, name: str):
    return side_coverage([s.features for s in store.samples(name)])


def test_asks_for_the_back_once_and_stores_the_back_under_the_same_name(tmp_path):
    with KnowledgeStore(tmp_path / "k.sqlite3") as store, \
            Agent(store, camera=camera(SceneObject("book"))) as agent:
        first = lesson(agent, "this is a book")
        assert (first.act, first.reply) == (Act.LEARNED, "ask_other_side")
        assert first.text == f"{phrase('learned', name='book')} {BACK_OF_BOOK}"
        assert stored_sides(store, "book").needs_other_side
        front = [s.id for s in store.samples("book")]
        assert front

        agent.camera.scene.apply(":turn book 180")
        back = lesson(agent, "this is a book")
        assert (back.act, back.reply, back.text) == (Act.LEARNED, "learned",
                                                     phrase("learned", name="book"))
        samples = store.samples("book")
        assert [o.name for o in store.objects()] == ["book"]
        assert [s.id for s in samples][:len(front)] == front and len(samples) > len(front)
        assert not stored_sides(store, "book").needs_other_side
        # The stored back is what the agent now recognises the turned book by.
        [seen] = agent.handle_text("what is this")
        assert seen.act in (Act.RECOGNIZED, Act.ASK_MORE_SAMPLES)
        assert seen.objects[0].name == "book"


def test_not_asked_again_for_a_name_once_asked_but_asked_for_another(tmp_path):
    with KnowledgeStore(tmp_path / "k.sqlite3") as store, \
            Agent(store, camera=camera(SceneObject("book"))) as agent:
        assert lesson(agent, "this is a book").reply == "ask_other_side"
        before = len(store.samples("book"))
        for _ in range(3):                  # past the initiative budget
            agent.handle_text("what do you know")
        agent.camera.scene.apply(":turn book 10")
        again = lesson(agent, "this is a book")
        assert (again.act, again.reply) == (Act.LEARNED, "learned")
        assert BACK_OF_BOOK not in again.text
        # Still one side only: the question was withheld because it was asked, not because
        # the views cover the book now.
        assert stored_sides(store, "book").needs_other_side
        assert len(store.samples("book")) > before

        agent.camera.objects = [SceneObject("box")]
        box = lesson(agent, "this is a box")
        assert (box.reply, box.text) == ("ask_other_side",
                                         f"{phrase('learned', name='box')} "
                                         f"{phrase('ask_other_side', name='box')}")


def test_never_asked_when_the_stored_views_cover_the_sides(tmp_path):
    path = tmp_path / "k.sqlite3"
    with KnowledgeStore(path) as store, \
            Agent(store, camera=camera(SceneObject("book", yaw_deg=180.0))) as agent:
        lesson(agent, "this is a book")
    with KnowledgeStore(path) as store:
        # the front, taught in another session: now front and back are stored
        with Agent(store, camera=camera(SceneObject("book"))) as agent:
            turn = lesson(agent, "this is a book")
            assert (turn.act, turn.reply, turn.text) == (Act.LEARNED, "learned",
                                                         phrase("learned", name="book"))
        assert not stored_sides(store, "book").needs_other_side


def test_the_question_waits_for_the_initiative_budget(tmp_path):
    with KnowledgeStore(tmp_path / "k.sqlite3") as store, \
            Agent(store, camera=camera(SceneObject("book"))) as agent:
        agent.show(agent.camera.read())              # a still picture: no question
        agent.handle_text("this is a book")
        for _ in range(3):
            agent.handle_text("what do you know")
        agent.camera.scene.apply(":turn book 15")
        agent.look()
        [more] = agent.handle_text("what is this")
        assert more.act is Act.ASK_MORE_SAMPLES   # one view known: "show me more of book"
        agent.camera.objects = [SceneObject("box")]
        # The turn after that question: the box is learned without asking ...
        assert lesson(agent, "this is a box").reply == "learned"
        assert store.samples("box")
        # ... and its back is asked for at its next lesson, once the budget allows.
        agent.handle_text("what do you know")
        agent.handle_text("what do you know")
        assert lesson(agent, "this is a box").reply == "ask_other_side"


def test_a_lesson_on_one_still_frame_does_not_ask(tmp_path):
    """The thesis's dialogues teach from still pictures; they keep their wording."""
    with KnowledgeStore(tmp_path / "k.sqlite3") as store, Agent(store) as agent:
        agent.show(camera(SceneObject("book")).read())
        [turn] = agent.handle_text("this is a book")
        assert (turn.act, turn.reply) == (Act.LEARNED, "learned")
        assert stored_sides(store, "book").needs_other_side


def test_many_stored_views_are_judged_on_a_bounded_spread_of_them():
    perceiver = Perceiver()
    front, back = (perceiver.perceive(camera(SceneObject("book", yaw_deg=yaw)).read())
                   .focus_features() for yaw in (0.0, 180.0))
    settings = SideSettings(max_views=4)
    many_fronts = side_coverage([front] * 9, settings)
    assert len(many_fronts.turns) == 4 and many_fronts.needs_other_side
    # the spread keeps the first and the last view, so a back stored last still counts
    assert not side_coverage([front] * 9 + [back], settings).needs_other_side
    with pytest.raises(ValueError):
        SideSettings(max_views=1)


def test_a_view_turned_past_every_stored_one_is_asked_to_be_turned_back(tmp_path):
    """Issue 14.1: with a small margin, a view turned 40 degrees past every stored view of
    the book is asked to be turned back ("a bit to the left" after a turn to the right,
    clockwise seen from above); within the stored views, "show me more" as before."""
    from kille_voice.dialogue.settings import DialogueSettings

    # Every recognition between two known names counts as won by a small margin, and a
    # question may come every turn.
    settings = DialogueSettings(min_samples=1, small_margin=1.0, initiative_every=1)
    with KnowledgeStore(tmp_path / "k.sqlite3") as store:
        with Agent(store, camera=camera(SceneObject("box")), settings=settings) as other:
            lesson(other, "this is a box")
        with Agent(store, camera=camera(SceneObject("book")), settings=settings) as agent:
            lesson(agent, "this is a book")
            stored = len(store.samples("book"))

            def asked_after_turning(degrees: float):
                agent.camera.scene.apply(f":turn book {degrees:g}")
                for _ in range(3):
                    agent.look()
                [turn] = agent.handle_text("what is this")
                return turn

            turned_right = asked_after_turning(40)
            assert (turned_right.act, turned_right.reply) == (Act.ASK_MORE_SAMPLES, "ask_turn")
            assert turned_right.text.endswith(
                phrase("ask_turn", name="book", direction="left")), turned_right.text
            turned_left = asked_after_turning(-80)
            assert turned_left.text.endswith(
                phrase("ask_turn", name="book", direction="right")), turned_left.text
            facing = asked_after_turning(40)
            assert (facing.act, facing.reply) == (Act.ASK_MORE_SAMPLES, "ask_more")
            assert len(store.samples("book")) == stored       # a question stores nothing
