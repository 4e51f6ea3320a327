"""``bench spelling --adapted``: the enrollment it renders for each voice, the models it
reuses or cannot make, and the flags. No adaptation here (it takes a minute a voice): the
figures are the benchmark's output, not a test's."""

from __future__ import annotations

import json
import shutil

import pytest

from kille_voice.asr.adapt import MANIFEST, load_prompts, read_enrollment
from kille_voice.audio.wavio import read_wav
from kille_voice.bench import spelling
from kille_voice.cli import build_parser, main
from kille_voice.errors import ModelError


def _rows(name: str) -> list[dict]:
    return json.loads((spelling.voices_dir() / name / "manifest.json").read_text())


@pytest.fixture(scope="module")
def families():
    return spelling.voice_families_module()


def test_the_plan_enrols_every_voice_of_the_lessons_and_no_other(families):
    prompts = load_prompts()
    rows = _rows("spelled") + _rows("spelled_heldout")
    # make_fixtures.py's answers ("yes", "no") are of espeak-ng voices no fixture table
    # renders: they stay on the bundled model
    plan = spelling.enrollment_plan(rows + [{"family": "espeak", "voice": "en-us"}],
                                    prompts, families.FAMILIES)
    assert set(plan) == {spelling.voice_key(r) for r in rows}
    assert "espeak en-us" not in plan
    for key, requests in plan.items():
        family, voice = key.split(" ", 1)
        assert [r[3] for r in requests] == prompts
        assert {(r[0], r[1]) for r in requests} == {(family, voice)}
        # the rates are the ones the fixtures give that voice, each of them used
        (stretches,) = [v[2] for v in families.FAMILIES[family] if v[0] == voice]
        assert {r[2] for r in requests} == set(stretches)


@pytest.mark.skipif(shutil.which("flite") is None, reason="flite is not installed")
def test_a_rendered_enrollment_is_what_read_enrollment_reads(tmp_path, families):
    prompts = load_prompts()[:3]
    (requests,) = spelling.enrollment_plan([{"family": "flite", "voice": "kal16"}], prompts,
                                           families.FAMILIES).values()
    directory = spelling.render_enrollment(requests, tmp_path / "kal16", families)
    takes = read_enrollment(directory)
    assert [t.text for t in takes] == prompts
    for take in takes:
        pcm = read_wav(take.wav)
        # clean speech at the fixtures' peak level (0.7 of full scale)
        assert 0.6 * 32768 < abs(pcm.astype(float)).max() < 0.8 * 32768
        assert len(pcm) > 16000 * 0.5


def _kept_kal16(tmp_path, speaker: str):
    """flite kal16's enrollment requests, and a keep folder whose flite_kal16 model was
    adapted to ``speaker``."""
    requests = [("flite", "kal16", 1.0, p) for p in load_prompts()]
    keep = tmp_path / "keep"
    (keep / "flite_kal16").mkdir(parents=True)
    (keep / "flite_kal16" / MANIFEST).write_text(json.dumps(
        {"speaker": speaker, "takes": len(requests), "seconds": 61.0}))
    return requests, keep


def test_a_kept_model_of_the_same_voice_is_reused_and_a_refused_one_stays_bundled(
        tmp_path, monkeypatch):
    requests, keep = _kept_kal16(tmp_path, "flite kal16")
    calls = []

    def refuse(self, takes, out_dir, speaker=""):
        calls.append(speaker)
        raise ModelError("10 of 30 recordings do not sound like the sentence listed for them.")

    monkeypatch.setattr(spelling.SpeakerAdapter, "fit", refuse)
    monkeypatch.setattr(spelling, "render_enrollment", lambda reqs, directory, fam: directory)
    monkeypatch.setattr(spelling, "read_enrollment", lambda directory: [])
    models = spelling.adapted_models(
        {"flite kal16": requests, "flite awb": [("flite", "awb", 1.0, p)
                                                for p in load_prompts()]},
        tmp_path / "work", keep, lambda text: None)
    assert models["flite kal16"] == {"model": keep / "flite_kal16", "adapt_seconds": 61.0,
                                     "reused": True}
    assert calls == ["flite awb"]
    assert models["flite awb"]["model"] is None
    assert "do not sound like" in models["flite awb"]["refused"]


def test_a_kept_model_of_another_voice_is_not_reused(tmp_path, monkeypatch):
    requests, keep = _kept_kal16(tmp_path, "flite awb")
    fitted = []
    monkeypatch.setattr(spelling.SpeakerAdapter, "fit",
                        lambda self, takes, out_dir, speaker="": fitted.append(out_dir))
    monkeypatch.setattr(spelling, "render_enrollment", lambda reqs, directory, fam: directory)
    monkeypatch.setattr(spelling, "read_enrollment", lambda directory: [])
    models = spelling.adapted_models({"flite kal16": requests}, tmp_path / "work", keep,
                                     lambda text: None)
    assert fitted == [keep / "flite_kal16"] and models["flite kal16"]["reused"] is False


def test_the_flags_parse():
    args = build_parser().parse_args(["bench", "spelling", "--adapted", "--set", "heldout",
                                      "--keep-models", "/tmp/m", "--json"])
    assert (args.adapted, args.set, args.keep_models, args.json) == (
        True, "heldout", "/tmp/m", True)
    plain = build_parser().parse_args(["bench", "spelling"])
    assert (plain.adapted, plain.keep_models) == (False, None)


def test_kept_models_without_adaptation_are_refused_in_one_sentence(capsys, tmp_path):
    assert main(["bench", "spelling", "--keep-models", str(tmp_path)]) == 2
    err = capsys.readouterr().err.strip()
    assert err == "kille-voice: --keep-models keeps adapted models: it needs --adapted."
    with pytest.raises(ValueError, match="adapted"):
        spelling.run_spelling_bench(keep_models=tmp_path)
