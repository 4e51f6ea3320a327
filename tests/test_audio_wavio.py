"""The WAV reader: every common PCM form decodes to the same 16 kHz mono int16 audio, and
every bad file is one AudioError sentence (issue 3 bad input, issue 8 fuzzing)."""

from __future__ import annotations

import shutil
import struct
import subprocess

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from kille_voice.audio.wavio import (decode_wav, is_silent, read_wav, read_wav_native,
                                     rms_dbfs, voiced_seconds, write_wav)
from kille_voice.errors import AudioError, KilleError


def tone(rate: int, seconds: float = 0.5, freq: float = 440.0, amp: float = 0.5) -> np.ndarray:
    t = np.arange(int(rate * seconds)) / rate
    return amp * np.sin(2 * np.pi * freq * t)


def reference() -> np.ndarray:
    return np.round(tone(16000) * 32768).astype(np.int16)


def correlation(a: np.ndarray, b: np.ndarray) -> float:
    n = min(len(a), len(b))
    return float(np.corrcoef(a[:n].astype(float), b[:n].astype(float))[0, 1])


@pytest.mark.parametrize("bits", [8, 16, 24, 32])
@pytest.mark.parametrize("rate", [8000, 16000, 22050, 44100, 48000])
@pytest.mark.parametrize("channels", [1, 2])
def test_every_integer_format_reads_as_16k_mono(tmp_path, bits, rate, channels):
    x = tone(rate)
    if channels == 2:
        x = np.stack([x, x], axis=1)
    path = write_wav(tmp_path / "t.wav", x, rate, bits=bits)
    pcm = read_wav(path)
    assert pcm.dtype == np.int16 and pcm.ndim == 1
    assert abs(len(pcm) - 8000) <= 1
    # 8-bit is coarse, the others are near-exact; all keep the tone
    assert correlation(pcm[200:-200], reference()[200:-200]) > (0.98 if bits == 8 else 0.999)
    assert abs(rms_dbfs(pcm) - rms_dbfs(reference())) < 0.5


def test_float_wav_reads(tmp_path):
    path = write_wav(tmp_path / "f.wav", tone(48000), 48000, float_format=True)
    pcm = read_wav(path)
    assert len(pcm) == 8000
    assert correlation(pcm[200:-200], reference()[200:-200]) > 0.999


def test_stereo_is_down_mixed_by_averaging(tmp_path):
    left = tone(16000)
    path = write_wav(tmp_path / "s.wav", np.stack([left, -left], axis=1), 16000)
    assert np.abs(read_wav(path)).max() <= 1      # opposite channels cancel


def test_resampling_filters_out_what_16k_cannot_hold(tmp_path):
    # 12 kHz is above the 8 kHz Nyquist limit of 16 kHz audio: a proper resampler removes
    # it; dropping samples would alias it down to 4 kHz at full strength.
    path = write_wav(tmp_path / "hi.wav", tone(48000, freq=12000.0), 48000)
    assert rms_dbfs(read_wav(path)) < -40


@pytest.mark.skipif(shutil.which("sox") is None, reason="sox writes the third-party files")
@pytest.mark.parametrize("args", [["-b", "24", "-c", "2", "-r", "44100"],
                                  ["-b", "32", "-e", "floating-point", "-r", "22050"],
                                  ["-b", "8", "-e", "unsigned-integer", "-r", "11025"]])
def test_files_written_by_sox_read(tmp_path, args):
    src = write_wav(tmp_path / "src.wav", tone(16000), 16000)
    out = tmp_path / "sox.wav"
    subprocess.run(["sox", str(src), *args, str(out)], check=True)
    assert correlation(read_wav(out)[300:-300], reference()[300:-300]) > 0.98


def test_native_read_keeps_rate_and_channels(tmp_path):
    path = write_wav(tmp_path / "n.wav", np.stack([tone(22050)] * 2, 1), 22050, bits=24)
    samples, rate = read_wav_native(path)
    assert rate == 22050 and samples.shape == (11025, 2)


# --- bad input: one sentence each -----------------------------------------------------

def good_header(tag=1, channels=1, rate=16000, bits=16, data_size=None, payload=b"\0\0" * 100):
    align = channels * bits // 8
    size = len(payload) if data_size is None else data_size
    return struct.pack("<4sI4s4sIHHIIHH4sI", b"RIFF", 36 + len(payload), b"WAVE", b"fmt ", 16,
                       tag, channels, rate, (rate * align) & 0xFFFFFFFF, align & 0xFFFF, bits,
                       b"data", size) + payload


def test_missing_file(tmp_path):
    with pytest.raises(AudioError, match="does not exist"):
        read_wav(tmp_path / "nope.wav")


def test_directory(tmp_path):
    with pytest.raises(AudioError, match="directory"):
        read_wav(tmp_path)


def test_empty_file(tmp_path):
    (tmp_path / "e.wav").write_bytes(b"")
    with pytest.raises(AudioError, match="empty"):
        read_wav(tmp_path / "e.wav")


@pytest.mark.parametrize("data", [b"ID3\x03 this is an mp3", b"just some text, not audio",
                                  b"RIFF\x10\0\0\0AVI LIST"])
def test_not_a_wav(data):
    with pytest.raises(AudioError, match="not a WAV file"):
        decode_wav(data, "x.wav")


def test_truncated_audio_data():
    data = good_header(data_size=100000)
    with pytest.raises(AudioError, match="truncated"):
        decode_wav(data, "t.wav")


def test_truncated_format_header():
    with pytest.raises(AudioError, match="truncated format"):
        decode_wav(good_header()[:30], "t.wav")


@pytest.mark.parametrize("kwargs,message", [
    (dict(channels=0), "channels"), (dict(channels=200), "channels"),
    (dict(rate=0), "sample rate"), (dict(rate=4_000_000_000), "sample rate"),
    (dict(bits=12), "12-bit"), (dict(bits=0), "0-bit"), (dict(tag=3, bits=16), "16-bit float"),
    (dict(tag=0x55), "compressed"),
])
def test_absurd_headers(kwargs, message):
    with pytest.raises(AudioError, match=message):
        decode_wav(good_header(**kwargs), "a.wav")


def test_no_samples():
    with pytest.raises(AudioError, match="no audio samples"):
        decode_wav(good_header(payload=b""), "z.wav")


def test_no_data_chunk():
    with pytest.raises(AudioError, match="no audio data"):
        decode_wav(good_header()[:36], "z.wav")


def test_nan_float_samples():
    payload = np.array([0.1, np.nan, 0.2], "<f4").tobytes()
    with pytest.raises(AudioError, match="NaN"):
        decode_wav(good_header(tag=3, bits=32, payload=payload), "n.wav")


def test_too_long(tmp_path):
    path = write_wav(tmp_path / "long.wav", np.zeros(16000 * 3, np.int16), 16000)
    with pytest.raises(AudioError, match="limit"):
        read_wav(path, max_seconds=2)


def test_streaming_placeholder_size_reads_to_end():
    payload = np.full(320, 1000, "<i2").tobytes()
    samples, rate = decode_wav(good_header(data_size=0xFFFFFFFF, payload=payload), "s.wav")
    assert samples.shape == (320, 1) and rate == 16000


# --- silence ---------------------------------------------------------------------------

def test_silence_detection():
    quiet = (np.random.default_rng(0).standard_normal(16000) * 20).astype(np.int16)
    assert is_silent(quiet) and is_silent(np.zeros(0, np.int16))
    loud = reference()
    assert not is_silent(loud)
    assert voiced_seconds(loud) == pytest.approx(0.5, abs=0.03)


# --- fuzzing (issue 8): answer, or raise the project's own error -----------------------

FUZZ = settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.too_slow])


def decodes_or_says_why(data: bytes) -> None:
    try:
        samples, rate = decode_wav(data, "fuzz.wav")
    except KilleError as exc:
        assert isinstance(exc, AudioError) and str(exc).endswith(".")
        return
    assert samples.dtype == np.float32 and samples.ndim == 2 and 1000 <= rate <= 384000


@FUZZ
@given(st.binary(max_size=2048))
def test_random_bytes(data):
    decodes_or_says_why(data)


@FUZZ
@given(st.binary(max_size=600))
def test_random_bytes_after_a_riff_header(body):
    decodes_or_says_why(b"RIFF" + struct.pack("<I", len(body) + 4) + b"WAVE" + body)


@FUZZ
@given(tag=st.sampled_from([0, 1, 2, 3, 0xFFFE, 0xFFFF]), channels=st.integers(0, 0xFFFF),
       rate=st.integers(0, 0xFFFFFFFF), bits=st.integers(0, 0xFFFF),
       data_size=st.integers(0, 0xFFFFFFFF), payload=st.binary(max_size=256))
def test_wrong_headers_and_absurd_sizes(tag, channels, rate, bits, data_size, payload):
    align = (channels * bits // 8) & 0xFFFF
    header = struct.pack("<4sI4s4sIHHIIHH4sI", b"RIFF", 0xFFFFFFFF, b"WAVE", b"fmt ", 16, tag,
                         channels, rate, (rate * align) & 0xFFFFFFFF, align, bits, b"data",
                         data_size)
    decodes_or_says_why(header + payload)


@FUZZ
@given(position=st.integers(0, 43), value=st.integers(0, 255))
def test_one_corrupted_header_byte(position, value):
    data = bytearray(good_header(payload=reference()[:200].tobytes()))
    data[position] = value
    decodes_or_says_why(bytes(data))


def test_a_huge_wav_is_refused_from_its_header(tmp_path):
    """Issue 16: a 3 GB WAV was read whole (6.4 GB of memory) before being refused."""
    import resource
    import struct
    path = tmp_path / "huge.wav"
    data_bytes = 3 * 1024**3
    with open(path, "wb") as out:
        out.write(struct.pack("<4sI4s4sIHHIIHH4sI", b"RIFF", 36 + data_bytes, b"WAVE",
                              b"fmt ", 16, 1, 1, 16000, 32000, 2, 16, b"data", data_bytes))
        out.truncate(44 + data_bytes)               # sparse: no disk, no memory
    before = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    with pytest.raises(AudioError, match="100663 seconds long"):
        read_wav(path)
    grown_mb = (resource.getrusage(resource.RUSAGE_SELF).ru_maxrss - before) / 1024
    assert grown_mb < 100                            # a header's worth, not gigabytes


def test_a_format_chunk_after_the_audio_is_still_found(tmp_path):
    import struct
    audio = (np.sin(np.arange(1600) / 5.0) * 8000).astype("<i2").tobytes()
    fmt = struct.pack("<HHIIHH", 1, 1, 16000, 32000, 2, 16)
    body = b"WAVE" + b"data" + struct.pack("<I", len(audio)) + audio + b"fmt " + \
        struct.pack("<I", 16) + fmt
    path = tmp_path / "late_fmt.wav"
    path.write_bytes(b"RIFF" + struct.pack("<I", len(body)) + body)
    assert len(read_wav(path)) == 1600
