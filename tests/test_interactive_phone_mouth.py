"""The live mouth's classifier (PocketSphinx's phone loop run as the audio comes in, its phones
through the viseme table) on real recordings of the held-out speakers: the classes follow the
sounds, do not depend on how the audio is cut into blocks, and a breath before the first word or a
pause keeps the mouth shut."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from fdl_addon.engine.interactive import phone_mouth as pm
from fdl_addon.engine.interactive.mouth_shapes import CLOSED, HOP, NARROW, OPEN, RATE, ROUNDED, _percentile
from fdl_addon.engine.lipsync.audio import read_audio

REPO = Path(__file__).resolve().parents[1]
SET = REPO.parent / "shared" / "real-speech"
HELD_OUT = ("dr3-falk0_sx6", "dr3-madc0_sx107", "dr4-falr0_si1325", "dr4-maeb0_sx360")

pytestmark = pytest.mark.skipif(not SET.is_dir(), reason="needs the real-speech set in ../shared/real-speech")


def labelled_hops(name: str, phones: tuple[str, ...], classes: np.ndarray) -> np.ndarray:
    """The classes of the hops inside the hand-labelled phones ``phones`` (20 ms in from both edges)."""
    rows = [line.split() for line in (SET / f"{name}.phn").read_text().splitlines() if line.strip()]
    hops = [int(round(t / HOP)) for a, b, p in rows if p in phones
            for t in np.arange(int(a) / RATE + 0.02, int(b) / RATE - 0.02, HOP)]
    return classes[[h for h in hops if h < len(classes)]]


@pytest.fixture(scope="module")
def decided():
    return {name: pm.classify(read_audio(SET / f"{name}.wav").samples) for name in HELD_OUT}


def test_the_classes_follow_the_sounds_of_speakers_it_was_not_made_on(decided):
    def share(phones, cls):
        got = np.concatenate([labelled_hops(name, phones, classes) for name, classes in decided.items()])
        assert len(got) >= 20, phones
        return np.mean(got == cls)
    assert share(("h#",), CLOSED) > 0.7                       # a breath or smack at an edge may be heard
    assert share(("pcl", "bcl", "m"), CLOSED) > 0.6            # lips shut for p, b, m (not for t, k)
    assert share(("aa", "ae", "ao", "aw", "ay"), OPEN) > 0.7
    assert share(("iy", "ih", "ix", "s", "z", "n"), NARROW) > 0.6
    assert share(("uw", "ux", "w", "sh"), ROUNDED) > 0.6
    assert share(("s", "z", "sh", "iy"), OPEN) < 0.1


def test_what_is_decided_does_not_depend_on_the_blocks(decided):
    name = HELD_OUT[0]
    samples = read_audio(SET / f"{name}.wav").samples
    classifier = pm.LiveClassifier()
    out = []
    for at in range(0, len(samples), 37):          # blocks that are not hops
        out += classifier.push(samples[at:at + 37])
        assert classifier.decided <= max(0, classifier.heard - pm.LAG_HOPS)   # never before its look-ahead
    out += classifier.flush()
    assert [h for h, _, _ in out] == list(range(len(out)))
    assert np.array_equal(np.array([c for _, c, _ in out]), decided[name])
    assert all(loudness <= 0.0 for _, _, loudness in out)


def test_before_the_first_word_and_in_pauses_the_mouth_stays_shut():
    """A breath of noise before the speaker starts (well over the room's floor, but no speech onset)
    and the long pause of a real recording: nothing the recogniser makes of them opens the mouth."""
    rng = np.random.default_rng(3)
    name = "dr3-madc0_si1997"                         # a labelled pause of 1 s at 2.17-3.17 s
    speech = read_audio(SET / f"{name}.wav").samples
    room = 0.0005 * rng.standard_normal(int(0.8 * RATE))
    breath = np.convolve(rng.standard_normal(int(0.3 * RATE)), np.ones(8) / 8, "same") * 0.01
    room[int(0.3 * RATE):int(0.6 * RATE)] += breath * np.hanning(len(breath))
    classes = pm.classify(np.concatenate([room, speech]).astype(np.float32))
    lead = int(0.8 / HOP)
    assert np.all(classes[:lead] == CLOSED)
    assert np.all(classes[lead + int(2.35 / HOP):lead + int(3.1 / HOP)] == CLOSED)
    assert np.mean(classes[lead + int(0.3 / HOP):lead + int(2.1 / HOP)] != CLOSED) > 0.6   # it does speak


def test_the_recogniser_is_loaded_once_for_the_streams_of_a_process(decided):
    loop = pm.PhoneLoop()
    loop.close()
    again = pm.PhoneLoop()
    assert again._decoder is loop._decoder
    again.close()


def click(rng: np.random.Generator, peak: float) -> np.ndarray:
    """A lip smack: 40 ms of noise above 4 kHz dying away fast, as loud as the speech's peak."""
    burst = np.diff(rng.standard_normal(int(0.04 * RATE) + 1)) * np.exp(-np.arange(int(0.04 * RATE)) / (0.008 * RATE))
    return (burst * peak / np.abs(burst).max()).astype(np.float32)


def test_a_lip_smack_before_the_first_word_does_not_open_the_mouth():
    """The recogniser hears a click as a stop; a real smack (in its labelled leading pause) and one
    added before another speaker's line keep the mouth shut, and the speech still opens it."""
    real = pm.classify(read_audio(SET / "dr2-faem0_si2022.wav").samples)      # smack at 0.13-0.19 s, speech at 0.62 s
    assert np.all(real[:int(0.6 / HOP)] == CLOSED)
    rng = np.random.default_rng(5)
    speech = read_audio(SET / f"{HELD_OUT[1]}.wav").samples
    room = 0.0005 * rng.standard_normal(int(0.9 * RATE)).astype(np.float32)
    room[int(0.4 * RATE):int(0.44 * RATE)] += click(rng, float(np.abs(speech).max()))
    classes = pm.classify(np.concatenate([room, speech]))
    assert np.all(classes[:int(0.9 / HOP)] == CLOSED)
    assert np.mean(classes[int(0.9 / HOP):] != CLOSED) > 0.5


@pytest.mark.parametrize("n", [1, 2, 37, 500])
def test_the_noise_floor_is_numpys_percentile(n):
    levels = np.random.default_rng(n).normal(-40.0, 12.0, n)
    assert abs(_percentile(levels, 2.0) - np.percentile(levels, 2.0)) < 1e-9
