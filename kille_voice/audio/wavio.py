"""WAV files in and out, normalised to what the recognisers take: int16, 16 kHz, mono.

The RIFF chunks are parsed here rather than with the stdlib ``wave`` module because
``wave`` refuses 32-bit float files and reads header sizes on trust; a file handed in by a
user (or a fuzzer) must either decode or raise ``AudioError`` with one sentence, and a
header that claims gigabytes must never make us allocate them.
"""

from __future__ import annotations

import io
import os
import struct
from math import gcd
from pathlib import Path
from typing import BinaryIO

import numpy as np

from kille_voice.errors import AudioError

TARGET_RATE = 16000
MAX_SECONDS = 600.0                 # a spoken command is seconds long; refuse hour-long files
MAX_CHANNELS = 8
RATE_RANGE = (1000, 384000)
# A WAV file has a handful of chunks (fmt, data, LIST, fact, ...); a file of thousands of
# empty chunks is not audio, and walking it would only cost time.
MAX_CHUNKS = 1000

_PCM, _FLOAT, _EXTENSIBLE = 0x0001, 0x0003, 0xFFFE
# A streaming writer that cannot seek back leaves the data size as a placeholder.
_UNKNOWN_SIZES = (0, 0xFFFFFFFF)


def read_wav(path: str | Path, max_seconds: float = MAX_SECONDS) -> np.ndarray:
    """Read a PCM or float WAV file as int16 samples at 16 kHz, mono."""
    samples, rate = read_wav_native(path, max_seconds=max_seconds)
    return to_pcm16k(samples, rate)


def read_wav_native(path: str | Path, max_seconds: float = MAX_SECONDS) -> tuple[np.ndarray, int]:
    """Read a WAV file as float32 samples in [-1, 1], shape (frames, channels), and its rate.

    The header is read first and the audio only once its length is known to be within
    ``max_seconds``: a 3 GB file is refused after reading a few dozen bytes (issue 16: it
    used to be read completely, 6.4 GB of memory, before "...100663 seconds long").
    """
    p = Path(path)
    try:
        with open(p, "rb") as handle:
            size = os.fstat(handle.fileno()).st_size
            return _read_riff(handle, size, str(p), max_seconds)
    except FileNotFoundError:
        raise AudioError(f"{p} does not exist.") from None
    except IsADirectoryError:
        raise AudioError(f"{p} is a directory, not a WAV file.") from None
    except OSError as exc:
        raise AudioError(f"{p} cannot be read ({exc.strerror or exc}).") from None


def decode_wav(data: bytes, name: str = "the audio", max_seconds: float = MAX_SECONDS
               ) -> tuple[np.ndarray, int]:
    """Decode the bytes of a WAV file; see ``read_wav_native``."""
    return _read_riff(io.BytesIO(data), len(data), name, max_seconds)


def _read_riff(handle: BinaryIO, total: int, name: str, max_seconds: float
               ) -> tuple[np.ndarray, int]:
    """Walk the RIFF chunks of a seekable file, reading only headers until the audio."""
    if total == 0:
        raise AudioError(f"{name} is empty.")
    head = handle.read(12)
    if len(head) < 12 or head[:4] not in (b"RIFF", b"RIFX") or head[8:12] != b"WAVE":
        raise AudioError(f"{name} is not a WAV file.")
    if head[:4] == b"RIFX":
        raise AudioError(f"{name} is a big-endian WAV file, which is not supported.")
    fmt = None
    data_at: tuple[int, int] | None = None     # (offset, size) of the audio
    pos = 12
    for _ in range(MAX_CHUNKS):
        if pos + 8 > total:
            break
        handle.seek(pos)
        chunk = handle.read(8)
        chunk_id = chunk[:4]
        (size,) = struct.unpack_from("<I", chunk, 4)
        body = pos + 8
        if chunk_id == b"fmt ":
            if size < 16 or body + size > total or size > 1024:
                raise AudioError(f"{name} has a truncated format header.")
            fmt = _parse_format(handle.read(size), name)
        elif chunk_id == b"data":
            available = total - body
            if size in _UNKNOWN_SIZES:
                size = available
            elif size > available:
                raise AudioError(f"{name} is truncated: it declares {size} bytes of audio "
                                 f"but holds {available}.")
            data_at = (body, size)
            if fmt is not None:
                break
        pos = body + size + (size & 1)   # chunks are word-aligned
    if fmt is None:
        raise AudioError(f"{name} has no format header, so it is not a usable WAV file.")
    if data_at is None:
        raise AudioError(f"{name} has no audio data.")
    tag, channels, rate, bits = fmt
    frame_bytes = channels * bits // 8
    frames = data_at[1] // frame_bytes
    if frames == 0:
        raise AudioError(f"{name} holds no audio samples.")
    if frames / rate > max_seconds:
        raise AudioError(f"{name} is {frames / rate:.0f} seconds long; the limit is "
                         f"{max_seconds:.0f} seconds.")
    handle.seek(data_at[0])
    payload = handle.read(frames * frame_bytes)
    if len(payload) < frames * frame_bytes:
        raise AudioError(f"{name} is truncated.")
    samples = _decode_samples(payload, tag, bits)
    samples = samples.reshape(frames, channels)
    if not np.all(np.isfinite(samples)):
        raise AudioError(f"{name} contains invalid (NaN or infinite) float samples.")
    return samples, rate


def _parse_format(fmt: bytes, name: str) -> tuple[int, int, int, int]:
    tag, channels, rate, _byte_rate, _align, bits = struct.unpack_from("<HHIIHH", fmt)
    if tag == _EXTENSIBLE:
        if len(fmt) < 40:
            raise AudioError(f"{name} has a truncated extensible format header.")
        (tag,) = struct.unpack_from("<H", fmt, 24)   # first two bytes of the sub-format GUID
    if tag not in (_PCM, _FLOAT):
        raise AudioError(f"{name} is compressed (format {tag:#06x}); only PCM and float WAV "
                         "files are supported.")
    if not 1 <= channels <= MAX_CHANNELS:
        raise AudioError(f"{name} claims {channels} channels; 1 to {MAX_CHANNELS} are supported.")
    if not RATE_RANGE[0] <= rate <= RATE_RANGE[1]:
        raise AudioError(f"{name} claims a sample rate of {rate} Hz, which is not a real "
                         "audio rate.")
    allowed = (32,) if tag == _FLOAT else (8, 16, 24, 32)
    if bits not in allowed:
        kind = "float" if tag == _FLOAT else "integer"
        raise AudioError(f"{name} uses {bits}-bit {kind} samples, which are not supported.")
    return tag, channels, rate, bits


def _decode_samples(raw: bytes, tag: int, bits: int) -> np.ndarray:
    if tag == _FLOAT:
        return np.frombuffer(raw, "<f4").astype(np.float32)
    if bits == 8:                       # 8-bit WAV is unsigned, centred on 128
        return (np.frombuffer(raw, np.uint8).astype(np.float32) - 128.0) / 128.0
    if bits == 16:
        return np.frombuffer(raw, "<i2").astype(np.float32) / 32768.0
    if bits == 24:
        b = np.frombuffer(raw, np.uint8).reshape(-1, 3).astype(np.int32)
        value = b[:, 0] | (b[:, 1] << 8) | (b[:, 2] << 16)
        value = np.where(value >= 1 << 23, value - (1 << 24), value)
        return value.astype(np.float32) / float(1 << 23)
    return (np.frombuffer(raw, "<i4").astype(np.float64) / float(1 << 31)).astype(np.float32)


def to_pcm16k(samples: np.ndarray, rate: int) -> np.ndarray:
    """Down-mix float samples (frames[, channels]) and resample them to int16 at 16 kHz."""
    mono = samples.mean(axis=1) if samples.ndim == 2 else samples
    mono = resample(mono.astype(np.float64), rate, TARGET_RATE)
    return np.clip(np.round(mono * 32768.0), -32768, 32767).astype(np.int16)


def resample(signal: np.ndarray, from_rate: int, to_rate: int) -> np.ndarray:
    """Band-limited polyphase resampling (an anti-alias filter, not sample dropping)."""
    if from_rate == to_rate or len(signal) == 0:
        return signal
    from scipy.signal import resample_poly   # scipy arrives with scikit-learn

    g = gcd(int(from_rate), int(to_rate))
    return resample_poly(signal, to_rate // g, from_rate // g)


def write_wav(path: str | Path, samples: np.ndarray, rate: int = TARGET_RATE,
              bits: int = 16, float_format: bool = False) -> Path:
    """Write samples (int16, or float in [-1, 1]; shape (n,) or (n, channels)) as a WAV file.

    ``bits`` 8/16/24/32 for integer PCM; ``float_format`` writes 32-bit IEEE float.
    int16 written as 16-bit PCM is written as it is, sample for sample (through floats it
    came back up to 1 LSB off, and a take written for comparison with its file must not).
    The file is written to a temporary name and renamed, so a reader never sees half a file.
    """
    p = Path(path)
    given = np.asarray(samples)
    x = given.astype(np.float64) / 32768.0 if given.dtype == np.int16 else given.astype(np.float64)
    if x.ndim == 1:
        x = x[:, None]
    channels = x.shape[1]
    x = np.clip(x, -1.0, 1.0)
    if given.dtype == np.int16 and bits == 16 and not float_format:
        raw, tag = given.reshape(len(x), channels).astype("<i2").tobytes(), _PCM
    elif float_format:
        raw, tag, bits = x.astype("<f4").tobytes(), _FLOAT, 32
    elif bits == 8:
        raw, tag = np.clip(np.round(x * 127.0 + 128.0), 0, 255).astype(np.uint8).tobytes(), _PCM
    elif bits == 16:
        raw, tag = np.clip(np.round(x * 32767.0), -32768, 32767).astype("<i2").tobytes(), _PCM
    elif bits == 24:
        v = np.clip(np.round(x * 8388607.0), -8388608, 8388607).astype(np.int32).ravel()
        raw = np.stack([v & 0xFF, (v >> 8) & 0xFF, (v >> 16) & 0xFF], 1).astype(np.uint8).tobytes()
        tag = _PCM
    elif bits == 32:
        raw = np.round(x * 2147483647.0).astype("<i4").tobytes()
        tag = _PCM
    else:
        raise ValueError(f"bits must be 8, 16, 24 or 32, not {bits}")
    align = channels * bits // 8
    header = struct.pack("<4sI4s4sIHHIIHH4sI", b"RIFF", 36 + len(raw), b"WAVE", b"fmt ", 16,
                         tag, channels, rate, rate * align, align, bits, b"data", len(raw))
    tmp = p.with_name(p.name + ".part")
    tmp.write_bytes(header + raw + (b"\0" if len(raw) & 1 else b""))
    tmp.replace(p)
    return p


def rms_dbfs(pcm: np.ndarray) -> float:
    """Loudness of int16 samples in dB relative to full scale (-inf dB never returned: -120)."""
    if len(pcm) == 0:
        return -120.0
    rms = float(np.sqrt(np.mean((pcm.astype(np.float64) / 32768.0) ** 2)))
    return max(-120.0, 20.0 * np.log10(rms)) if rms > 0 else -120.0


def voiced_seconds(pcm: np.ndarray, threshold_dbfs: float = -40.0, frame_ms: int = 20,
                   rate: int = TARGET_RATE) -> float:
    """Seconds of frames louder than ``threshold_dbfs`` (a plain energy detector)."""
    n = rate * frame_ms // 1000
    frames = len(pcm) // n
    if frames == 0:
        return 0.0
    x = pcm[:frames * n].astype(np.float64).reshape(frames, n) / 32768.0
    energy = 10.0 * np.log10(np.mean(x ** 2, axis=1) + 1e-12)
    return float(np.count_nonzero(energy > threshold_dbfs)) * frame_ms / 1000.0


def is_silent(pcm: np.ndarray, threshold_dbfs: float = -40.0, min_voiced_s: float = 0.15) -> bool:
    """True when there is nothing to recognise: empty, or under 0.15 s of loud enough frames.

    The agent answers this with "I didn't hear anything" instead of running a recogniser.
    """
    return voiced_seconds(pcm, threshold_dbfs) < min_voiced_s


NOTHING_HEARD = "I didn't hear anything."


def periodic_seconds(pcm: np.ndarray, rate: int = TARGET_RATE, min_dbfs: float = -45.0,
                     threshold: float = 0.6) -> float:
    """Seconds of loud frames with a pitch-like periodicity (70-400 Hz): voiced speech.

    Noise, clicks, hum and coughs have loud frames but hardly any voiced ones, and speech
    always has some; a recogniser forced onto a grammar would otherwise turn them into a
    command. (Whispering has no voicing either, and is rejected too.)
    """
    frame, hop = 512, 256
    x = pcm.astype(np.float64) / 32768.0
    if len(x) < frame:
        return 0.0
    n = 1 + (len(x) - frame) // hop
    window = np.hanning(frame)
    frames = x[np.arange(frame)[None, :] + hop * np.arange(n)[:, None]]
    frames = (frames - frames.mean(axis=1, keepdims=True)) * window
    loud = 10.0 * np.log10(np.mean(frames ** 2, axis=1) + 1e-12) > min_dbfs
    lo, hi = rate // 400, rate // 70
    power = np.abs(np.fft.rfft(frames, 2 * frame)) ** 2
    ac = np.fft.irfft(power)[:, :hi]
    # divide out the window's own autocorrelation, which decays with the lag
    window_ac = np.correlate(window, window, "full")[frame - 1:frame - 1 + hi]
    ac = ac[:, lo:hi] / np.maximum(ac[:, :1], 1e-12) / (window_ac[lo:hi] / window_ac[0])
    voiced = loud & (ac.max(axis=1) > threshold)
    return float(np.count_nonzero(voiced)) * hop / rate
