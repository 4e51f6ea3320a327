""""What is this" with several objects in view, one of them a taught object seen from a side
never shown: its part of the answer is the back guess, said as one (issue 14.1), as it is
for the object alone. Studio frames (sources/studio.py) through the real perception, matcher
and store.
"""

from __future__ import annotations

import math

from kille_voice.agent import Agent
from kille_voice.knowledge.store import KnowledgeStore
from kille_voice.messages import DialogueAct as Act
from kille_voice.sources import studio

TURN_YAWS = (-60, -40, -20, 0, 20, 40, 60)


def test_a_turned_object_beside_a_known_one_gets_the_guess_in_the_scene_answer(tmp_path):
    room = studio.Room.build(0)
    box, mug = studio.make_object("cereal box", 0), studio.make_object("mug", 0)

    def presentation(obj, seed):
        return [studio.render_scene([studio.place(obj, yaw, dx_mm=10 * math.sin(
                    math.pi * i / (len(TURN_YAWS) - 1)))], room, seed=seed + i)
                for i, yaw in enumerate(TURN_YAWS)]

    with KnowledgeStore(tmp_path / "k.sqlite3") as store, Agent(store) as agent:
        for obj, seed in ((box, 0), (mug, 100)):
            agent.show(presentation(obj, seed))
            [lesson] = agent.handle_text(f"this is a {obj.kind}")
            assert lesson.act is Act.LEARNED
        before = store.sample_ids()
        # the box turned round on the left, the mug as taught on the right
        scene = studio.render_scene([studio.place(box, 180, dx_mm=-170),
                                     studio.place(mug, 0, dx_mm=170)], room, seed=500)
        agent.show(scene)
        [answer] = agent.handle_text("what is this")
        assert answer.text.startswith(
            "The left one may be the cereal box, from a side I haven't seen")
        assert "the right one is a mug" in answer.text
        assert store.sample_ids() == before                    # answering stores nothing
