"""The guess for a side never shown (issue 14.1, the backs): a view no instance matches, with
the size, shape and colours of one taught object's stored view, is said as a guess ("I'm not
sure; perhaps it is the cereal box, from a side I haven't seen").

Frames come from the studio renderer (sources/studio.py) and go through the real perception
(depth segmentation, SIFT) and the agent's dialogue; the store is a real SQLite file, and
what a lesson or "correct" changes is checked on it.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from kille_voice.agent import Agent
from kille_voice.dialogue.replies import phrase
from kille_voice.eval.objects import NeverTaught, RecogniserResult, ScoreMatrix
from kille_voice.knowledge.store import KnowledgeStore
from kille_voice.messages import DialogueAct as Act
from kille_voice.messages import Recognition
from kille_voice.perception.describe import (HUE_BINS, SATURATION_BINS, Appearance,
                                             BackGuesser, BackGuessSettings, Description,
                                             appearance, dominant_hue_shares)
from kille_voice.perception.pipeline import Perceiver
from kille_voice.sources import studio

TURN_YAWS = (-60, -40, -20, 0, 20, 40, 60)      # one presentation, as the rotation protocol's
NAME = "cereal box"
GUESS = phrase("back_guess", name=NAME)


@pytest.fixture(scope="module")
def frames():
    """A cereal box turned -60..+60 degrees (swaying sideways as in a hand), the same box
    turned round (180 degrees), and a never-taught box of its kind's size and shape painted
    in another colour family (blue, where cereal boxes are orange-yellow), also turned."""
    room = studio.Room.build(0)

    def render(obj, yaw, seed, dx=0.0):
        return studio.render_scene([studio.place(obj, yaw, dx_mm=dx)], room, seed=seed)
    box = studio.make_object(NAME, 0)
    shape, size, parts = studio.KINDS[NAME].builder(studio._rng("another box", 1),
                                                   studio.Family(hue=(100, 120)))
    blue = studio.StudioObject("blue box", NAME, shape, tuple(map(float, size)), parts, "blue")
    turn = [render(box, yaw, i, 10 * math.sin(math.pi * i / (len(TURN_YAWS) - 1)))
            for i, yaw in enumerate(TURN_YAWS)]
    back = [render(box, 180, 280), render(box, 180, 281)]
    other = [render(blue, 180, 380), render(blue, 180, 381)]
    return turn, back, other


@pytest.fixture
def agent(tmp_path):
    with KnowledgeStore(tmp_path / "k.sqlite3") as store, Agent(store) as a:
        yield a


def taught(agent, frames):
    turn, _, _ = frames
    agent.show(turn)
    [lesson] = agent.handle_text(f"this is a {NAME}")
    assert lesson.act is Act.LEARNED
    return agent.store.samples(NAME)


def test_each_learned_view_keeps_its_own_appearance_as_json(agent, frames, tmp_path):
    samples = taught(agent, frames)
    assert len(samples) >= 2
    kept = [Appearance.from_dict(s.view.get("appearance")) for s in samples]
    assert all(a is not None for a in kept)
    for a, s in zip(kept, samples):
        assert a.description.shape == "box"
        assert 0.6 * 242 < a.description.height_mm < 1.05 * 262   # the box is 218-267 mm high
        assert s.view["appearance"]["hue_saturation_bins"] == [HUE_BINS, SATURATION_BINS]
        assert len(a.hue_saturation) == HUE_BINS * SATURATION_BINS and a.hue_saturation.sum() > 0
        assert "appearances" not in s.view                  # split, one to each view
    # each view its own (the presentation turned the box, so the widths differ)
    assert len({round(a.description.width_mm, 3) for a in kept}) == len(kept)
    # read back from the file by another connection, as the agent's next session would
    with KnowledgeStore(tmp_path / "k.sqlite3") as again:
        reread = [Appearance.from_dict(s.view["appearance"]) for s in again.samples(NAME)]
    assert [r.to_dict() for r in reread] == [a.to_dict() for a in kept]


def test_the_turned_box_gets_the_guess_and_correct_stores_its_back(agent, frames):
    _, back, _ = frames
    before = [s.id for s in taught(agent, frames)]
    agent.show(back)
    [guess] = agent.handle_text("what is this")
    assert (guess.act, guess.reply, guess.text) == (Act.UNKNOWN, "back_guess", GUESS)
    [recognition] = agent.policy.recognize_presented(agent.presentation.views[-1],
                                                     agent.presentation.views)
    # what the live page labels it with: no instance, the guess in a field of its own
    assert recognition.name is None and recognition.verdict == "unknown"
    assert recognition.back_guess == NAME
    assert agent.store.sample_ids() == before                                # asking stores nothing

    [confirmed] = agent.handle_text("correct")
    assert confirmed.act is Act.REINFORCED
    samples = agent.store.samples(NAME)
    assert [s.id for s in samples][:len(before)] == before and len(samples) == len(before) + 1
    stored = samples[-1].view
    assert stored["how"] == "reinforced"
    assert Appearance.from_dict(stored["appearance"]).description.shape == "box"
    # The back is now a stored view: the same view is recognised as the instance, and an
    # instance match is said as one, not as a guess.
    [again] = agent.handle_text("what is this")
    assert again.act in (Act.RECOGNIZED, Act.ASK_MORE_SAMPLES)
    assert again.objects[0].name == NAME and again.reply != "back_guess"


def test_no_after_the_guess_stores_nothing(agent, frames):
    _, back, _ = frames
    before = [s.id for s in taught(agent, frames)]
    agent.show(back)
    assert agent.handle_text("what is this")[0].reply == "back_guess"
    [answer] = agent.handle_text("no")
    assert answer.act is Act.ASK_NAME
    assert agent.store.sample_ids() == before
    assert [o.name for o in agent.store.objects()] == [NAME]


def test_a_never_taught_box_of_another_colour_gets_no_guess(agent, frames):
    _, _, other = frames
    samples = taught(agent, frames)
    agent.show(other)
    [reply] = agent.handle_text("what is this")
    assert reply.act is Act.UNKNOWN and reply.reply != "back_guess"
    assert NAME in reply.text                        # the kind's hedge: "looks like a cereal box"
    # It is the colour that refuses it: by size and shape alone it would be guessed.
    view = Perceiver().perceive(other[-1])
    index = view.focus()
    seen = appearance(view.frame, view.regions[index], view.features[index])
    stored = [(s.name, Appearance.from_dict(s.view["appearance"])) for s in samples]
    assert BackGuesser(stored).guess(seen) is None
    by_size_and_shape = BackGuessSettings(min_colour_overlap=0.0, min_dominant_share=0.0)
    assert BackGuesser(stored, by_size_and_shape).guess(seen) == NAME


def test_views_stored_without_an_appearance_take_no_part(frames, tmp_path):
    """An older store's samples (view metadata without "appearance") are read as before
    and simply give no guess: the turned box gets the kind's hedge."""
    turn, back, _ = frames
    path = tmp_path / "old.sqlite3"
    with KnowledgeStore(path) as store, Agent(store) as agent:
        agent.show(turn)
        agent.handle_text(f"this is a {NAME}")
        old = [(s.features, {k: v for k, v in s.view.items() if k != "appearance"})
               for s in store.samples(NAME)]
    with KnowledgeStore(tmp_path / "older.sqlite3") as store, Agent(store) as agent:
        store.learn_many(NAME, [f for f, _ in old], [v for _, v in old])
        agent.show(back)
        [reply] = agent.handle_text("what is this")
        assert reply.act is Act.UNKNOWN and reply.reply != "back_guess"


def _appearance(width, height, shape="box", hue_bin=0, depth=30.0) -> Appearance:
    counts = np.zeros(HUE_BINS * SATURATION_BINS, np.int64)
    counts[hue_bin] = 100
    return Appearance(Description(width, height, depth, shape), counts)


def test_the_rule_nearest_stored_view_of_the_same_shape_and_colours():
    stored = [("book", _appearance(150, 220)), ("box", _appearance(160, 230)),
              ("tin", _appearance(150, 220, "cylinder")), ("red", _appearance(150, 220, hue_bin=8))]
    guesser = BackGuesser(stored)
    assert guesser.guess(_appearance(152, 221)) == "book"
    assert guesser.guess(_appearance(158, 229)) == "box"
    assert guesser.guess(_appearance(150, 220, "cylinder")) == "tin"
    assert guesser.guess(_appearance(150, 220, hue_bin=8)) == "red"
    assert guesser.guess(_appearance(150, 220, hue_bin=40)) is None     # no colour shared
    assert guesser.guess(_appearance(250, 220)) is None                 # too wide
    assert guesser.guess(None) is None and BackGuesser().guess(_appearance(150, 220)) is None
    for bad in ({"max_distance": 0}, {"width_weight": -1}, {"min_colour_overlap": 1.5},
                {"min_dominant_share": -0.1}, {"min_dominant_share": 1.5}):
        with pytest.raises(ValueError):
            BackGuessSettings(**bad)


def _painted(shares: dict[tuple[int, int], int], width=150, height=220) -> Appearance:
    """A box of the given size whose pixels fall in (hue bin, saturation bin): count."""
    counts = np.zeros(HUE_BINS * SATURATION_BINS, np.int64)
    for (hue, saturation), n in shares.items():
        counts[hue * SATURATION_BINS + saturation] = n
    return Appearance(Description(width, height, 30.0, "box"), counts)


ORANGE, PURPLE, GREEN = 1, 13, 6            # hue bins (OpenCV hue // 10)


def test_dominant_hue_shares_both_ways_give_or_take_one_bin():
    def shares(a: Appearance) -> np.ndarray:
        return a.shares()

    cereal = _painted({(ORANGE, 3): 60, (PURPLE, 3): 40})
    # the view's main hue (purple) is 40% of the stored view, the stored view's (orange) 0%
    # of the view: the smaller counts
    book = _painted({(PURPLE, 2): 60, (GREEN, 3): 40})
    assert dominant_hue_shares(shares(book), shares(cereal)[None, :]) == pytest.approx([0.0])
    # one bin either side counts as the same hue, and saturation does not matter
    shaded = _painted({(ORANGE + 1, 0): 50, (PURPLE - 1, 1): 50})
    assert dominant_hue_shares(shares(shaded), shares(cereal)[None, :]) == pytest.approx([0.5])
    # red wraps round: bin 17 is next to bin 0
    assert dominant_hue_shares(shares(_painted({(17, 3): 1})),
                               np.stack([shares(_painted({(0, 3): 1})),
                                         shares(_painted({(2, 3): 1}))])) == pytest.approx([1, 0])


def test_a_stranger_sharing_only_a_second_colour_gets_no_guess_and_a_back_does():
    """What the dominant test was added for (the tuning sets' never-taught guesses): a purple
    book of a cereal box's size overlaps the box's purple panel (0.4, over the overlap
    threshold) but not its main colour; the box's own back, orange with a white patch, does."""
    stored = [("cereal box", _painted({(ORANGE, 3): 60, (PURPLE, 3): 40}))]
    book = _painted({(PURPLE, 3): 60, (GREEN, 3): 40}, width=152)
    back = _painted({(ORANGE, 3): 70, (GREEN, 0): 30}, width=148)
    guesser = BackGuesser(stored)
    assert guesser.guess(book) is None
    assert guesser.guess(back) == "cereal box"
    # by size, shape and the overlap alone (the colour form before) the book was guessed
    by_overlap = BackGuesser(stored, BackGuessSettings(min_dominant_share=0.0))
    assert by_overlap.guess(book) == "cereal box" and by_overlap.guess(back) == "cereal box"


def test_appearance_json_round_trip_and_damaged_entries():
    a = _appearance(150.123456789, 220.5, depth=31.25)
    again = Appearance.from_dict(a.to_dict())
    assert again.to_dict() == a.to_dict()
    assert again.description.width_mm == 150.123456789          # not rounded
    good = a.to_dict()
    for damaged in (None, [], {}, {**good, "shape": "blob"}, {**good, "size_mm": [1, 2]},
                    {**good, "size_mm": [1, "x", 3]}, {**good, "hue_saturation": [0] * 72},
                    {**good, "hue_saturation": [1.5] * 72}, {**good, "hue_saturation_bins": [9, 4]},
                    {**good, "hue_saturation": [-1] + [1] * 71}):
        assert Appearance.from_dict(damaged) is None


def test_recognition_message_carries_the_guess_apart_from_the_name():
    r = Recognition(ranked=(), verdict="unknown", looks_like="cup", back_guess="book")
    assert r.name is None
    assert Recognition.from_dict(r.to_dict()) == r
    older = {k: v for k, v in r.to_dict().items() if k != "back_guess"}
    assert Recognition.from_dict(older).back_guess is None


def test_eval_counts_a_right_guess_at_the_backs_and_a_never_taught_guess_as_a_name():
    shown = ("book", "cup", "mug")
    matrix = ScoreMatrix.from_rows([(n, {}) for n in shown], shown)
    result = RecogniserResult("kille-voice", {"yaw180": matrix}, 3,
                              answers={"yaw180": ("book", None, None)},
                              hedges={"yaw180": (None, "cup", "cup")},
                              back_guesses={"yaw180": (None, "cup", "book")})
    assert result.answered_correctly(["yaw180"]) == pytest.approx(1 / 3)
    assert result.back_guessed_correctly(["yaw180"]) == pytest.approx(2 / 3)
    assert result.back_guessed(["yaw180"]) == (2, 1)
    # what is said: the name, else the guess, else the hedge (mug: the wrong guess)
    assert result.said_correctly(["yaw180"]) == pytest.approx(2 / 3)
    never = NeverTaught(8, (("ball", "yaw000", "mug"),), (("ball", "yaw180", "mug"),))
    counted = never.to_dict()
    assert (counted["named"], counted["back_guessed"], counted["named_or_back_guessed"]) == (1, 1, 2)


def test_the_command_line_lesson_keeps_each_views_appearance(frames, tmp_path, capsys):
    from kille_voice.cli import main
    from kille_voice.frames import write_frame

    turn, _, _ = frames
    for i, frame in enumerate(turn):
        write_frame(frame, tmp_path / "turn" / f"frame{i:02d}")
    db = tmp_path / "cli.sqlite3"
    assert main(["learn", NAME, str(tmp_path / "turn"), "--db", str(db)]) == 0
    capsys.readouterr()
    with KnowledgeStore(db) as store:
        samples = store.samples(NAME)
    kept = [Appearance.from_dict(s.view.get("appearance")) for s in samples]
    assert len(kept) >= 2 and all(a is not None and a.description.shape == "box" for a in kept)
    assert len({round(a.description.width_mm, 3) for a in kept}) == len(kept)
