"""A word PocketSphinx put on a quiet, unvoiced stretch (a reduced "an" before a glottal stop) moves
onto the end of the sound before it; a weak voiced murmur keeps its word; the periodicity that tells
them apart, checked against hand labels of a real speaker."""

import warnings

import numpy as np
import pytest
from fdltest import SHARED

from fdl_addon.engine.lipsync import Aligner
from fdl_addon.engine.lipsync.audio import read_audio
from fdl_addon.engine.lipsync.refine import VOICED, periodicity, refine_pause_edges
from fdl_addon.engine.lipsync.timeline import SIL, Phone

REAL = SHARED / "real-speech"
RATE = 16000


def _labels(stem, suffix):
    rows = (line.split() for line in (REAL / f"{stem}{suffix}").read_text().splitlines() if line.strip())
    return [(int(a) / RATE, int(b) / RATE, name) for a, b, name in rows]


def _voice(seconds, level_db, rng, f0=120.0):
    """A harmonic complex at ``f0`` (a vowel-like buzz) ``level_db`` below full scale, with a little noise."""
    t = np.arange(int(seconds * RATE)) / RATE
    buzz = sum(np.sin(2 * np.pi * f0 * k * t) / k for k in range(1, 20))
    buzz *= 10 ** (level_db / 20) / np.sqrt(np.mean(buzz ** 2))
    return buzz + 10 ** (-70 / 20) * rng.standard_normal(len(t))


def _scene(middle):
    """0.3 s of silence, 0.4 s of voice (word "carry"), ``middle`` (0.15 s), 0.3 s of voice ("oily"),
    0.3 s of silence; the phones as PocketSphinx would put a reduced "an" onto the middle stretch."""
    rng = np.random.default_rng(7)
    quiet = 10 ** (-70 / 20) * rng.standard_normal(int(0.3 * RATE))
    samples = np.concatenate([quiet, _voice(0.4, -20, rng), middle(rng), _voice(0.3, -20, rng), quiet])
    phones = [Phone(0.0, 0.3, SIL), Phone(0.3, 0.55, "K", "carry", 0), Phone(0.55, 0.7, "IY", "carry", 0),
              Phone(0.7, 0.78, "AH", "an", 1), Phone(0.78, 0.86, "N", "an", 1),
              Phone(0.86, 1.15, "OY", "oily", 2), Phone(1.15, len(samples) / RATE, SIL)]
    return samples.astype(np.float32), phones


def _word_span(phones, index):
    mine = [p for p in phones if p.word_index == index]
    return mine[0].start, mine[-1].end


def test_a_word_on_an_unvoiced_quiet_stretch_moves_onto_the_sound_before_it():
    samples, phones = _scene(lambda rng: 10 ** (-45 / 20) * rng.standard_normal(int(0.15 * RATE)))
    out = refine_pause_edges(phones, samples, RATE)
    start, end = _word_span(out, 1)
    assert 0.62 <= start < 0.7 - 0.05                  # its phones on the end of the voice that stops at 0.7 s
    assert end < 0.86
    assert _word_span(out, 0)[1] == pytest.approx(start)


def test_a_word_on_a_weak_voiced_murmur_stays():
    samples, phones = _scene(lambda rng: _voice(0.15, -45, rng))
    out = refine_pause_edges(phones, samples, RATE)
    start, end = _word_span(out, 1)
    assert start >= 0.69 and end >= 0.84


@pytest.mark.skipif(not REAL.is_dir(), reason="needs ../shared/real-speech")
def test_periodicity_tells_vowels_and_nasals_from_silence_closures_and_voiceless_sounds():
    """Hand-labelled TIMIT phones of one speaker (long ones only, so the windows fit)."""
    stem = "dr1-mcpm0_sa2"
    samples = read_audio(REAL / f"{stem}.wav").samples
    voiced, unvoiced = [], []
    for a, b, name in _labels(stem, ".phn"):
        if b - a < 0.05:
            continue
        if name in {"iy", "eh", "oy", "aa", "ae", "ah", "ao", "ay", "ey", "ow", "uw", "m", "n", "ng"}:
            voiced.append(periodicity(samples, RATE, a, b))
        elif name in {"h#", "pau", "s", "sh", "f", "kcl", "k"}:
            unvoiced.append(periodicity(samples, RATE, a, b))
    assert len(voiced) >= 5 and len(unvoiced) >= 3
    assert min(voiced) >= VOICED > max(unvoiced)
    # the glottal stop of "an oily" (a glottal stop may also be creaky, voiced: "don't ask")
    assert periodicity(samples, RATE, 1.069, 1.162) < VOICED


@pytest.mark.skipif(not REAL.is_dir(), reason="needs ../shared/real-speech")
def test_the_reduced_an_before_a_glottal_stop_is_on_its_own_sound():
    """'carry an oily rag', with 'an' said as [ix n] and 'oily' starting with a glottal stop."""
    stem = "dr1-mcpm0_sa2"
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        alignment = Aligner().align(read_audio(REAL / f"{stem}.wav"), (REAL / f"{stem}.txt").read_text())
    found = {w.lower(): (s, e) for _, w, s, e in alignment.words()}
    labels = {w: (s, e) for s, e, w in _labels(stem, ".wrd")}
    (s, e), (ls, le) = found["an"], labels["an"]
    assert s < le and e > ls                             # overlaps its labelled span
    assert abs(found["carry"][1] - labels["carry"][1]) < 0.04
    assert abs(e - le) < 0.04
