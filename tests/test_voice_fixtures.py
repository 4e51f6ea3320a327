"""audio_fixtures/voices/ and audio_fixtures/human/: speech from synthesizer families other
than the project's espeak-ng fixtures, and real speakers with their own grammars (issues 12
and 13). The manifests match the files, the expected readings are the grammar's, the new
names are new, and the generator reproduces its files byte for byte."""

from __future__ import annotations

import importlib.util
import json
import sys
import wave
from collections import defaultdict
from pathlib import Path

import numpy as np
import pytest

from kille_voice.language.grammar import Grammar, read_objects
from kille_voice.audio.wavio import is_silent, read_wav

ROOT = Path(__file__).resolve().parent.parent
FIXTURES = ROOT / "audio_fixtures"
VOICES = FIXTURES / "voices"
HUMAN = FIXTURES / "human"
ROWS = json.loads((VOICES / "manifest.json").read_text())
HUMAN_ROWS = json.loads((HUMAN / "manifest.json").read_text())
TESTDATA = Path("/usr/share/pocketsphinx/test/data")


def load_generator():
    spec = importlib.util.spec_from_file_location(
        "make_voice_families", FIXTURES / "make_voice_families.py")
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module        # dataclasses look their module up there
    spec.loader.exec_module(module)
    return module


@pytest.fixture(scope="module")
def grammar():
    return Grammar.load()


def header(path: Path) -> tuple[int, int, int, int]:
    """(rate, channels, bits, frames) as the file's own header says."""
    with wave.open(str(path)) as w:
        return w.getframerate(), w.getnchannels(), 8 * w.getsampwidth(), w.getnframes()


def own_manifest_folders() -> set[Path]:
    """Sub-folders of voices/ that list their clips in a manifest of their own (spelled/)."""
    return {m.parent for m in VOICES.glob("*/manifest.json")}


def test_the_manifest_lists_exactly_the_files_there_are():
    listed = [r["file"] for r in ROWS]
    assert len(listed) == len(set(listed))
    own = own_manifest_folders()
    assert set(listed) == {p.relative_to(VOICES).as_posix() for p in VOICES.rglob("*.wav")
                           if p.parent not in own}


def test_a_folder_with_its_own_manifest_lists_exactly_its_files():
    for folder in own_manifest_folders():
        rows = json.loads((folder / "manifest.json").read_text())
        # a row's own learn clip in the same folder (spelled_heldout/) is listed with it
        listed = [r["file"] for r in rows] + [
            r["learn_clip"] for r in rows
            if r.get("learn_clip", "").startswith(folder.relative_to(VOICES).as_posix() + "/")]
        assert len(listed) == len(set(listed))
        assert set(listed) == {p.relative_to(VOICES).as_posix() for p in folder.glob("*.wav")}


def test_every_file_is_16k_mono_16_bit_unless_marked_and_lasts_what_the_manifest_says():
    for row in ROWS:
        rate, channels, bits, frames = header(VOICES / row["file"])
        if row["format"] == "16k_mono_s16":
            assert (rate, channels, bits) == (16000, 1, 16), row["file"]
        else:
            assert row["format"] == "44k1_stereo_s16" and row["file"].startswith(
                "known_44k1_stereo/")
            assert (rate, channels, bits) == (44100, 2, 16), row["file"]
        assert (row["rate"], row["channels"], row["bits"]) == (rate, channels, bits)
        assert abs(frames / rate - row["duration_s"]) < 0.002, row["file"]
        # A sentence of 1-8 words with 0.2 s of quiet on each side; non-speech is 2-2.5 s.
        assert 1.0 <= row["duration_s"] <= 5.0, row["file"]


def test_speech_and_non_speech_are_audible():
    for row in ROWS:
        assert not is_silent(read_wav(VOICES / row["file"])), row["file"]


def test_known_sentences_are_the_grammars_with_the_manifests_reading(grammar):
    known = [r for r in ROWS if r["set"] == "known"]
    assert len({r["text"] for r in known}) >= 40
    for row in known:
        intent = grammar.match(row["text"])
        assert intent is not None, row["text"]
        assert (intent.name, dict(intent.slots)) == (row["intent"], row["slots"]), row["file"]
    intents = {r["intent"] for r in known}
    assert {"learn", "recognize", "correct", "wrong", "relabel", "forget", "merge", "rename",
            "relation", "where_is", "knowledge", "bye"} <= intents


def test_known_sentences_are_held_out_of_the_espeak_fixtures():
    """issue 13 scores on sentences, voices and rates the old fixtures do not have."""
    old = json.loads((FIXTURES / "manifest.json").read_text())
    old_texts = {r["text"] for r in old}
    old_voices = {(r["voice"], r["wpm"]) for r in old}
    for row in ROWS:
        if row["set"] == "known":
            assert row["text"] not in old_texts, row["file"]
        if row["family"] == "espeak":
            assert (row["voice"], row["wpm"]) not in old_voices, row["file"]
            assert row["voice"] not in {v for v, _ in old_voices}, row["file"]


def test_new_names_are_new_and_read_right_once_taught(grammar):
    objects = set(read_objects(ROOT / "grammars" / "objects.txt"))
    rows = [r for r in ROWS if r["set"] == "new_names"]
    assert all(r["new_name"] is True for r in rows)
    names = {r["name"] for r in rows}
    assert len(names) >= 20 and any(" " in n for n in names)
    for row in rows:
        assert row["name"] not in objects, row["name"]
        assert row["name"] not in grammar.objects, row["name"]
        if "near_known" in row:
            assert row["near_known"] in objects, row["file"]
        # Today's grammar cannot read the sentence; with the name added, it reads the name.
        assert grammar.match(row["text"]) is None, row["text"]
        taught = grammar.with_vocabulary([row["name"]]).match(row["text"])
        assert (taught.name, dict(taught.slots)) == (row["intent"], row["slots"])
        assert row["name"] in row["slots"].values(), row["file"]
    assert {r["near_known"] for r in rows if "near_known" in r} >= {"box", "cap", "cup"}
    assert {"relabel", "forget"} <= {r["intent"] for r in rows}


def test_each_new_name_is_spoken_by_two_other_families_clean_and_in_two_noises():
    learn = [r for r in ROWS if r["set"] == "new_names" and r["intent"] == "learn"]
    takes: dict[str, dict[str, set]] = defaultdict(lambda: defaultdict(set))
    for r in learn:
        takes[r["name"]][r["family"]].add(r["noise"])
    for name, by_family in takes.items():
        other = [f for f, noises in by_family.items()
                 if f != "espeak" and {"none", "white", "babble"} <= noises]
        assert len(other) >= 2, name


def test_every_family_has_every_set_so_families_can_be_held_out():
    families = {r["family"] for r in ROWS if r["family"]}
    assert families == {"espeak", "flite", "festival"}
    for family in families:
        mine = [r for r in ROWS if r["family"] == family]
        assert {"known", "offgrammar"} <= {r["set"] for r in mine}, family
        known = [r for r in mine if r["set"] == "known"]
        assert {"none", "white"} <= {r["noise"] for r in known}, family
        assert any(r["format"] == "44k1_stereo_s16" for r in known), family
        assert len({r["voice"] for r in mine}) >= 3, family
    for r in ROWS:
        if r["family"] and r["noise"] != "none":
            assert 5.0 <= r["snr_db"] <= 20.0, r["file"]


def test_off_grammar_and_non_speech_are_refused_by_the_grammar(grammar):
    off = [r for r in ROWS if r["set"] == "offgrammar"]
    assert len(off) >= 36 and len({r["text"] for r in off}) >= 12
    for row in off:
        assert grammar.match(row["text"]) is None and row["intent"] is None, row["text"]
    noise = [r for r in ROWS if r["set"] == "nonspeech"]
    assert len(noise) == 5 and all(r["text"] == "" and r["family"] is None for r in noise)
    old = {r["noise"] for r in json.loads((FIXTURES / "manifest.json").read_text())}
    assert not old & {r["noise"] for r in noise}


def test_the_set_stays_small():
    # 35 MB before the held-out spelling set (spelled_heldout/: 96 clips, 7.9 MB)
    size = sum(p.stat().st_size for p in VOICES.rglob("*.wav"))
    assert size < 45e6


def test_the_generator_reproduces_its_files_byte_for_byte():
    gen = load_generator()
    missing = gen.missing_programs()
    if missing:
        pytest.skip(f"synthesizers missing ({', '.join(missing)}): apt-get install "
                    f"{' '.join(gen.DEBIAN_PACKAGES)}")
    # One file per (family, noise) and format, and one non-speech clip: every code path.
    sample, seen = [], set()
    for row in ROWS:
        key = (row["family"], row["noise"] if row["family"] else None, row["format"])
        if key not in seen:
            seen.add(key)
            sample.append(row["file"])
    assert gen.main(["--check", *sample]) == 0


def test_the_generators_plan_is_the_manifest():
    """The manifest is the one the plan writes: same files, texts and takes, in order."""
    plan = load_generator().plan()
    assert [(c.file, c.text, c.family, c.voice, c.noise, c.snr_db) for c in plan] == [
        (r["file"], r["text"], r["family"], r["voice"], r["noise"], r["snr_db"]) for r in ROWS]


# --- human recordings ---------------------------------------------------------------------

def test_human_manifest_lists_the_files_and_their_grammars():
    assert {r["file"] for r in HUMAN_ROWS} == {
        p.relative_to(HUMAN).as_posix() for p in HUMAN.rglob("*.wav")}
    assert len([r for r in HUMAN_ROWS if r["grammar"]]) == 6
    for row in HUMAN_ROWS:
        rate, channels, bits, frames = header(HUMAN / row["file"])
        assert (rate, channels, bits) == (row["rate"], row["channels"], row["bits"])
        assert (rate, channels, bits) == (16000, 1, 16)
        assert 0.8 <= frames / rate <= 15.0
        if row["grammar"]:
            gram = (HUMAN / row["grammar"]).read_text()
            words = set(gram.replace("|", " ").replace(";", " ").split())
            assert set(row["text"].split()) <= words, row["file"]
    assert "BSD" in (HUMAN / "COPYRIGHT").read_text()


def test_human_recordings_are_the_packages_unchanged():
    if not TESTDATA.is_dir():
        pytest.skip("pocketsphinx-testdata is not installed (apt-get install "
                    "pocketsphinx-testdata)")
    for row in HUMAN_ROWS:
        ours = HUMAN / row["file"]
        if row["set"] == "goforward":
            with wave.open(str(ours)) as w:
                data = w.readframes(w.getnframes())
            assert data == (TESTDATA / "goforward.raw").read_bytes()
        else:
            assert ours.read_bytes() == Path(row["source"]).read_bytes(), row["file"]
    for gram in ("cards/cards.gram", "goforward/goforward.gram"):
        assert (HUMAN / gram).read_bytes() == (TESTDATA / Path(gram).name if "forward" in gram
                                               else TESTDATA / gram).read_bytes()
    # The header issue 13 is about: lower-case "v", as PocketSphinx accepts it.
    assert (HUMAN / "cards" / "cards.gram").read_text().startswith("#JSGF v1.0;")


def test_the_goforward_recording_is_speech_with_quiet_around_it():
    pcm = read_wav(HUMAN / "goforward" / "goforward.wav")
    assert not is_silent(pcm)
    edges = np.concatenate([pcm[:1600], pcm[-1600:]]).astype(np.float64)
    assert np.sqrt(np.mean(edges ** 2)) < np.sqrt(np.mean(pcm.astype(np.float64) ** 2))
