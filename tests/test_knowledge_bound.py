"""The bound on names the speech recogniser listens for (issue 16.5), and no bound on what is
known (issue 14: 1,000 objects): every taught name is one more alternative PocketSphinx
searches, so the recogniser's grammar holds only the most recently taught
``MAX_TAUGHT_NAMES`` of them; the store keeps them all, and the others are still recognised
by sight and understood when typed.

Real SQLite stores throughout; the bound is set low with ``most``, the parameter of the one
function that chooses (``names_to_listen_for``, through ``Grammar.with_taught_names``). The
shipped value and its measurement are in language/grammar.py.
"""

from __future__ import annotations

import gzip
import json
from itertools import product

import numpy as np
import pytest

from kille_voice.agent import Agent
from kille_voice.cli import main
from kille_voice.dialogue.replies import phrase
from kille_voice.knowledge.bundle import export_bundle, import_bundle
from kille_voice.knowledge.store import KnowledgeStore
from kille_voice.language.grammar import MAX_TAUGHT_NAMES, Grammar, names_to_listen_for
from kille_voice.messages import DialogueAct as Act, Features
from kille_voice.perception.pipeline import Perceiver
from test_dialogue_scenes import scene_frame

# Names that are not in grammars/objects.txt (those are heard anyway and take no place).
TAUGHT = ("kettle", "mug", "lamp", "vase", "teapot", "spoon")


def make_features(seed: int, n: int = 12) -> Features:
    rng = np.random.default_rng(seed)
    return Features(rng.uniform(0, 640, (n, 2)).astype(np.float32),
                    rng.normal(0, 100, (n, 3)).astype(np.float32),
                    rng.uniform(0, 255, (n, 128)).astype(np.float32))


def teach_in_order(store: KnowledgeStore, names) -> None:
    """One lesson per name, oldest first."""
    for i, name in enumerate(names):
        store.learn(name, make_features(i))


def filler_names(count: int) -> list[str]:
    """``count`` distinct grammar words no grammar file has ("zorbaa", "zorbab", ...)."""
    letters = "abcdefghijklmnopqrstuvwxyz"
    return [f"zorb{a}{b}" for a, b in product(letters, letters)][:count]


@pytest.fixture(scope="module")
def base():
    return Grammar.load()


def test_the_store_keeps_every_name_and_the_grammar_the_newest(tmp_path, base):
    with KnowledgeStore(tmp_path / "k.sqlite3") as store:
        teach_in_order(store, TAUGHT)
        assert sorted(o.name for o in store.objects()) == sorted(TAUGHT)
        assert store.names_newest_first() == list(reversed(TAUGHT))
        grammar = base.with_taught_names(store.names_newest_first(), most=3)
        taught_in_grammar = [n for n in grammar.objects if n not in base.objects]
        assert taught_in_grammar == ["spoon", "teapot", "vase"]      # sorted, the 3 newest
        assert "spoon" in grammar.objects and "kettle" not in grammar.objects
        assert len(grammar.objects) == len(base.objects) + 3
        # A new view of the oldest name makes it the newest: heard again, "mug" drops out.
        store.learn("kettle", make_features(99))
        chosen = names_to_listen_for(store.names_newest_first(), base.objects, most=3)
        assert chosen.heard == ("kettle", "spoon", "teapot")
        assert chosen.unheard == ("vase", "lamp", "mug")
        assert sorted(o.name for o in store.objects()) == sorted(TAUGHT)


def test_the_grammars_own_names_and_unusable_names_take_no_place(base):
    assert {"book", "gnome"} <= set(base.objects)
    chosen = names_to_listen_for(["book", "Kettle", "a|b", "kettle", "gnome", "mug", "lamp"],
                                 base.objects, most=2)
    assert chosen == (("kettle", "mug"), ("lamp",))
    grammar = base.with_taught_names(["book", "kettle", "gnome", "mug", "lamp"], most=2)
    assert {"book", "gnome", "kettle", "mug"} <= set(grammar.objects)
    assert "lamp" not in grammar.objects
    assert names_to_listen_for(["kettle"], most=0) == ((), ("kettle",))


@pytest.mark.parametrize("bad", [-1, 2.5, True, "3", None])
def test_the_bound_is_validated(base, bad):
    with pytest.raises(ValueError, match="most must be a whole number"):
        names_to_listen_for(["kettle"], most=bad)


def test_an_import_of_more_names_than_the_bound_changes_the_store_as_usual(tmp_path, base):
    bundle = tmp_path / "five.kvk"
    with KnowledgeStore(tmp_path / "source.sqlite3") as source:
        teach_in_order(source, TAUGHT[:5])
        export_bundle(source, bundle)
    with KnowledgeStore(tmp_path / "k.sqlite3") as store:
        store.learn("spoon", make_features(50))
        result = import_bundle(store, bundle)
        assert result["samples"] == 5
        assert sorted(o.name for o in store.objects()) == sorted(TAUGHT)
        assert store.counts()["samples"] == 6
        assert [e["kind"] for e in store.history()].count("imported") == 1
        # The imported views are the newest: the grammar holds three of them, not "spoon".
        chosen = names_to_listen_for(store.names_newest_first(), base.objects, most=3)
        assert len(chosen.heard) == 3 and "spoon" in chosen.unheard


def names_bundle(path, names):
    """A valid bundle of objects without samples (names only)."""
    document = {"format": "kille-voice-knowledge", "version": 1,
                "objects": [{"name": name, "samples": []} for name in names]}
    path.write_bytes(gzip.compress(json.dumps(document).encode()))
    return path


def test_the_command_line_imports_more_names_than_the_recogniser_listens_for(tmp_path, capsys):
    db = tmp_path / "fresh.sqlite3"
    names = filler_names(MAX_TAUGHT_NAMES + 1)
    assert main(["knowledge", "import", str(names_bundle(tmp_path / "many.kvk", names)),
                 "--db", str(db)]) == 0
    capsys.readouterr()
    with KnowledgeStore(db) as store:
        assert sorted(o.name for o in store.objects(include_empty=True)) == names


@pytest.fixture(scope="module")
def views():
    perceiver = Perceiver()
    return {name: perceiver.perceive(scene_frame(name)) for name in ("kettle", "cup")}


def test_a_lesson_past_the_bound_is_heard_and_the_agent_says_once_what_it_left_out(
        tmp_path, views):
    fillers = filler_names(MAX_TAUGHT_NAMES)
    with KnowledgeStore(tmp_path / "k.sqlite3") as store:
        store.add_many([(name, make_features(i), {}, 0.0) for i, name in enumerate(fillers)],
                       [])
        with Agent(store) as agent:
            assert set(fillers) <= set(agent.grammar().objects)   # at the bound: all heard
            agent.set_view(views["kettle"])
            turn = agent.handle_text("this is a kettle")[0]
            assert turn.act is Act.LEARNED
            assert turn.text == f"{phrase('learned', name='kettle')} {phrase('names_left_out')}"
            assert turn.text == ("Ok, I learned kettle. I know more names than I can listen "
                                 "for now; the ones I haven't been taught for longest I'll "
                                 "understand only when typed.")
            assert turn.reply == "names_left_out"
            assert "kettle" in store and len(store.objects()) == MAX_TAUGHT_NAMES + 1
            heard = agent.grammar().objects
            assert "kettle" in heard and fillers[0] not in heard and fillers[1] in heard
            # Once a session: the next name pushed out is not announced again.
            agent.set_view(views["cup"])
            second = agent.handle_text("this is a mug")[0]
            assert second.act is Act.LEARNED and phrase("names_left_out") not in second.text
            assert "mug" in agent.grammar().objects and fillers[1] not in agent.grammar().objects
            assert len(store.objects()) == MAX_TAUGHT_NAMES + 2


def test_a_name_outside_the_grammar_is_still_understood_when_typed(tmp_path):
    fillers = filler_names(MAX_TAUGHT_NAMES + 2)
    with KnowledgeStore(tmp_path / "k.sqlite3") as store:
        store.add_many([(name, make_features(i), {}, 0.0) for i, name in enumerate(fillers)],
                       [])
        with Agent(store) as agent:
            oldest = fillers[0]
            assert oldest not in agent.grammar().objects
            known = agent.handle_text("what do you know")[0]
            assert known.act is Act.KNOWLEDGE and oldest in known.text
            turn = agent.handle_text(f"forget the {oldest}")[0]
            assert turn.act is Act.FORGOT and oldest in turn.text
            assert oldest not in store
            assert len(store.objects()) == MAX_TAUGHT_NAMES + 1
            # Forgetting pushes no name out, so nothing is announced; the next oldest is
            # still left out (two past the bound, one forgotten).
            assert phrase("names_left_out") not in turn.text
            assert fillers[1] not in agent.grammar().objects


def test_knowledge_list_says_which_names_are_understood_only_when_typed(tmp_path, capsys):
    """The listing marks the taught names the recogniser leaves out (the oldest past the
    shipped bound), so a tutor can see why "where is the zorbaa" is not heard."""
    db = tmp_path / "k.sqlite3"
    fillers = filler_names(MAX_TAUGHT_NAMES + 2)
    with KnowledgeStore(db) as store:
        store.add_many([(name, make_features(i), {}, float(i)) for i, name in enumerate(fillers)],
                       [])
        store.learn("book", make_features(999))
        left_out = set(names_to_listen_for(store.names_newest_first(),
                                           Grammar.load().objects).unheard)
    assert len(left_out) == 2
    assert main(["knowledge", "list", "--json", "--db", str(db)]) == 0
    listed = {o["name"]: o["heard_by_voice"] for o in json.loads(capsys.readouterr().out)["objects"]}
    assert {name for name, heard in listed.items() if not heard} == left_out
    assert listed["book"] is True        # objects.txt's names take no place and are heard
    assert main(["knowledge", "list", "--db", str(db)]) == 0
    lines = capsys.readouterr().out.splitlines()
    marked = [line.split(":")[0].strip() for line in lines if "typed, not spoken" in line]
    assert set(marked) == left_out
