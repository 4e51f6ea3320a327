"""The rendered camera driven by hand (issue 15): camera commands in the terminal and from the
page, kept apart from what is said to the agent; the camera thread sleeping while nothing
changes; the page's label agreeing with the spoken answer."""

from __future__ import annotations

import io
import json
import time
from contextlib import contextmanager

import pytest

from kille_voice.errors import KilleError
from kille_voice.knowledge.store import KnowledgeStore
from kille_voice.live.camera import SETTLE_FRAMES, CameraWorker
from kille_voice.live.session import LiveSession, RunSettings
from kille_voice.perception.pipeline import Perceiver
from kille_voice.sources.synthetic import (CATALOG, FAR_Z_MM, NEAR_Z_MM, SceneControl,
                                           SceneObject, SyntheticSource)
from kille_voice.web.hub import LiveHub
from test_live import wait_for


def names(scene):
    return sorted(o.name for o in scene.objects)


def test_scene_commands_put_take_move_turn_clear_and_the_frame_follows():
    scene = SceneControl([SceneObject("book")])
    source = SyntheticSource(scene=scene)
    perceiver = Perceiver()
    assert len(perceiver.perceive(source.read()).regions) == 1

    assert "cup" in scene.apply(":put cup")
    assert names(scene) == ["book", "cup"]
    assert len(perceiver.perceive(source.read()).regions) == 2     # the picture changed

    cup = next(o for o in scene.objects if o.name == "cup")
    scene.apply(":move cup left")
    moved = next(o for o in scene.objects if o.name == "cup")
    assert moved.position_mm[0] < cup.position_mm[0]
    scene.apply(":move cup nearer")
    assert next(o for o in scene.objects if o.name == "cup").position_mm[2] < 850
    scene.apply(":turn book 30")
    assert next(o for o in scene.objects if o.name == "book").yaw_deg == 30
    assert "book" in scene.apply(":list") and "paint can" in scene.apply(":list")
    scene.apply(":take cup")
    assert names(scene) == ["book"]
    scene.apply(":put paint can right")
    can = next(o for o in scene.objects if o.name == "paint can")
    assert can.position_mm[0] > 0
    scene.apply(":clear")
    assert scene.objects == []
    assert perceiver.perceive(source.read()).regions == []
    assert ":put" in scene.apply(":help") and ":turn" in scene.apply(":help")


@pytest.mark.parametrize("command", [":put hat", ":put", ":take mug", ":move book up",
                                     ":move book left 99", ":turn book sideways",
                                     ":turn book 1000", ":dance", ":", ":put book",
                                     ":move book farther 5", ":move book right 8"])
def test_a_bad_camera_command_is_one_sentence_and_changes_nothing(command):
    scene = SceneControl([SceneObject("book")])
    before, version = scene.objects, scene.version
    with pytest.raises(KilleError) as caught:
        scene.apply(command)
    assert "\n" not in str(caught.value) and str(caught.value).endswith(".")
    assert scene.objects == before and scene.version == version


def test_objects_never_touch_or_leave_the_depth_band():
    scene = SceneControl([SceneObject("book")])
    scene.apply(":put cup")                   # beside the book, with a gap
    with pytest.raises(KilleError, match="bump into"):
        for _ in range(10):
            scene.apply(":move cup right")
    for _ in range(10):
        try:
            scene.apply(":move book farther")
        except KilleError:
            break
    book = next(o for o in scene.objects if o.name == "book")
    assert NEAR_Z_MM <= book.position_mm[2] <= FAR_Z_MM
    # Five objects fit; a sixth is refused with a sentence, not drawn on top of another.
    for name in ("apple", "car", "bottle"):
        scene.apply(f":put {name}")
    with pytest.raises(KilleError, match="no room"):
        scene.apply(":put gnome")
    assert len(Perceiver().perceive(SyntheticSource(scene=scene).read()).regions) == 5
    assert set(CATALOG) >= set(names(scene))


def _session(tmp_path, text, hub=None):
    out = io.StringIO()
    session = LiveSession(RunSettings(camera="synthetic", db=tmp_path / "k.sqlite3", web=False,
                                      demo="never", speech=False),
                          stdin=io.StringIO(text), out=out, hub=hub)
    return session, out


def test_typed_camera_commands_drive_the_scene_and_are_never_said_to_the_agent(tmp_path):
    session, out = _session(tmp_path, ":take book\n:put cup\nthis is a cup\n:clear\n"
                                      ":put book\nthis is a book\n:put cup right\n"
                                      "what do you know\n:put hat\n")
    assert session.run() == 0
    text = out.getvalue()
    assert "[camera: Took the book away.]" in text and "[camera: Put the cup in view.]" in text
    assert "'hat' is not in the catalogue" in text
    said = [turn.utterance.text for turn in session.agent.history if hasattr(turn, "utterance")]
    assert said == ["this is a cup", "this is a book", "what do you know"]
    with KnowledgeStore(tmp_path / "k.sqlite3") as store:
        # Each was learned from its own picture, not from the one before the command.
        assert sorted(o.name for o in store.objects()) == ["book", "cup"]
        cup = store.samples("cup")[0]
        assert cup.view["regions"] == 1 and abs(cup.view["centroid_mm"][0]) < 60   # alone
    assert not (tmp_path / "k.sqlite3.run.lock").exists()      # a clean exit leaves no lock
    events = [json.loads(t) for _, t in session.hub.events_since(0)]
    scenes = [e["payload"] for e in events if e["type"] == "scene"]
    assert scenes[0]["drivable"] and "cup" in scenes[0]["catalogue"]
    assert [o["name"] for o in scenes[-1]["objects"]] == ["book", "cup"]


def test_the_page_drives_the_camera_through_the_say_endpoint(tmp_path):
    hub = LiveHub()
    hub.submit(":take book")
    hub.submit(":put bottle")
    session, out = _session(tmp_path, "", hub=hub)
    session.settings = RunSettings(camera="synthetic", db=tmp_path / "k.sqlite3", web=False,
                                   demo="never", speech=False)
    import threading

    done = {}
    runner = threading.Thread(target=lambda: done.setdefault("rc", session.run()))
    # stdin is empty, so the session ends after the web inbox is drained.
    runner.start()
    runner.join(timeout=60)
    assert done.get("rc") == 0
    assert names(session.scene) == ["bottle"]
    assert "Put the bottle in view" in out.getvalue()
    assert not any(hasattr(t, "utterance") for t in session.agent.history)
    camera = [e["payload"] for _, t in hub.events_since(0) if (e := json.loads(t))["type"] == "camera"]
    assert [c["source"] for c in camera] == ["web", "web"] and all(c["ok"] for c in camera)


def test_camera_commands_on_a_real_device_or_recording_say_they_do_nothing(tmp_path):
    from kille_voice.frames import write_frame
    from kille_voice.sources.synthetic import render_scene

    frames = tmp_path / "frames"
    frames.mkdir()
    write_frame(render_scene([SceneObject("book")], seed=1), frames / "f000")
    out = io.StringIO()
    session = LiveSession(RunSettings(camera=f"recorded:{frames}", db=tmp_path / "k.sqlite3",
                                      web=False, demo="never", speech=False),
                          stdin=io.StringIO(":put cup\n"), out=out)
    assert session.run() == 0
    assert "camera commands do nothing" in out.getvalue()


@contextmanager
def book_in_view(tmp_path):
    """A running camera worker at 20 fps on a rendered book, its agent, scene and hub."""
    from kille_voice.agent import Agent

    scene = SceneControl([SceneObject("book")])
    hub = LiveHub()
    with KnowledgeStore(tmp_path / "k.sqlite3") as store, Agent(store) as agent:
        worker = CameraWorker("synthetic", agent, hub, lambda text: None, lambda turns: None,
                              fps=20.0, open_source=lambda spec: SyntheticSource(scene=scene))
        worker.start()
        try:
            yield scene, hub, agent, worker
        finally:
            worker.stop()


def test_the_camera_thread_sleeps_while_the_rendered_scene_is_unchanged(tmp_path):
    with book_in_view(tmp_path) as (scene, hub, agent, worker):
        wait_for(lambda: worker.sleeping, timeout=30, what="the worker to settle")
        settled = worker.frames
        assert settled == SETTLE_FRAMES
        time.sleep(1.0)                            # 20 frames' worth at 20 fps
        assert worker.frames == settled and worker.sleeping
        scene.apply(":put cup")
        assert worker.wait_settled(scene.version, timeout=30)
        assert worker.frames == settled + SETTLE_FRAMES
        assert len(agent.view.regions) == 2
    assert not worker._thread.is_alive()          # stop wakes the sleeping worker


def test_page_label_and_spoken_answer_agree(tmp_path):
    """The label the page shows is the recognition "what is this" answers with: the mean
    over the last frames, not the newest frame alone (which flickered)."""
    with book_in_view(tmp_path) as (scene, hub, agent, worker):
        wait_for(lambda: worker.sleeping, timeout=30, what="the first view")
        assert "learned book" in agent.handle_text("this is a book")[-1].text
        # Turned a long way: the scores now differ frame by frame.
        scene.apply(":turn book 40")
        assert worker.wait_settled(scene.version, timeout=30)
        label = [json.loads(t)["payload"] for _, t in hub.events_since(0)
                 if json.loads(t)["type"] == "recognition"][-1]["regions"][0]
        reply = agent.handle_text("what is this")[-1]
    spoken = reply.objects[0]
    assert label["ranked"][0]["name"] == spoken.name
    assert label["ranked"][0]["score"] == pytest.approx(spoken.score, abs=1e-9)
    assert (label["verdict"] == "known") == (reply.act.value in ("recognized", "ask_more_samples"))
