"""AgentSettings: one tree of stage settings from defaults, a TOML file and --set."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

from kille_voice.dialogue.settings import DialogueSettings
from kille_voice.errors import KilleError
from kille_voice.perception.match import MatcherSettings
from kille_voice.settings import AgentSettings, load_settings, show


def run_cli(*args, env=None):
    return subprocess.run([sys.executable, "-m", "kille_voice.cli", *args], capture_output=True,
                          text=True, timeout=120, env=env)


def test_without_a_file_every_value_is_the_stage_default(tmp_path, monkeypatch):
    monkeypatch.setenv("KILLE_CONFIG", str(tmp_path / "absent.toml"))
    settings, sources = load_settings()
    assert settings == AgentSettings()
    assert settings.matcher == MatcherSettings() and settings.dialogue == DialogueSettings()
    assert set(sources.values()) == {"default"}


def test_a_file_and_a_set_change_exactly_the_values_they_name(tmp_path):
    config = tmp_path / "config.toml"
    config.write_text("[matcher]\nunknown_below = 0.05\n\n[dialogue]\nconfirm_below = 0.4\n"
                      "initiative_every = 5\n")
    settings, sources = load_settings(config, ["dialogue.initiative_every=2",
                                               "sphinx.voicing_gate=false"])
    assert settings.matcher.unknown_below == 0.05
    assert settings.dialogue.confirm_below == 0.4
    assert settings.dialogue.initiative_every == 2          # --set wins over the file
    assert settings.sphinx.voicing_gate is False
    assert settings.matcher.ratio == MatcherSettings().ratio
    assert sources["matcher.unknown_below"] == str(config)
    assert sources["dialogue.initiative_every"] == "--set"
    assert sources["matcher.ratio"] == "default"
    lines = show(settings, sources)
    assert "[matcher]" in lines
    assert f"unknown_below = 0.05    # {config}" in lines
    assert "initiative_every = 2    # --set" in lines


@pytest.mark.parametrize("text, words", [
    ("[nosuch]\nx = 1\n", "no stage 'nosuch'"),
    ("[matcher]\nnosuch = 1\n", "no setting 'nosuch'"),
    ("[matcher]\nunknown_below = \"high\"\n", "takes a number"),
    ("[dialogue]\ninitiative_every = 1.5\n", "takes a whole number"),
    ("[matcher\n", "config.toml"),
    ("matcher = 3\n", "must be a table"),
])
def test_a_bad_file_is_one_sentence_naming_the_file(tmp_path, text, words):
    config = tmp_path / "config.toml"
    config.write_text(text)
    with pytest.raises(KilleError, match=words) as caught:
        load_settings(config)
    assert str(config) in str(caught.value)


@pytest.mark.parametrize("override, words", [
    ("dialogue.confirm_below", "stage.key=value"),
    ("confirm_below=0.3", "stage.key=value"),
    ("dialogue.initiative_every=often", "takes a whole number"),
    ("sphinx.voicing_gate=maybe", "takes true or false"),
])
def test_a_bad_set_is_one_sentence(override, words):
    with pytest.raises(KilleError, match=words):
        load_settings(None, [override])


def test_the_stages_own_validation_still_applies(tmp_path):
    with pytest.raises(KilleError, match=r"--set: \[endpointer\] frame_ms must be between"):
        load_settings(None, ["endpointer.frame_ms=5"])


def test_a_named_file_that_does_not_exist_is_refused(tmp_path):
    with pytest.raises(KilleError, match="cannot be read"):
        load_settings(tmp_path / "missing.toml")


def test_config_show_prints_the_tree_with_sources(tmp_path):
    config = tmp_path / "k.toml"
    config.write_text("[views]\nmax_views = 6\n")
    done = run_cli("config", "show", "--config", str(config), "--set", "segment.jump_mm=40",
                   "--json")
    assert done.returncode == 0, done.stderr
    tree = json.loads(done.stdout)
    assert tree["views"]["max_views"] == {"value": 6, "source": str(config)}
    assert tree["segment"]["jump_mm"] == {"value": 40.0, "source": "--set"}
    assert tree["matcher"]["unknown_below"]["source"] == "default"
    bad = run_cli("config", "show", "--set", "views.max_views=lots")
    assert bad.returncode == 2 and "takes a whole number" in bad.stderr
    assert "Traceback" not in bad.stderr


def test_nested_settings_are_reached_with_a_dotted_key(tmp_path):
    config = tmp_path / "config.toml"
    config.write_text("[matcher.describe]\nmax_distance = 0.3\n")
    settings, sources = load_settings(config, ["matcher.describe.max_distance=0.25"])
    assert settings.matcher.describe.max_distance == 0.25
    assert sources["matcher.describe.max_distance"] == "--set"
    assert "describe.max_distance = 0.25    # --set" in show(settings, sources)


def test_run_and_chat_build_their_stages_from_the_tree(tmp_path):
    from kille_voice.agent import Agent
    from kille_voice.knowledge.store import KnowledgeStore

    settings, _ = load_settings(None, ["dialogue.initiative_every=7", "matcher.ratio=0.7",
                                       "parser.floor=0.4"])
    with KnowledgeStore(tmp_path / "k.sqlite3") as store:
        agent = Agent(store, engine_kind=None, stages=settings)
        assert agent.policy.settings.initiative_every == 7
        assert agent._get_parser().settings.floor == 0.4
        assert agent.policy._recognizer._factory().settings.ratio == 0.7
    done = run_cli("chat", "--db", str(tmp_path / "c.sqlite3"), "--set", "dialogue.nosuch=1")
    assert done.returncode == 2 and "no setting 'nosuch'" in done.stderr
    assert not (tmp_path / "c.sqlite3").exists()


def test_push_to_talk_opens_pocketsphinx_with_its_phone_loop_in_turn(tmp_path):
    # bench live: the loop beside the grammar pass made push-to-talk's reply later (both
    # cores busy as the key goes up), so push-to-talk opens the engine with it in turn; a
    # tutor's other settings stay, and voice activity keeps the defaults (and the factory's
    # own choice of an adapted model).
    from kille_voice.asr.factory import open_engine

    defaults = AgentSettings()
    assert defaults.sphinx.parallel_phone_loop
    assert defaults.engine_options("sphinx") == {}
    (ptt,) = defaults.engine_options("sphinx", push_to_talk=True).values()
    assert not ptt.parallel_phone_loop and ptt.topn == defaults.sphinx.topn
    tuned, _ = load_settings(None, ["sphinx.topn=4"])
    (mine,) = tuned.engine_options("sphinx", push_to_talk=True).values()
    assert mine.topn == 4 and not mine.parallel_phone_loop
    assert defaults.engine_options("vosk", push_to_talk=True) == {}
    with open_engine("sphinx", **defaults.engine_options("sphinx", push_to_talk=True)) as e:
        assert not e.settings.parallel_phone_loop
