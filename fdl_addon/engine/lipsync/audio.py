"""Reading speech recordings: WAV, FLAC, OGG, MP3 (or samples) -> mono 16 kHz float samples.

WAVs go through our own RIFF parser (the standard ``wave`` module knows neither float nor
extensible WAVs): 8-bit unsigned, 16/24/32-bit signed and 32/64-bit float samples, decoded straight
from a memory map. Every other container -- FLAC, OGG (Vorbis, Opus), MP3, AIFF, ... -- is decoded
by libsndfile through the ``soundfile`` package (its wheels ship the library). Any number of
channels (mixed down to mono), 8-192 kHz. Samples are read block by block and resampled with a
windowed-sinc polyphase filter, so memory stays proportional to the 16 kHz result (about 38 MB for
ten minutes) whatever the source format. Files that cannot be decoded, are empty, truncated or
silent raise :class:`AudioError` naming the file.
"""

from __future__ import annotations

import os
import struct
from dataclasses import dataclass
from functools import lru_cache
from math import gcd
from pathlib import Path

import numpy as np
from numpy.lib.stride_tricks import as_strided

from ..errors import AudioError
from ..limits import MAX_SCENE_SECONDS
from ..native import quiet_stderr
from .chunking import frame_energy

#: The rate PocketSphinx's US-English acoustic model expects.
ALIGN_RATE = 16000
MIN_RATE, MAX_RATE = 8000, 192000
#: A recording whose loudest 20 ms stays below this level (dB full scale) counts as silent.
SILENCE_DBFS = -60.0

_PCM, _FLOAT, _EXTENSIBLE = 1, 3, 0xFFFE
_BLOCK = 1 << 15          # output samples per resampling block
_ZEROS = 12               # sinc zero crossings on each side of the resampling kernel


@dataclass(frozen=True)
class WavFormat:
    """What a WAV header says about its samples."""

    encoding: int          # _PCM, _FLOAT or a compressed format's tag
    channels: int
    rate: int
    bits: int              # container bits per sample
    data_offset: int
    n_frames: int

    @property
    def frame_bytes(self) -> int:
        return self.channels * self.bits // 8


@dataclass(frozen=True, eq=False)
class Audio:
    """A recording as the aligner needs it: mono float32 samples in [-1, 1] at ``rate``."""

    samples: np.ndarray
    rate: int
    path: Path
    source_rate: int
    source_channels: int

    @property
    def duration(self) -> float:
        return len(self.samples) / self.rate


def _fail(path, message: str) -> AudioError:
    return AudioError(message, path)


def read_header(path: str | os.PathLike) -> WavFormat:
    """Parse the RIFF chunks of a WAV file; AudioError for anything we cannot decode. A compressed
    encoding (``encoding`` not PCM or float) is returned unchecked, for libsndfile to decode."""
    try:
        size = os.path.getsize(path)
        with open(path, "rb") as fh:
            head = fh.read(12)
            if size == 0:
                raise _fail(path, "the file is empty")
            if len(head) < 12 or head[:4] not in (b"RIFF", b"RF64") or head[8:12] != b"WAVE":
                raise _fail(path, "not a WAV file (no RIFF/WAVE header)")
            fmt = data = None
            pos = 12
            while pos + 8 <= size:
                fh.seek(pos)
                chunk_id, chunk_size = struct.unpack("<4sI", fh.read(8))
                if chunk_id == b"fmt ":
                    fmt = fh.read(min(chunk_size, 40))
                elif chunk_id == b"data":
                    data = (pos + 8, chunk_size)
                    if fmt is not None:
                        break
                pos += 8 + chunk_size + (chunk_size & 1)
    except OSError as exc:
        raise _fail(path, f"cannot read file: {exc.strerror}") from None
    if fmt is None or len(fmt) < 16:
        raise _fail(path, "no format ('fmt ') chunk: not a usable WAV file")
    if data is None:
        raise _fail(path, "no 'data' chunk: the file holds no audio (truncated?)")
    tag, channels, rate, _, _, bits = struct.unpack("<HHIIHH", fmt[:16])
    if tag == _EXTENSIBLE:
        if len(fmt) < 40:
            raise _fail(path, "truncated extensible format chunk")
        tag = struct.unpack("<H", fmt[24:26])[0]
    if tag not in (_PCM, _FLOAT):               # left to libsndfile (mu-law, A-law, ADPCM, ...)
        return WavFormat(tag, channels, rate, bits, 0, 0)
    if (tag == _PCM and bits not in (8, 16, 24, 32)) or (tag == _FLOAT and bits not in (32, 64)):
        kind = "PCM" if tag == _PCM else "float"
        raise _fail(path, f"unsupported sample size: {bits}-bit {kind}")
    if channels < 1:
        raise _fail(path, "the format chunk declares no channels")
    if not MIN_RATE <= rate <= MAX_RATE:
        raise _fail(path, f"sample rate {rate} Hz is outside the supported {MIN_RATE}-{MAX_RATE} Hz")
    offset, declared = data
    available = size - offset
    if declared in (0, 0xFFFFFFFF) and available > 0:
        declared = available               # streaming writers leave the size unset
    if declared > available:
        frame = channels * bits // 8
        raise _fail(path, f"truncated: the header promises {declared // frame / rate:.2f} s of audio, "
                          f"the file holds {max(available, 0) // frame / rate:.2f} s")
    n_frames = declared // (channels * bits // 8)
    if n_frames == 0:
        raise _fail(path, "the file contains no audio samples")
    return WavFormat(tag, channels, rate, bits, offset, n_frames)


def _decode(raw: np.ndarray, fmt: WavFormat) -> np.ndarray:
    """Interleaved little-endian bytes -> mono float64 in [-1, 1] (channels averaged)."""
    if fmt.encoding == _FLOAT:
        x = raw.view("<f4" if fmt.bits == 32 else "<f8").astype(np.float64)
        x[~np.isfinite(x)] = 0.0
    elif fmt.bits == 8:
        x = (raw.astype(np.float64) - 128.0) / 128.0
    elif fmt.bits == 16:
        x = raw.view("<i2") / 32768.0
    elif fmt.bits == 24:
        b = raw.reshape(-1, 3).astype(np.int32)
        v = b[:, 0] | (b[:, 1] << 8) | (b[:, 2] << 16)
        x = np.where(v >= 1 << 23, v - (1 << 24), v) / float(1 << 23)
    else:
        x = raw.view("<i4") / 2147483648.0
    if fmt.channels > 1:
        x = x.reshape(-1, fmt.channels).mean(axis=1)
    return x


class _Source:
    """Random access to the decoded mono samples of a recording, zero outside it: ``rate``,
    ``channels``, ``n_frames`` and ``read(start, stop)``."""

    rate: int
    channels: int
    n_frames: int

    def _decoded(self, lo: int, hi: int) -> np.ndarray:
        raise NotImplementedError

    def read(self, start: int, stop: int) -> np.ndarray:
        lo, hi = max(start, 0), min(stop, self.n_frames)
        out = np.zeros(stop - start)
        if hi > lo:
            x = self._decoded(lo, hi)
            out[lo - start:lo - start + len(x)] = x
        return out


class _WavSource(_Source):
    def __init__(self, path, fmt: WavFormat):
        self.fmt, self.rate, self.channels, self.n_frames = fmt, fmt.rate, fmt.channels, fmt.n_frames
        self.bytes = np.memmap(path, dtype=np.uint8, mode="r", offset=fmt.data_offset,
                               shape=(fmt.n_frames * fmt.frame_bytes,))

    def _decoded(self, lo: int, hi: int) -> np.ndarray:
        fb = self.fmt.frame_bytes
        return _decode(np.array(self.bytes[lo * fb:hi * fb]), self.fmt)


class _SoundFileSource(_Source):
    """A recording libsndfile decodes (the file stays open while the source lives)."""

    def __init__(self, path: Path):
        try:
            import soundfile
        except ImportError:
            raise _fail(path, "not a WAV file, and the soundfile package that decodes FLAC, OGG and MP3 "
                              "is not installed") from None
        try:
            with quiet_stderr():             # libmpg123 notes every resync of a damaged MP3 there
                self.file = soundfile.SoundFile(str(path))
        except (soundfile.LibsndfileError, RuntimeError, TypeError) as exc:
            reason = getattr(exc, "error_string", str(exc)).rstrip(".")
            raise _fail(path, f"not an audio file this tool can decode (WAV, FLAC, OGG, MP3, AIFF): {reason}") from None
        self.rate, self.channels = int(self.file.samplerate), int(self.file.channels)
        self.n_frames = max(int(self.file.frames), 0)
        self.errors = (soundfile.LibsndfileError, RuntimeError)
        if not MIN_RATE <= self.rate <= MAX_RATE:
            raise _fail(path, f"sample rate {self.rate} Hz is outside the supported {MIN_RATE}-{MAX_RATE} Hz")
        if self.n_frames == 0:
            raise _fail(path, "the file contains no audio samples")
        self.path = path

    def _decoded(self, lo: int, hi: int) -> np.ndarray:
        try:
            with quiet_stderr():
                if self.file.tell() != lo:
                    self.file.seek(lo)
                x = self.file.read(hi - lo, dtype="float64", always_2d=True)
        except self.errors as exc:
            raise _fail(self.path, f"cannot decode the audio: {exc}") from None
        x[~np.isfinite(x)] = 0.0
        return x.mean(axis=1)


@lru_cache(maxsize=8)
def _kernel(up: int, down: int) -> tuple[np.ndarray, int]:
    """Polyphase windowed-sinc taps (phases, 2K) for resampling by up/down, and K."""
    cutoff = min(1.0, up / down) * 0.92                # leave room for the transition band
    half = int(np.ceil(_ZEROS / cutoff))
    phases = up if up <= 4096 else 4096
    frac = np.arange(phases)[:, None] / phases        # output position minus the base input index
    offsets = np.arange(-half + 1, half + 1)[None, :]
    dist = offsets - frac
    window = np.i0(8.0 * np.sqrt(np.clip(1.0 - (dist / half) ** 2, 0.0, 1.0))) / np.i0(8.0)
    taps = cutoff * np.sinc(cutoff * dist) * window
    taps /= taps.sum(axis=1, keepdims=True)
    return taps.astype(np.float32), half


def _phase_row(taps: np.ndarray, phase, up: int):
    """The row of ``taps`` for output phase ``phase`` (of ``up``; rows are capped at 4096)."""
    return phase * len(taps) // up if up > len(taps) else phase


class StreamResampler:
    """The polyphase filter of :func:`read_audio` on a stream: blocks of mono samples at
    ``rate_in`` in (any length), the samples at ``rate_out`` whose inputs have all arrived out
    (the filter's half-width late: under 2 ms)."""

    def __init__(self, rate_in: int, rate_out: int = ALIGN_RATE):
        g = gcd(int(rate_in), int(rate_out))
        self.up, self.down = int(rate_out) // g, int(rate_in) // g
        self._taps, self._half = _kernel(self.up, self.down)
        self._offsets = np.arange(-self._half + 1, self._half + 1)
        self._held = np.zeros(self._half - 1, np.float32)     # inputs before the first are silence
        self._first = -(self._half - 1)                        # input index of self._held[0]
        self._next = 0                                         # the next output's index

    def push(self, block: np.ndarray) -> np.ndarray:
        held = np.concatenate([self._held, np.asarray(block, np.float32).ravel()])
        end = self._first + len(held)                          # inputs [first, end) are here
        # Output n needs inputs up to (n * down) // up + half.
        last = ((end - self._half) * self.up - 1) // self.down
        n = np.arange(self._next, max(self._next, last + 1))
        base = n * self.down // self.up
        rows = self._taps[_phase_row(self._taps, n * self.down % self.up, self.up)]
        out = np.einsum("ij,ij->i", held[base[:, None] + self._offsets - self._first], rows)
        self._next += len(n)
        keep = self._next * self.down // self.up - self._half + 1 - self._first
        self._held, self._first = held[keep:], self._first + keep
        return out.astype(np.float32)


def _resampled(source: _Source, rate_in: int, rate_out: int) -> np.ndarray:
    n_in = source.n_frames
    if rate_in == rate_out:
        return np.concatenate([source.read(a, min(a + _BLOCK, n_in)).astype(np.float32)
                               for a in range(0, n_in, _BLOCK)])
    g = gcd(rate_in, rate_out)
    up, down = rate_out // g, rate_in // g
    taps, half = _kernel(up, down)
    n_out = int(n_in * up // down)
    out = np.empty(n_out, dtype=np.float32)
    # Outputs n and n + up share a phase and their inputs lie ``down`` apart, so each residue of n
    # modulo ``up`` is one strided view of the input times one row of taps.
    block = up * max(1, (_BLOCK << 3) // up)        # about a quarter of a million outputs
    for a in range(0, n_out, block):
        m = min(block, n_out - a)
        first = (a * down) // up - half + 1
        x = source.read(first, ((a + m - 1) * down) // up + half + 1 + down).astype(np.float32)
        for r in range(min(up, m)):
            n = a + r
            phase = (n * down) % up
            row = taps[_phase_row(taps, phase, up)]
            count = (m - r + up - 1) // up
            start = (n * down) // up - half + 1 - first
            view = as_strided(x[start:], shape=(count, 2 * half), strides=(down * x.itemsize, x.itemsize))
            out[n:a + m:up] = np.einsum("ij,j->i", view, row)    # (no BLAS: its threads spin)
    return out


def _is_wav(path: Path) -> bool:
    try:
        with open(path, "rb") as fh:
            head = fh.read(12)
    except OSError as exc:
        raise _fail(path, f"cannot read file: {exc.strerror}") from None
    if not head:
        raise _fail(path, "the file is empty")
    if head[:4] == b"RF64":                     # 64-bit WAV: libsndfile reads it
        return False
    return head[:4] == b"RIFF" and head[8:12] == b"WAVE" or path.suffix.lower() == ".wav"


def _source(path: Path) -> _Source:
    source = None
    if _is_wav(path):
        fmt = read_header(path)
        if fmt.encoding in (_PCM, _FLOAT):
            source = _WavSource(path, fmt)
    source = source or _SoundFileSource(path)
    if source.n_frames > MAX_SCENE_SECONDS * source.rate:     # before any allocation (a lying header too)
        raise _fail(path, f"the recording lasts {source.n_frames / source.rate:.0f} s; the limit is "
                          f"{MAX_SCENE_SECONDS} s")
    return source


def duration(path: str | os.PathLike) -> float:
    """The recording's length in seconds, from its header (nothing is decoded)."""
    source = _source(Path(path))
    return source.n_frames / source.rate


def read_audio(path: str | os.PathLike, rate: int = ALIGN_RATE) -> Audio:
    """The recording at ``path`` as mono float32 at ``rate``, DC removed; AudioError if unusable."""
    path = Path(path)
    source = _source(path)
    return _finished(_resampled(source, source.rate, rate), rate, path, source.rate, source.channels)


def audio_of(samples: np.ndarray, rate: int, name: str = "<samples>") -> Audio:
    """Samples already in memory (mono, or frames x channels; any numeric type, floats in [-1, 1])
    as the aligner's :class:`Audio`."""
    x = np.asarray(samples)
    if x.ndim not in (1, 2) or x.size == 0:
        raise _fail(name, "samples must be a non-empty 1-D (mono) or 2-D (frames x channels) array")
    if not MIN_RATE <= int(rate) <= MAX_RATE:
        raise _fail(name, f"sample rate {rate} Hz is outside the supported {MIN_RATE}-{MAX_RATE} Hz")
    if np.issubdtype(x.dtype, np.integer):
        info = np.iinfo(x.dtype)
        middle, half = (int(info.max) + int(info.min) + 1) / 2, (int(info.max) - int(info.min) + 1) / 2
        x = (x.astype(np.float64) - middle) / half
    else:
        x = x.astype(np.float64)
    x[~np.isfinite(x)] = 0.0
    x = x.mean(axis=1) if x.ndim == 2 else x
    source = _ArraySource(x, int(rate))
    return _finished(_resampled(source, source.rate, ALIGN_RATE), ALIGN_RATE, Path(name), int(rate),
                     1 if np.ndim(samples) == 1 else np.shape(samples)[1])


class _ArraySource(_Source):
    def __init__(self, samples: np.ndarray, rate: int):
        self.samples, self.rate, self.channels, self.n_frames = samples, rate, 1, len(samples)

    def _decoded(self, lo: int, hi: int) -> np.ndarray:
        return self.samples[lo:hi]


def _finished(samples: np.ndarray, rate: int, path: Path, source_rate: int, channels: int) -> Audio:
    if len(samples) == 0:
        raise _fail(path, "the file contains no audio samples")
    samples -= samples.mean(dtype=np.float64)
    loudest = peak_level(samples, rate)
    if loudest < SILENCE_DBFS:
        raise _fail(path, f"the recording is silent (loudest level {loudest:.0f} dBFS)")
    return Audio(samples, rate, path, source_rate, channels)


def peak_level(samples: np.ndarray, rate: int, window: float = 0.02) -> float:
    """Level of the loudest ``window``-long stretch, in dB full scale."""
    n = max(1, int(rate * window))
    if len(samples) < n:
        rms = float(np.sqrt(np.mean(np.square(samples, dtype=np.float64))))
    else:
        rms = float(np.sqrt(frame_energy(samples, n).max()))
    return 20.0 * np.log10(max(rms, 1e-12))


def pcm_gain(samples: np.ndarray) -> float:
    """Gain that brings a quiet (or clipping float) recording to a usable 16-bit level."""
    peak = max(float(samples.max()), -float(samples.min())) if len(samples) else 0.0   # (no |x| copy)
    return 0.9 / peak if peak > 0 and (peak < 0.25 or peak > 1.0) else 1.0


def to_pcm16(samples: np.ndarray, gain: float = 1.0) -> bytes:
    """Samples as 16-bit little-endian PCM bytes, as PocketSphinx reads them."""
    return np.clip(np.round(samples * (gain * 32767.0)), -32768, 32767).astype("<i2").tobytes()
