"""The dominant colour of a segmented object, named from its real pixels (issue 14.2).

Synthetic renderer (the colour settings were tuned there): a rendered object's name must be
that of its unlit paint (tests/measure_colour.paint_colour). Studio renderer (not tuned on):
objects whose colour family lies well inside one name, named as the studio names them; the
studio-wide figure is measured by ``python tests/measure_colour.py``.
"""

from __future__ import annotations

import numpy as np
import pytest

from kille_voice.agent import Agent
from kille_voice.dialogue.replies import phrase, thing, with_article
from kille_voice.knowledge.store import KnowledgeStore
from kille_voice.messages import DialogueAct as Act
from kille_voice.perception.describe import (COLOUR_NAMES, Description, DescribeSettings,
                                             colour_names, combine, describe_region,
                                             dominant_colour, region_colour)
from kille_voice.perception.pipeline import Perceiver
from kille_voice.perception.segment import segment
from kille_voice.sources import studio
from kille_voice.sources.synthetic import SceneObject, SyntheticSource, render_scene
from measure_colour import SYNTHETIC_NAMES, paint_colour


@pytest.mark.parametrize("bgr,name", [
    ((0, 0, 230), "red"), ((0, 120, 255), "orange"), ((0, 230, 230), "yellow"),
    ((0, 200, 0), "green"), ((220, 220, 0), "cyan"), ((230, 0, 0), "blue"),
    ((200, 0, 120), "purple"), ((180, 60, 255), "pink"), ((20, 20, 20), "black"),
    ((0, 0, 35), "black"), ((128, 128, 128), "grey"), ((240, 240, 240), "white"),
])
def test_pure_colours_get_their_names(bgr, name):
    assert COLOUR_NAMES[int(colour_names(np.uint8([bgr]))[0])] == name


def test_the_commonest_name_wins_not_the_mean_colour():
    # a red label with white lettering: its mean colour is pink, its colour red
    label = np.uint8([[0, 0, 220]] * 60 + [[250, 250, 250]] * 40)
    assert dominant_colour(label) == "red"
    # red's hue wraps round: hues 2 and 178 are both red (their mean, 90, is cyan)
    wrap = np.uint8([[10, 0, 230]] * 50 + [[0, 10, 230]] * 50)
    assert dominant_colour(wrap) == "red"
    assert dominant_colour(np.zeros((0, 3), np.uint8)) is None


def test_settings_are_checked():
    with pytest.raises(ValueError):
        DescribeSettings(grey_below=300)
    with pytest.raises(ValueError):
        DescribeSettings(colour_erode_px=-1)


@pytest.fixture(scope="module")
def synthetic_views():
    views = {}
    for i, name in enumerate(SYNTHETIC_NAMES[:12]):
        obj = SceneObject(name, (30.0 * (i % 3 - 1), 0.0, 840.0))
        views[name] = (obj, render_scene([obj], seed=100 + i))
    return views


def test_rendered_objects_are_named_as_their_paint(synthetic_views):
    truths = {}
    for name, (obj, frame) in synthetic_views.items():
        [region] = segment(frame)
        truths[name] = paint_colour(obj)
        assert region_colour(frame, region.mask) == truths[name], name
    # several colours among them, so a constant answer cannot pass
    assert len(set(truths.values())) >= 4, truths


def test_describe_region_and_combine_carry_the_colour_name(synthetic_views):
    obj, frame = synthetic_views["book"]
    view = Perceiver().perceive(frame)
    described = describe_region(frame, view.regions[0], view.features[0].points_mm)
    assert described.colour_name == paint_colour(obj)
    assert described.to_dict()["colour_name"] == described.colour_name
    other = Description(1, 1, 1, "box", None, "white")
    assert combine([described, described, other]).colour_name == described.colour_name
    assert combine([Description(1, 1, 1, "box")]).colour_name is None


@pytest.mark.parametrize("kind", ["mug", "soup can"])
def test_studio_objects_of_a_clear_colour_family_are_named_as_the_studio_names_them(kind):
    """Studio frames, not tuned on: the mug's family (hue 100-120) is blue and the soup
    can's (170-182) red under both the studio's naming and ours (chosen from the families'
    definitions). Other families straddle a boundary of one of the two namings, and so do
    other mugs (hue shifted by up to 6 under a warm light: half of the 12 mug views of
    measure_colour are named cyan)."""
    room = studio.Room.build(0)
    obj = studio.make_object(kind, 0)
    for yaw in (0.0, 180.0):
        frame = studio.render_scene([studio.place(obj, yaw)], room, seed=7)
        region = min(segment(frame), key=lambda r: abs(r.centroid_mm[0]))
        assert region_colour(frame, region.mask) == obj.colour, (kind, yaw)


def _asked_about_a_presented_cup(agent, cup: SceneObject):
    """The reply to "what is this" when a cup is shown over three frames after a book was
    taught."""
    agent.look()
    agent.handle_text("this is a book")
    agent.camera.objects = [cup]
    for _ in range(3):
        agent.look()
    [turn] = agent.handle_text("what is this")
    return turn


def test_what_is_this_for_an_unknown_presented_object_says_its_colour_and_shape(tmp_path):
    cup = SceneObject("cup")
    with KnowledgeStore(tmp_path / "k.sqlite3") as store, \
            Agent(store, camera=SyntheticSource(objects=[SceneObject("book")])) as agent:
        turn = _asked_about_a_presented_cup(agent, cup)
        expected_colour = paint_colour(cup)
        assert turn.act is Act.UNKNOWN
        assert turn.text == phrase("unknown_described",
                                   a_thing=with_article(thing(expected_colour, "cylinder")))
        assert turn.reply == "unknown_described"
        assert [o.name for o in store.objects()] == ["book"]   # asking stored nothing


def test_an_unknown_presented_object_of_a_known_kind_gets_colour_and_kind(tmp_path):
    from test_dialogue_confirm import _KindMatcher      # the matcher, with "looks like a cup"

    cup = SceneObject("cup")
    with KnowledgeStore(tmp_path / "k.sqlite3") as store, \
            Agent(store, camera=SyntheticSource(objects=[SceneObject("book")]),
                  matcher=_KindMatcher) as agent:
        turn = _asked_about_a_presented_cup(agent, cup)
        assert (turn.act, turn.reply) == (Act.UNKNOWN, "unknown_coloured_looks_like")
        assert turn.text == phrase("unknown_coloured_looks_like", colour=paint_colour(cup),
                                   a_kind="a cup")
