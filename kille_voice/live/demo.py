"""The demo: a chat script on rendered scenes, played through a live session's agent.

The demo's lines are data in the chat-script format of ``dialogue/script.py`` (``show`` and
``say`` lines, ``#`` comments). A demo ``show`` line names rendered objects instead of frame
files: ``NAME@X,Y,Z`` (position in mm, camera coordinates) with an optional ``/YAW``
(degrees). It learns two objects, recognises one, is taught a relation, is asked where the
objects are and what it knows, and leaves with a goodbye that says the scratch database is
gone.

Tried and dropped: the demo as a tuple of (scene, sentence) pairs inside ``live.py``, which
could not be read or changed by someone who knows only the script format.
"""

from __future__ import annotations

import tempfile
from pathlib import Path
from typing import Any

from kille_voice.agent import Agent
from kille_voice.dialogue.script import ScriptLine, parse_script
from kille_voice.errors import KilleError
from kille_voice.knowledge.store import KnowledgeStore
from kille_voice.live.camera import publish_view, smoothed_recognitions
from kille_voice.live.inputs import Heard
from kille_voice.messages import DialogueAct, SystemTurn
from kille_voice.perception.pipeline import Perceiver
from kille_voice.sources.synthetic import SceneObject, render_scene

# Learn two objects, recognise one, teach a relation, ask, list, leave.
DEMO_SCRIPT = """\
# kille-voice demo: rendered scenes, one turn after each
show book@0,0,850
say this is a book
show cup@0,30,820
say this is a cup
show book@40,0,870/12
say what is this
show cup@-170,30,840 book@150,0,860
say the cup is to the left of the book
show cup@-150,30,800/10 book@170,0,880/-8
say where are these
say what do you know
"""
DEMO_GOODBYE = ("That was the demo. It used a scratch database, now deleted, so I keep nothing "
                "of it: run kille-voice run in a terminal to teach me for real. Goodbye!")


def demo_lines(text: str = DEMO_SCRIPT) -> list[ScriptLine]:
    """The demo's script lines; a ``hear`` line is refused (the demo has no recordings)."""
    lines = list(parse_script(text.splitlines(), "<demo>"))
    for line in lines:
        if line.command == "hear":
            raise KilleError(f"{line.where}: the demo script has no recordings to hear.")
        if line.command == "show":
            scene_objects(line)          # a bad object is found before the demo starts
    return lines


def scene_objects(line: ScriptLine) -> list[SceneObject]:
    """The rendered objects of a demo ``show`` line (``NAME@X,Y,Z[/YAW]`` each)."""
    objects = []
    for token in line.argument.split():
        name, at, place = token.partition("@")
        position, _, yaw = place.partition("/")
        try:
            xyz = tuple(float(v) for v in position.split(","))
            yaw_deg = float(yaw) if yaw else 0.0
        except ValueError:
            xyz = ()
        if not name or not at or len(xyz) != 3:
            raise KilleError(f"{line.where}: {token!r} is not NAME@X,Y,Z or NAME@X,Y,Z/YAW.")
        try:
            objects.append(SceneObject(name, position_mm=xyz, yaw_deg=yaw_deg))
        except ValueError as exc:           # e.g. nan, or an object the renderer lacks
            raise KilleError(f"{line.where}: {token!r}: {exc}.") from None
    return objects


def render(objects: list[SceneObject], seed: int = 0) -> Any:
    return render_scene(objects, seed=seed)


def play_demo(session, script: str = DEMO_SCRIPT) -> int:
    """Play ``script`` through ``session`` (a ``LiveSession``) on a scratch database; 0.

    Each ``show`` renders its scene and gives it to the agent as the camera would; each
    ``say`` is one turn through ``session.handle``, as typed text is.
    """
    lines = demo_lines(script)
    greeted = session.agent is not None
    if session.camera is not None:
        session.camera.stop()               # the demo shows its own rendered scenes
    with tempfile.TemporaryDirectory(prefix="kille-demo-") as scratch, \
            KnowledgeStore(Path(scratch) / "demo.sqlite3") as store, \
            Agent(store, engine_kind=None, events=session.hub,
                  stages=session.stages) as agent:
        session.agent = agent
        session.status(camera="synthetic (demo)", database="scratch (demo)",
                       listening="demo script", engine="none")
        perceiver = Perceiver()
        session.publish_knowledge(force=True)
        if not greeted:
            session.reply(agent.greet())
        step = 0
        for line in lines:
            if session.stop.is_set():
                break
            if line.command == "show":
                view = perceiver.perceive(render(scene_objects(line), seed=step))
                turns = agent.set_view(view)
                publish_view(session.hub, view, smoothed_recognitions(agent, view))
                if turns:
                    session.reply(turns)
                continue
            session.handle(Heard("text", text=line.argument, source="demo"))
            step += 1
            if agent.finished:
                break
        else:
            # Not the agent's "bye" ("I will remember what you taught me"): the demo's
            # database is a scratch one, deleted now.
            session.reply([SystemTurn(DialogueAct.GOODBYE, DEMO_GOODBYE)])
    return 0
