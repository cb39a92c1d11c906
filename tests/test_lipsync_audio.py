"""WAV reading: PCM 8/16/24/32-bit, float, stereo, 8-48 kHz, and one clear error for bad files."""

import shutil
import subprocess

import numpy as np
import pytest

from fdl_addon.engine.errors import AudioError
from fdl_addon.engine.lipsync.audio import read_wav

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
    return tmp, src, read_wav(ref).samples


@pytest.mark.parametrize("sox_args", [
    ["-b", "8", "-e", "unsigned-integer"], ["-b", "16"], ["-b", "24"], ["-b", "32"],
    ["-b", "32", "-e", "floating-point"], ["-b", "64", "-e", "floating-point"],
    ["-b", "16", "-c", "2"], ["-b", "16", "-r", "8000"], ["-b", "24", "-r", "48000", "-c", "2"],
    ["-b", "32", "-e", "floating-point", "-r", "44100"],
], ids=lambda a: "-".join(a))
def test_formats_decode_to_the_same_16k_signal(speech, sox_args):
    tmp, src, ref = speech
    out = tmp / ("f" + "".join(sox_args).replace("-", "_") + ".wav")
    subprocess.run(["sox", str(src), *sox_args, str(out)], check=True)
    audio = read_wav(out)
    assert audio.rate == 16000
    assert abs(len(audio.samples) - len(ref)) <= 2
    n = min(len(ref), len(audio.samples))
    corr = np.corrcoef(audio.samples[:n], ref[:n])[0, 1]
    assert corr > (0.95 if "8000" in sox_args else 0.995)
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
    ("ulaw.wav", _wav_header(8000, bits=8, tag=7) + b"\x7f" * 8000, "mu-law"),
    ("slow.wav", _wav_header(800, rate=4000) + b"\1\2" * 400, "sample rate"),
])
def test_bad_files_give_one_clear_error_naming_the_file(tmp_path, name, content, message):
    path = tmp_path / name
    path.write_bytes(content)
    with pytest.raises(AudioError, match=message) as err:
        read_wav(path)
    assert str(path) in str(err.value)


def test_a_file_cut_in_half_is_truncated(speech, tmp_path):
    _, src, _ = speech
    data = src.read_bytes()
    cut = tmp_path / "cut.wav"
    cut.write_bytes(data[:len(data) // 2])
    with pytest.raises(AudioError, match="truncated"):
        read_wav(cut)


def test_missing_file(tmp_path):
    with pytest.raises(AudioError, match="cannot read"):
        read_wav(tmp_path / "nope.wav")
