"""Reading speech: WAV (PCM 8-32-bit, float, mu-law, A-law, ADPCM, RF64), FLAC, OGG, MP3, arrays in
memory, stereo, 8-48 kHz, a stream of blocks at a microphone's rate; and one clear error naming the
file for what cannot be read."""

import shutil
import subprocess

import numpy as np
import pytest

from fdl_addon.engine.errors import AudioError
from fdl_addon.engine.lipsync.audio import StreamResampler, audio_of, read_audio

pytestmark = pytest.mark.skipif(not (shutil.which("espeak-ng") and shutil.which("sox")),
                                reason="needs espeak-ng and sox")


@pytest.fixture(scope="module")
def speech(tmp_path_factory):
    """A short espeak-ng clip at 22.05 kHz and its 16 kHz reference samples."""
    tmp = tmp_path_factory.mktemp("audio")
    src = tmp / "src.wav"
    subprocess.run(["espeak-ng", "-v", "en-us", "-w", str(src), "maybe five boxes"], check=True)
    ref = tmp / "ref.wav"
    subprocess.run(["sox", str(src), "-r", "16000", str(ref)], check=True)
    return tmp, src, read_audio(ref).samples


@pytest.mark.parametrize("sox_args", [
    ["-b", "8", "-e", "unsigned-integer"], ["-b", "16"], ["-b", "24"], ["-b", "32"],
    ["-b", "32", "-e", "floating-point"], ["-b", "64", "-e", "floating-point"],
    ["-b", "16", "-c", "2"], ["-b", "16", "-r", "8000"], ["-b", "24", "-r", "48000", "-c", "2"],
    ["-b", "32", "-e", "floating-point", "-r", "44100"], ["-e", "mu-law"], ["-e", "a-law"],
    ["-e", "ima-adpcm"], ["-e", "ms-adpcm"],
], ids=lambda a: "-".join(a))
def test_formats_decode_to_the_same_16k_signal(speech, sox_args):
    tmp, src, ref = speech
    out = tmp / ("f" + "".join(sox_args).replace("-", "_") + ".wav")
    subprocess.run(["sox", str(src), *sox_args, str(out)], check=True)
    audio = read_audio(out)
    assert audio.rate == 16000
    adpcm = "adpcm" in sox_args[-1]                 # pads its last block of up to 2048 samples
    assert abs(len(audio.samples) - len(ref)) <= (1500 if adpcm else 2)
    n = min(len(ref), len(audio.samples))
    corr = np.corrcoef(audio.samples[:n], ref[:n])[0, 1]
    assert corr > (0.95 if "8000" in sox_args or adpcm else 0.995)
    assert np.max(np.abs(audio.samples)) <= 1.0


def _wav_header(data_bytes: int, rate=16000, bits=16, channels=1, tag=1) -> bytes:
    import struct
    block = channels * bits // 8
    fmt = struct.pack("<HHIIHH", tag, channels, rate, rate * block, block, bits)
    return (b"RIFF" + struct.pack("<I", 36 + data_bytes) + b"WAVE" + b"fmt " + struct.pack("<I", 16) + fmt
            + b"data" + struct.pack("<I", data_bytes))


@pytest.mark.parametrize("name, content, message", [
    ("text.wav", b"this is not audio at all\n", "not a WAV"),
    ("empty.wav", b"", "empty"),
    ("header_only.wav", _wav_header(0), "no audio samples"),
    ("truncated.wav", _wav_header(32000) + b"\1\0" * 4000, "truncated"),
    ("silent.wav", _wav_header(32000) + b"\0" * 32000, "silent"),
    ("text.flac", b"fLaC but nothing after", "not an audio file"),
    ("movie.mp4", b"\0\0\0\x18ftypmp42" + b"\0" * 64, "not an audio file"),
    ("slow.wav", _wav_header(800, rate=4000) + b"\1\2" * 400, "sample rate"),
])
def test_bad_files_give_one_clear_error_naming_the_file(tmp_path, name, content, message):
    path = tmp_path / name
    path.write_bytes(content)
    with pytest.raises(AudioError, match=message) as err:
        read_audio(path)
    assert str(path) in str(err.value)


def test_a_file_cut_in_half_is_truncated(speech, tmp_path):
    _, src, _ = speech
    data = src.read_bytes()
    cut = tmp_path / "cut.wav"
    cut.write_bytes(data[:len(data) // 2])
    with pytest.raises(AudioError, match="truncated"):
        read_audio(cut)


def test_missing_file(tmp_path):
    with pytest.raises(AudioError, match="cannot read"):
        read_audio(tmp_path / "nope.wav")


def _correlation(a: np.ndarray, b: np.ndarray) -> float:
    n = min(len(a), len(b))
    return float(np.corrcoef(a[:n], b[:n])[0, 1])


@pytest.mark.parametrize("suffix, subtype, least", [
    (".flac", "PCM_16", 0.995), (".flac", "PCM_24", 0.995), (".ogg", "VORBIS", 0.9), (".ogg", "OPUS", 0.8),
    (".mp3", "MPEG_LAYER_III", 0.9), (".aiff", "PCM_16", 0.995), (".wav", "RF64", 0.995),
])
def test_compressed_containers_decode_to_the_same_signal(speech, suffix, subtype, least):
    """libsndfile writes the file (lossy codecs included); the decoded signal keeps the speech
    waveform, and its length is within a codec's padding of the reference."""
    import soundfile

    tmp, src, ref = speech
    x, rate = soundfile.read(str(src), dtype="float32")
    out = tmp / f"speech_{subtype.lower()}{suffix}"
    if subtype == "RF64":
        soundfile.write(str(out), x, rate, subtype="PCM_16", format="RF64")
    elif subtype == "OPUS":                         # Opus runs at 8/12/16/24/48 kHz only
        soundfile.write(str(out), _upsampled(x, rate, 48000), 48000, subtype=subtype)
    else:
        soundfile.write(str(out), x, rate, subtype=subtype)
    audio = read_audio(out)
    assert audio.rate == 16000
    assert abs(len(audio.samples) - len(ref)) <= 0.08 * 16000
    lag = _best_lag(audio.samples, ref)
    assert _correlation(audio.samples[lag:], ref) > least


def _upsampled(x: np.ndarray, rate: int, to: int) -> np.ndarray:
    t = np.arange(int(len(x) * to / rate)) / to
    return np.interp(t, np.arange(len(x)) / rate, x).astype(np.float32)


def _best_lag(x: np.ndarray, ref: np.ndarray, most: int = 1200) -> int:
    """Samples of codec delay at the start of ``x`` (0..most) that best line it up with ``ref``."""
    n = min(len(x), len(ref)) - most
    scores = [float(np.dot(x[k:k + n], ref[:n])) for k in range(0, most + 1)]
    return int(np.argmax(scores))


@pytest.mark.parametrize("dtype", ["int16", "float32", "uint8", "int32"])
def test_samples_in_memory_stereo_any_type(speech, dtype):
    tmp, src, ref = speech
    import soundfile

    x, rate = soundfile.read(str(src), dtype="float64")
    stereo = np.stack([x, 0.5 * x], axis=1)
    if dtype.startswith("int") or dtype == "uint8":
        info = np.iinfo(dtype)
        middle, half = (int(info.max) + int(info.min) + 1) / 2, (int(info.max) - int(info.min) + 1) / 2
        stereo = np.clip(np.round(stereo * half + middle), info.min, info.max).astype(dtype)
    else:
        stereo = stereo.astype(dtype)
    audio = audio_of(stereo, rate)
    assert audio.rate == 16000 and audio.source_channels == 2
    assert _correlation(audio.samples, ref) > (0.95 if dtype == "uint8" else 0.995)
    assert 0.6 < np.max(np.abs(audio.samples)) / np.max(np.abs(ref)) < 0.9      # the mean of 1 and 0.5


def test_samples_in_memory_bad_shape():
    with pytest.raises(AudioError, match="samples"):
        audio_of(np.zeros((2, 3, 4)), 16000)


@pytest.mark.parametrize("rate", [48000, 44100, 22050, 8000])
def test_a_stream_in_blocks_of_any_length_is_resampled_as_a_file_is(speech, tmp_path, rate):
    """A microphone's blocks at its own rate: the same 16 kHz signal as the whole recording read at
    once (the same filter), close to sox's, and never more than the filter's half-width behind."""
    tmp, src, ref = speech
    made = tmp_path / f"at{rate}.wav"
    subprocess.run(["sox", str(src), "-r", str(rate), "-b", "32", "-e", "floating-point", str(made)], check=True)
    import soundfile

    x, _ = soundfile.read(str(made), dtype="float32")
    whole = audio_of(x, rate).samples
    stream = StreamResampler(rate)
    rng = np.random.default_rng(rate)
    cuts = np.cumsum(rng.integers(1, 1500, size=len(x) // 100))
    blocks = [stream.push(b) for b in np.split(x, cuts[cuts < len(x)])]
    got = np.concatenate(blocks)
    assert len(whole) - 32 <= len(got) <= len(whole)          # under 2 ms behind
    n = len(got)
    assert np.max(np.abs((got - got.mean()) - (whole[:n] - whole[:n].mean()))) < 1e-4
    if rate >= 16000:
        assert _correlation(got, ref) > 0.99
