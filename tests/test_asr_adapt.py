"""Speaker adaptation for real: CMU's tools on the fixtures' enrollment recordings, then
PocketSphinx decoding that voice's test takes with the adapted model."""

from __future__ import annotations

import json
import shutil
import struct
from pathlib import Path

import numpy as np
import pytest

from kille_voice.asr import adapt
from kille_voice.asr.adapt import (AdaptationSettings, EnrollmentTake, SpeakerAdapter,
                                   read_adaptation, read_enrollment)
from kille_voice.asr.factory import find_acoustic_model, open_engine
from kille_voice.asr.sphinx_engine import BASE_CONFIDENCE_CENTRE, SphinxEngine, SphinxSettings
from kille_voice.audio.wavio import read_wav, write_wav
from kille_voice.errors import AudioError, ErrorCode, ModelError
from kille_voice.language.grammar import Grammar

FIXTURES = Path(__file__).resolve().parent.parent / "audio_fixtures"
VOICE = "en+f3"          # the voice the bundled model hears worst
ENROLLMENT = FIXTURES / "enrollment" / VOICE


@pytest.fixture(scope="module")
def grammar():
    return Grammar.load()


@pytest.fixture(scope="module")
def adapted(tmp_path_factory):
    return SpeakerAdapter().fit(read_enrollment(ENROLLMENT),
                                tmp_path_factory.mktemp("models") / "f3", speaker="F3")


def _rows(kind: str, voice: str | None = VOICE) -> list[dict]:
    rows = json.loads((FIXTURES / "manifest.json").read_text())
    return [r for r in rows if r["kind"] == kind and (voice is None or r["voice"] == voice)]


def _correct(engine, grammar, rows) -> int:
    n = 0
    for row in rows:
        heard = grammar.match(engine.transcribe(read_wav(FIXTURES / row["file"])).text)
        n += heard is not None and heard.name == row["intent"] and dict(heard.slots) == row["slots"]
    return n


def test_the_adapted_model_hears_its_voice_better(adapted, grammar):
    rows = _rows("in_grammar")
    with SphinxEngine(grammar) as base, \
            SphinxEngine(grammar, SphinxSettings(acoustic_model=str(adapted))) as tuned:
        before, after = _correct(base, grammar, rows), _correct(tuned, grammar, rows)
        assert "adapted to F3 from 30 sentences" in tuned.describe()
    assert after >= len(rows) - 1 and after > before, (before, after, len(rows))


def test_the_adapted_model_still_rejects_noise_and_other_speech(adapted, grammar):
    rows = _rows("non_speech", None) + _rows("silence", None) + _rows("off_grammar")
    with SphinxEngine(grammar, SphinxSettings(acoustic_model=str(adapted))) as tuned:
        assert tuned.confidence_centre == adapt.ADAPTED_CONFIDENCE_CENTRE
        heard = {r["file"]: tuned.transcribe(read_wav(FIXTURES / r["file"])).text for r in rows}
    assert heard == {r["file"]: "" for r in rows}


def test_the_model_directory_and_its_record(adapted):
    import pocketsphinx

    base = Path(pocketsphinx.get_model_path("en-us/en-us"))
    record = read_adaptation(adapted)
    assert record["speaker"] == "F3" and record["takes"] == 30
    assert record["utterances_used"] == 30 * 3          # each take clean and at two noises
    assert record["confidence_centre"] == adapt.ADAPTED_CONFIDENCE_CENTRE
    assert record["word_beam"] == adapt.ADAPTED_WORD_BEAM
    for name in ("mdef", "sendump", "feat.params", "noisedict", "transition_matrices"):
        assert (adapted / name).read_bytes() == (base / name).read_bytes()
    assert (adapted / "means").read_bytes() != (base / "means").read_bytes()


def test_silence_and_noise_fillers_keep_the_base_gaussians(adapted, tmp_path):
    import pocketsphinx

    base = Path(pocketsphinx.get_model_path("en-us/en-us"))
    shutil.copy(base / "mdef", tmp_path / "mdef")
    adapt._run([adapt.find_tools()["pocketsphinx_mdef_convert"], "-text", base / "mdef",
                tmp_path / "mdef.txt"], "convert")
    silent = adapt._non_speech_codebooks(tmp_path / "mdef.txt")
    assert len(silent) == 3                              # SIL, +NSN+, +SPN+
    old, new = _codebooks(base / "means"), _codebooks(adapted / "means")
    # the enrollment sentences hold every phone, so every speech codebook moves
    for cb in range(len(old)):
        assert np.array_equal(old[cb], new[cb]) == (cb in silent), cb


def test_restoring_codebooks_keeps_the_files_checksum_valid(tmp_path):
    import pocketsphinx

    means = Path(pocketsphinx.get_model_path("en-us/en-us/means"))
    copy = tmp_path / "means"
    copy.write_bytes(means.read_bytes()[:-4] + b"\0\0\0\0")     # a wrong checksum
    adapt.restore_codebooks(means, copy, [0])
    assert copy.read_bytes() == means.read_bytes()      # recomputed as sphinxbase stores it


def _codebooks(path: Path) -> np.ndarray:
    data = path.read_bytes()
    start = data.index(b"endhdr\n") + 7
    n_mgau, n_feat, n_density = struct.unpack_from("<iii", data, start + 4)
    floats = np.frombuffer(data, "<f4", offset=start + 16 + 4 * n_feat + 4,
                           count=(len(data) - start - 16 - 4 * n_feat - 8) // 4)
    return floats.reshape(n_mgau, -1)


def test_mixture_weights_from_the_senone_dump(tmp_path):
    import pocketsphinx

    out = tmp_path / "mixture_weights"
    adapt.write_mixture_weights(Path(pocketsphinx.get_model_path("en-us/en-us/sendump")), out)
    data = out.read_bytes()
    start = data.index(b"endhdr\n") + 7 + 4
    senones, feats, comps, total = struct.unpack_from("<iiii", data, start)
    assert (feats, comps) == (3, 128) and senones > 5000 and total == senones * feats * comps
    w = np.frombuffer(data, "<f4", offset=start + 16).reshape(senones, feats, comps)
    assert np.allclose(w.sum(axis=2), 1.0, atol=1e-4) and (w >= 0).all()


def test_adapting_again_replaces_the_model_in_one_step(adapted, tmp_path):
    target = tmp_path / "sphinx-adapted"
    shutil.copytree(adapted, target)
    takes = read_enrollment(FIXTURES / "enrollment" / "en")
    SpeakerAdapter().fit(takes, target, speaker="EN")
    assert read_adaptation(target)["speaker"] == "EN"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["sphinx-adapted"]   # no leftovers


def test_enrollment_listing_errors_name_the_file_and_line(tmp_path):
    with pytest.raises(ModelError, match="prompts.tsv is missing"):
        read_enrollment(tmp_path)
    (tmp_path / "prompts.tsv").write_text("file\ttext\n00.wav\tthis is a cup\n")
    with pytest.raises(ModelError, match=r"prompts.tsv:2: 00.wav does not exist"):
        read_enrollment(tmp_path)
    (tmp_path / "prompts.tsv").write_text("just a sentence\n")
    with pytest.raises(ModelError, match=r"prompts.tsv:1: expected a file name"):
        read_enrollment(tmp_path)
    (tmp_path / "prompts.tsv").write_text("../x.wav\ta cup\n")
    with pytest.raises(ModelError, match=r"prompts.tsv:1:"):
        read_enrollment(tmp_path)
    with pytest.raises(ModelError, match="not a directory"):
        read_enrollment(tmp_path / "nowhere")
    (tmp_path / "prompts.tsv").write_bytes(b"\xff\xfe\x00binary")
    with pytest.raises(ModelError, match="is not UTF-8 text"):
        read_enrollment(tmp_path)
    with pytest.raises(ModelError, match="not UTF-8 text"):
        adapt.load_prompts(tmp_path / "prompts.tsv")


def _copy_takes(tmp_path: Path, n: int = 12) -> list[EnrollmentTake]:
    takes = read_enrollment(ENROLLMENT)[:n]
    out = []
    for t in takes:
        shutil.copy(t.wav, tmp_path / t.wav.name)
        out.append(EnrollmentTake(tmp_path / t.wav.name, t.text))
    return out


def test_bad_takes_change_nothing(tmp_path):
    out = tmp_path / "model"
    takes = _copy_takes(tmp_path)
    with pytest.raises(ModelError, match="at least 10 recorded sentences; got 3"):
        SpeakerAdapter().fit(takes[:3], out)
    write_wav(takes[4].wav, np.zeros(16000), 16000)
    with pytest.raises(AudioError, match="04.wav holds no speech"):
        SpeakerAdapter().fit(takes, out)
    takes[4].wav.write_text("not audio")
    with pytest.raises(AudioError, match="04.wav is not a WAV file"):
        SpeakerAdapter().fit(takes, out)
    assert not out.exists()


def test_sentences_that_do_not_match_their_recordings_are_refused(tmp_path):
    takes = _copy_takes(tmp_path, 30)
    texts = [t.text for t in takes]
    shuffled = [EnrollmentTake(t.wav, texts[(i + 7) % len(texts)]) for i, t in enumerate(takes)]
    with pytest.raises(ModelError, match="30 of 30 recordings do not sound like the sentence"):
        SpeakerAdapter().fit(shuffled, tmp_path / "model")
    assert not (tmp_path / "model").exists()
    assert [p.name for p in tmp_path.iterdir() if p.name.startswith(".")] == []


def test_an_existing_directory_that_is_no_model_is_not_overwritten(tmp_path):
    mine = tmp_path / "mine"
    mine.mkdir()
    (mine / "notes.txt").write_text("mine")
    with pytest.raises(ModelError, match="is not an adapted model"):
        SpeakerAdapter().fit(_copy_takes(tmp_path), mine)
    assert [p.name for p in mine.iterdir()] == ["notes.txt"]


def test_missing_tools_are_named_with_their_packages(monkeypatch):
    monkeypatch.setattr(adapt.shutil, "which", lambda name: None)
    monkeypatch.setattr(adapt, "_TOOL_DIRS", ())
    with pytest.raises(ModelError) as err:
        adapt.find_tools()
    assert "apt-get install pocketsphinx sphinxbase-utils sphinxtrain" in str(err.value)


def test_settings_are_validated():
    with pytest.raises(ValueError):
        AdaptationSettings(augment_snr_db=(100.0,))
    with pytest.raises(ValueError):
        AdaptationSettings(min_takes=0)
    with pytest.raises(ValueError):
        SphinxSettings(word_beam=2.0)


def test_the_enrollment_sentences_are_no_commands_and_cover_the_objects(grammar):
    prompts = adapt.load_prompts()
    assert len(prompts) == 30
    assert [p for p in prompts if grammar.match(p) is not None] == []
    words = {w for p in prompts for w in p.split()}
    objects = {"apple", "banana", "bear", "book", "bottle", "box", "cap", "car", "cup",
               "gnome", "paint", "can", "shoe", "shoebox"}
    assert objects <= words
    tests = {r["text"] for r in json.loads((FIXTURES / "manifest.json").read_text())}
    assert not tests & set(prompts)


def test_engines_find_the_adapted_model(adapted, monkeypatch, tmp_path, grammar):
    monkeypatch.delenv("KILLE_SPHINX_MODEL", raising=False)
    monkeypatch.setenv("KILLE_MODELS", str(tmp_path))
    assert find_acoustic_model() is None
    shutil.copytree(adapted, tmp_path / "sphinx-adapted")
    assert find_acoustic_model() == tmp_path / "sphinx-adapted"
    with open_engine("sphinx", grammar) as engine:
        assert "adapted to F3" in engine.describe()
    assert find_acoustic_model("bundled") is None
    monkeypatch.setenv("KILLE_SPHINX_MODEL", "bundled")
    with open_engine("sphinx", grammar) as engine:
        assert "bundled" in engine.describe()
        assert engine.confidence_centre == BASE_CONFIDENCE_CENTRE
    monkeypatch.setenv("KILLE_SPHINX_MODEL", str(tmp_path / "gone"))
    with pytest.raises(ModelError, match="from KILLE_SPHINX_MODEL"):
        find_acoustic_model()


def test_settings_given_to_the_factory_keep_the_adapted_model_it_found(adapted, monkeypatch,
                                                                      tmp_path, grammar):
    # Issue 17.4: open_engine(settings=...) used to drop the adapted model it had found.
    monkeypatch.delenv("KILLE_SPHINX_MODEL", raising=False)
    monkeypatch.setenv("KILLE_MODELS", str(tmp_path))
    shutil.copytree(adapted, tmp_path / "sphinx-adapted")
    mine = SphinxSettings(nbest=3, voicing_gate=False)
    with open_engine("sphinx", grammar, settings=mine) as engine:
        assert "adapted to F3" in engine.describe()
        assert engine.settings.acoustic_model == str(tmp_path / "sphinx-adapted")
        assert (engine.settings.nbest, engine.settings.voicing_gate) == (3, False)
    assert mine.acoustic_model is None          # the caller's value is not changed
    # The flag still wins over what was found, and a model the settings name wins too.
    with open_engine("sphinx", grammar, acoustic_model="bundled", settings=mine) as engine:
        assert "bundled" in engine.describe() and engine.settings.nbest == 3
    named = SphinxSettings(acoustic_model=str(adapted), nbest=3)
    with open_engine("sphinx", grammar, settings=named) as engine:
        assert engine.settings.acoustic_model == str(adapted)


def test_a_broken_model_directory_is_one_sentence(tmp_path, adapted, grammar):
    with pytest.raises(ModelError, match="does not exist"):
        SphinxEngine(grammar, SphinxSettings(acoustic_model=str(tmp_path / "nothing")))
    broken = tmp_path / "broken"
    shutil.copytree(adapted, broken)
    (broken / "means").unlink()
    with pytest.raises(ModelError, match="means missing"):
        SphinxEngine(grammar, SphinxSettings(acoustic_model=str(broken)))


def test_recording_the_sentences_from_a_microphone_stand_in(tmp_path):
    from kille_voice.asr.enroll import record_enrollment
    from kille_voice.audio.capture import WavPlayback

    takes = read_enrollment(ENROLLMENT)[:10]
    gap = np.zeros(int(1.2 * 16000), np.int16)
    speech = np.concatenate([np.concatenate([read_wav(t.wav), gap]) for t in takes])
    shown = []
    recorded = record_enrollment([t.text for t in takes], WavPlayback(speech, rate=16000),
                                 16000, tmp_path / "takes", show=shown.append)
    assert [t.text for t in recorded] == [t.text for t in takes]
    assert shown[0] == f"[1/10] Please read: {takes[0].text}"
    for mine, original in zip(recorded, takes):
        assert abs(len(read_wav(mine.wav)) - len(read_wav(original.wav))) < 0.6 * 16000
    assert read_enrollment(tmp_path / "takes") == recorded    # prompts.tsv lists them


def test_a_recording_broken_off_leaves_nothing(tmp_path):
    from kille_voice.asr.enroll import record_enrollment
    from kille_voice.audio.capture import WavPlayback

    one = read_wav(read_enrollment(ENROLLMENT)[0].wav)
    short = WavPlayback(np.concatenate([one, np.zeros(16000 * 3, np.int16)]), rate=16000)
    with pytest.raises(AudioError, match="I heard nothing for sentence 2") as nothing:
        record_enrollment(["show me the apple and the banana", "a cup"], short, 16000,
                          tmp_path / "takes", show=lambda _: None)
    assert nothing.value.code is ErrorCode.AUDIO_HEARD_NOTHING
    assert nothing.value.fields == {"number": 2, "prompt": "a cup"}
    assert list(tmp_path.iterdir()) == []           # not even the first take is left
    (tmp_path / "mine").mkdir()
    with pytest.raises(AudioError, match="holds no recordings of kille-voice") as taken:
        record_enrollment(["a cup"], short, 16000, tmp_path / "mine", show=lambda _: None)
    assert taken.value.code is ErrorCode.AUDIO_FOLDER_TAKEN
    assert list((tmp_path / "mine").iterdir()) == []           # the folder is left alone


def test_models_prompts_and_adapt_commands(capsys, tmp_path, monkeypatch):
    from kille_voice.cli import main

    monkeypatch.setenv("KILLE_MODELS", str(tmp_path / "models"))
    monkeypatch.delenv("KILLE_SPHINX_MODEL", raising=False)
    assert main(["models", "prompts"]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert lines[0] == "file\ttext" and lines[1] == f"00.wav\t{adapt.load_prompts()[0]}"
    assert main(["models", "adapt", "--audio", str(ENROLLMENT), "--speaker", "F3"]) == 0
    out = capsys.readouterr().out
    assert "Adapted PocketSphinx to F3 from 30 sentences" in out and "from now on" in out
    assert read_adaptation(tmp_path / "models" / "sphinx-adapted")["speaker"] == "F3"
    wav = FIXTURES / "in-07a-this_is_a_box.wav"   # the bundled model hears "it is the car"
    assert main(["transcribe", "--engine", "sphinx", str(wav)]) == 0
    out, err = capsys.readouterr()
    heard = Grammar.load().match(out.strip())
    expected = next(r for r in _rows("in_grammar") if r["file"] == wav.name)
    assert (heard.name, dict(heard.slots)) == (expected["intent"], expected["slots"])
    assert "adapted to F3" in err
    assert main(["transcribe", "--engine", "sphinx", "--acoustic-model", "bundled",
                 str(wav)]) == 0
    assert "bundled with pocketsphinx" in capsys.readouterr().err


def test_models_adapt_bad_input_is_one_sentence(capsys, tmp_path, monkeypatch):
    from kille_voice.cli import main

    monkeypatch.setenv("KILLE_MODELS", str(tmp_path / "models"))
    assert main(["models", "adapt", "--record"]) == 2      # no microphone on this machine
    err = capsys.readouterr().err
    assert "Recording needs a microphone" in err and "Traceback" not in err
    assert main(["models", "adapt", "--audio", str(tmp_path / "none")]) == 2
    assert "is not a directory of enrollment recordings" in capsys.readouterr().err
    assert not (tmp_path / "models").exists()


def test_bench_asr_adapted_row(tmp_path):
    from kille_voice.bench.asr import run_asr_bench

    rows = json.loads((FIXTURES / "manifest.json").read_text())
    subset = [r for r in rows if r.get("voice") == VOICE or r["file"] in
              ("noise-music-chord.wav", "noise-hum-50hz.wav")]
    for r in subset:
        shutil.copy(FIXTURES / r["file"], tmp_path / r["file"])
    (tmp_path / "manifest.json").write_text(json.dumps(subset))
    report = run_asr_bench(("sphinx-adapted",), tmp_path)
    assert "enrollment" in report["engines"]["sphinx-adapted"]["skipped"]
    shutil.copytree(ENROLLMENT, tmp_path / "enrollment" / VOICE)
    row = run_asr_bench(("sphinx", "sphinx-adapted"), tmp_path)["engines"]
    tuned, base = row["sphinx-adapted"], row["sphinx"]
    assert tuned["in_grammar_files"] == base["in_grammar_files"] == 15
    assert tuned["intent_slot_accuracy"] > base["intent_slot_accuracy"]
    assert tuned["non_speech_accepted"] == 0 and tuned["non_speech_files"] == 2
    assert tuned["adaptation"]["takes_per_voice"] == {VOICE: 30}
    assert tuned["reject_threshold"]["confidence_centre"] == adapt.ADAPTED_CONFIDENCE_CENTRE


def test_with_an_adapted_model_a_sentence_that_stores_a_name_is_asked_about(adapted, grammar):
    # The adapted model's absolute gate has no band for sentences that store a name, and
    # it heard new names surely as known ones (bench spelling --adapted): such a sentence
    # is unsure, so the dialogue asks "Did you say ...?" before storing; a question is not.
    lesson = read_wav(FIXTURES / "in-10a-this_is_a_cup.wav")
    question = read_wav(FIXTURES / "in-01a-do_you_know_what_this_is.wav")
    with SphinxEngine(grammar, SphinxSettings(acoustic_model=str(adapted))) as tuned:
        heard = tuned.transcribe(lesson)
        assert heard.text == "this is a cup" and heard.unsure
        asked = tuned.transcribe(question)
        assert asked.text.startswith("do you know what") and not asked.unsure
    off = SphinxSettings(acoustic_model=str(adapted), adapted_storing_asked=False)
    with SphinxEngine(grammar, off) as tuned:
        heard = tuned.transcribe(lesson)
        assert heard.text == "this is a cup" and not heard.unsure
