"""An object turned in front of the camera: one presentation, a few diverse views stored."""

from __future__ import annotations

import pytest

from kille_voice.agent import Agent
from kille_voice.dialogue.scene import Presentation
from kille_voice.knowledge.store import KnowledgeStore
from kille_voice.messages import DialogueAct as Act
from kille_voice.perception.pipeline import Perceiver
from kille_voice.sources.synthetic import SceneObject, render_scene

YAWS = (-45, -30, -15, 0, 15, 30, 45)


@pytest.fixture(scope="module")
def turning():
    """Frames of a book turned from -45 to +45 degrees, and a box frame."""
    book = [render_scene([SceneObject("book", (0, 0, 850), yaw_deg=y)], seed=i)
            for i, y in enumerate(YAWS)]
    box = render_scene([SceneObject("box", (0, 0, 850))], seed=99)
    return book, box


@pytest.fixture
def agent(tmp_path):
    with KnowledgeStore(tmp_path / "k.sqlite3") as store:
        with Agent(store) as a:
            yield a


def test_naming_a_presented_object_stores_several_diverse_views(agent, turning):
    book, _ = turning
    agent.show(book)
    assert len(agent.presentation.views) == len(YAWS)
    [turn] = agent.handle_text("this is a book")
    assert turn.act is Act.LEARNED
    kept = agent.store.samples("book")
    assert 2 <= len(kept) <= 4
    assert kept[0].view["presentation"] == {"frames": len(YAWS), "kept": len(kept)}
    # "That is not what I said" takes back the whole presentation, not only its last view.
    assert agent.handle_text("that is not what i said")[0].act is Act.UNLEARNED
    assert agent.store.objects() == []


def test_relearning_moves_every_view_of_the_presentation(agent, turning):
    book, _ = turning
    agent.show(book)
    agent.handle_text("this is a gnome")
    n = len(agent.store.samples("gnome"))
    assert agent.handle_text("i said a book")[0].act is Act.RELABELED
    assert [(o.name, o.samples) for o in agent.store.objects()] == [("book", n)]


def test_another_object_or_an_empty_view_starts_a_new_presentation(turning):
    book, box = turning
    perceiver = Perceiver()
    presentation = Presentation()
    for frame in book[:3]:
        presentation.add(perceiver.perceive(frame))
    assert len(presentation.views) == 3
    presentation.add(perceiver.perceive(box))
    assert len(presentation.views) == 1
    presentation.add(perceiver.perceive(render_scene([])))
    assert presentation.views == []
    with pytest.raises(ValueError):
        Presentation(max_views=0)


def test_a_single_frame_still_stores_one_view(agent, turning):
    book, _ = turning
    agent.show(book[3])
    agent.handle_text("this is a book")
    assert len(agent.store.samples("book")) == 1


def test_recognition_averages_the_last_frames_of_the_presentation(tmp_path, turning):
    from kille_voice.events import EventRecorder

    book, box = turning
    events = EventRecorder()
    with KnowledgeStore(tmp_path / "k.sqlite3") as store, Agent(store, events=events) as agent:
        agent.show(box)
        agent.handle_text("this is a box")
        agent.show(book[3])
        agent.handle_text("this is a book")
        agent.show(book[2:5])
        events.events.clear()
        [turn] = agent.handle_text("what is this")
        assert turn.objects[0].name == "book" and turn.act in (Act.RECOGNIZED,
                                                                Act.ASK_MORE_SAMPLES)
        [start] = [e for e in events.events if e.stage.value == "perception" and e.type == "start"]
        assert start.payload == {"op": "recognize", "regions": 1, "frames": 3}
