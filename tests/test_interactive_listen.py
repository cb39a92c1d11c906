"""Live speech without hardware: real recordings played through the microphone's code path (blocks on
a queue, a worker thread, the streaming engine), at real-time pace or as fast as read; the
engine's synchronisation rules applied to the live mouth; a microphone that records only at its own
rate; the microphone failing with one line."""

from __future__ import annotations

import threading
import time
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

from fdl_addon.engine.cli import main
from fdl_addon.engine.errors import FDLInputError
from fdl_addon.engine.expressions import ExpressionDatabase
from fdl_addon.engine.fapfile import read_fap_file
from fdl_addon.engine.faps import MOUTH, columns
from fdl_addon.engine.interactive import audio_stream
from fdl_addon.engine.interactive import mouth_shapes as ms
from fdl_addon.engine.interactive import phone_mouth as pm
from fdl_addon.engine.interactive.audio_stream import FileAudio, Microphone
from fdl_addon.engine.interactive.listen import live_speech
from fdl_addon.engine.interactive.streaming import StreamingEngine
from fdl_addon.engine.lipsync.audio import read_audio
from fdl_addon.engine.lipsync.constraints import LIP_FAPS
from fdl_addon.engine.storyboard import ExpressionEntry

SET = Path(__file__).resolve().parents[1].parent / "shared" / "real-speech"
RATE, FPS = 16000, 25.0
MOUTH_COLS = columns(MOUTH)
JAW, UPPER, LOWER = 2, 3, 4                    # columns of FAPs 3 (open jaw), 4, 5 (inner mid lips)

pytestmark = pytest.mark.skipif(not SET.is_dir(), reason="needs the real-speech set in ../shared/real-speech")


def labels(name: str) -> list[tuple[float, float, str]]:
    rows = (SET / f"{name}.phn").read_text().split("\n")
    return [(int(a) / RATE, int(b) / RATE, p) for a, b, p in (r.split() for r in rows if r.strip())]


#: The utterances ending in a pause over 0.3 s (the issue's "pauses longer than 0.3 s").
NAMES = tuple(sorted(p.stem for p in SET.glob("*.phn")
                     if (lambda last: int(last[1]) - int(last[0]) > 0.3 * RATE)(p.read_text().split("\n")[-2].split())))


def inside(name: str, phones: tuple[str, ...], margin: float = 0.0) -> list[int]:
    """Frames whose time lies inside a labelled phone of ``phones`` (less ``margin`` at both ends)."""
    return [k for a, b, p in labels(name) if p in phones
            for k in range(int(np.ceil((a + margin) * FPS)), int(np.floor((b - margin) * FPS)) + 1)
            if a + margin <= k / FPS < b - margin]


@pytest.fixture(scope="module")
def streams():
    return {name: live_speech(SET / f"{name}.wav", FPS, pace=False)[0] for name in NAMES}


def test_open_vowels_open_the_mouth_and_silence_shuts_it(streams):
    opened = []
    for name, stream in streams.items():
        jaw = stream.values[:, JAW]
        vowels = inside(name, ("aa", "ae", "ao", "ay", "aw"), 0.02)
        assert vowels and jaw[vowels].max() > 300, name             # FAP 3 in MNS: a wide open jaw
        opened += list(jaw[vowels])
        lead, *_ = labels(name)
        quiet = [k for k in range(len(jaw)) if k / FPS < lead[1] - 0.05]
        assert quiet and np.abs(stream.values[quiet][:, MOUTH_COLS]).max() == 0.0, name
    assert len(opened) >= 20 and np.median(opened) > 150


def test_stop_closures_inside_speech_shut_the_lips(streams):
    shut = total = 0
    for name, stream in streams.items():
        gap = -(stream.values[:, UPPER] + stream.values[:, LOWER])      # > 0: lips apart
        rows = labels(name)
        for i, (a, b, p) in enumerate(rows):
            if p in ("pcl", "bcl", "tcl", "dcl", "kcl", "gcl") and b - a >= 0.05 and rows[i - 1][2] != "h#":
                near = [k for k in range(len(gap)) if a - 0.02 <= k / FPS <= b + 0.02]
                total += 1
                shut += bool(near) and gap[near].min() <= 0.0
    assert total >= 10 and shut >= 0.6 * total


def test_the_mouth_is_still_in_the_silence_after_speech(streams):
    for name, stream in streams.items():
        a, b, p = labels(name)[-1]
        assert p == "h#" and b - a > 0.3
        tail = stream.values[int(np.ceil((a + 0.15) * FPS)):, MOUTH_COLS]
        assert len(tail) >= 2 and np.abs(np.diff(tail, axis=0)).max() == 0.0, name


def test_a_steady_background_noise_alone_never_opens_the_mouth():
    rng = np.random.default_rng(4)
    hum = 0.02 * np.sin(2 * np.pi * 50 * np.arange(2 * RATE) / RATE)
    noise = (hum + 0.003 * rng.standard_normal(2 * RATE)).astype(np.float32)
    stream, _ = live_speech(FileAudio(noise), FPS, pace=False)
    assert stream.n_frames == 50
    assert np.abs(stream.values[:, MOUTH_COLS]).max() == 0.0


def test_the_classes_of_a_recording_follow_its_sounds():
    name = "dr1-fvmh0_sa1"
    classes = pm.classify(read_audio(SET / f"{name}.wav").samples)
    assert len(classes) == pytest.approx(54682 / RATE / ms.HOP, abs=2)

    def share(phones, cls):
        hops = [int(round(t / ms.HOP)) for a, b, p in labels(name) if p in phones
                for t in np.arange(a + 0.02, b - 0.02, ms.HOP) if round(t / ms.HOP) < len(classes)]
        return np.mean(classes[hops] == cls)
    assert share(("h#",), ms.CLOSED) > 0.9
    assert share(("aa", "ae", "ao"), ms.OPEN) > 0.6
    assert share(("s", "sh", "z"), ms.OPEN) < 0.1


def test_real_time_pace_shows_each_frame_after_its_sound_and_as_the_fast_run_does():
    wav = SET / "dr1-fvmh0_sa1.wav"
    t0 = time.perf_counter()
    paced, session = live_speech(wav, FPS, pace=True)
    took = time.perf_counter() - t0
    fast, _ = live_speech(wav, FPS, pace=False)
    assert took >= 54682 / RATE - 0.05                  # it did take the recording's own time
    assert paced.rounded().equals(fast.rounded())       # the pace changes when, not what
    started = session.listener.started_at
    shown = np.array(session.shown_at) - started - np.arange(len(session.shown_at)) / FPS
    assert len(shown) == paced.n_frames and shown.min() > 0.0   # never before its sound was spoken


def test_the_live_mouth_is_synchronised_with_an_expression_by_the_scene_rules():
    db = ExpressionDatabase.load()
    engine = StreamingEngine(FPS, seed=1, idle_head=False, record=True)
    engine.submit(ExpressionEntry("joy", 200))
    engine.render(20)                                   # the smile has faded in
    viseme = np.zeros(68)
    viseme[MOUTH_COLS] = 300.0
    speaking = np.zeros(68)
    speaking[MOUTH_COLS] = 1.0
    closure = np.zeros(68)
    closure[columns(LIP_FAPS)] = 1.0
    engine.submit_mouth(20, viseme, speaking)                            # speech
    engine.submit_mouth(21, np.zeros(68), speaking, closure)             # a stop: lips pinned shut
    engine.render(3)                                                     # frame 22: no speech given
    joy = db.vector("joy")
    values = engine.recording().values
    corner = columns((12,))[0]                                           # raise_l_cornerlip
    lip = columns((5,))[0]
    assert values[20, corner] == pytest.approx((joy[corner] + 3 * 300.0) / 4, abs=0.5)    # (E + 3V) / 4
    assert values[21, lip] == pytest.approx(0.0, abs=0.5)                # the expression cannot part them
    assert values[21, corner] == pytest.approx(joy[corner] / 4, abs=0.5)  # not pinned: (E + 3 * 0) / 4
    assert values[22, corner] == pytest.approx(joy[corner], abs=0.5)     # no speech: the expression's own


def test_the_live_speech_command_writes_the_mouth(tmp_path, capsys):
    out = tmp_path / "live.fap"
    assert main(["live-speech", str(SET / "dr1-fvmh0_sa1.wav"), "-o", str(out), "--fast"]) == 0
    parsed = read_fap_file(out).stream
    assert parsed.n_frames == int(np.ceil(54682 / RATE * FPS))
    assert {3, 4, 5} <= set(parsed.animated())
    assert main(["live-speech", str(SET / "dr1-fvmh0_sa1.wav"), "-o", str(out), "--fast", "--seconds", "1"]) == 0
    assert read_fap_file(out).stream.n_frames == 25                      # the first second only


@pytest.mark.parametrize("args, expected", [
    (["/no/such.wav"], "file not found"),
    (["README"], "not an audio file"),
    (["mic"], "needs --seconds"),
    (["mic", "--seconds", "1"], "microphone"),
    (["x.wav", "--fps", "0"], "--fps"),
])
def test_bad_input_is_one_line_and_exit_code_2(tmp_path, capsys, args, expected):
    readme = tmp_path / "README"
    readme.write_text("not audio\n")
    args = [str(readme) if a == "README" else a for a in args]
    out = tmp_path / "never.fap"
    assert main(["live-speech", *args, "-o", str(out)]) == 2
    err = capsys.readouterr().err.strip()
    assert expected in err and "\n" not in err and "Traceback" not in err
    assert not out.exists()


def test_the_microphone_without_portaudio_or_a_device_is_one_clear_error():
    # No microphone on this machine: either PortAudio is missing or it finds no input device.
    got = []
    with pytest.raises(FDLInputError, match="microphone") as err:
        Microphone().start(got.append)
    assert "libportaudio2" in str(err.value) or "cannot open the microphone" in str(err.value)
    assert got == []


class _OnlyAt48k:
    """A stand-in for the hardware this machine lacks: PortAudio's input stream of a device that
    records only at 48 kHz (as some drivers do), playing ``speech`` (48 kHz) at real-time pace."""

    speech: np.ndarray

    def __init__(self, samplerate, channels, dtype, device, blocksize, callback):
        if samplerate != 48000:
            raise RuntimeError("Error opening InputStream: Invalid sample rate [PaErrorCode -9997]")
        self.blocksize, self.callback = blocksize, callback
        self.thread = threading.Thread(target=self._play, daemon=True)

    def _play(self):
        start = time.perf_counter()
        for k, at in enumerate(range(0, len(self.speech), self.blocksize)):
            time.sleep(max(0.0, start + (k + 1) * self.blocksize / 48000 - time.perf_counter()))
            block = self.speech[at:at + self.blocksize]
            self.callback(block[:, None], len(block), None, None)

    def start(self):
        self.thread.start()

    def stop(self):
        self.thread.join()

    def close(self):
        pass


def test_a_microphone_that_records_only_at_its_own_rate_is_heard_at_16_khz(monkeypatch):
    name = "dr4-maeb0_sx360"
    _OnlyAt48k.speech = read_audio(SET / f"{name}.wav", rate=48000).samples
    opened = []
    device = SimpleNamespace(InputStream=lambda **kw: opened.append(_OnlyAt48k(**kw)) or opened[-1],
                             query_devices=lambda device, kind: {"default_samplerate": 48000.0})
    monkeypatch.setattr(audio_stream, "sounddevice_module", lambda: device)
    got = []
    mic = Microphone()
    mic.start(got.append)
    opened[-1].thread.join()
    mic.stop()
    assert mic.rate == 48000 and got[-1] is None
    heard = np.concatenate(got[:-1])
    speech = read_audio(SET / f"{name}.wav").samples
    assert len(speech) - 32 <= len(heard) <= len(speech)
    live, own = pm.classify(heard), pm.classify(speech)
    assert np.mean(live == own[:len(live)]) > 0.95          # the mouth it drives is the same
