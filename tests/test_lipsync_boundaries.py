"""Phone boundaries inside speech moved onto the change of sound and by PocketSphinx's offsets per
manner pair (word boundaries by their own too), a nasal's release and closure where the vowel's
formants start and stop, a glide cut at its midway, and a sound two words
share given to the first, checked against hand labels of real speakers they were not fitted on;
AH's stress from the CMU dictionary and the syllabic l; the percentile the pause edges use."""

import warnings

import numpy as np
import pytest
from fdltest import SHARED

from fdl_addon.engine.lipsync import Aligner
from fdl_addon.engine.lipsync import boundaries as bounds
from fdl_addon.engine.lipsync.audio import read_audio
from fdl_addon.engine.lipsync.chunking import percentile
from fdl_addon.engine.lipsync.phonemes import viseme_segments
from fdl_addon.engine.lipsync.pronounce import ah_stress
from fdl_addon.engine.lipsync.timeline import SIL, Alignment, Phone

REAL = SHARED / "real-speech"
#: Speakers of TIMIT dialect regions 3-4: the offsets were fitted on regions 1-2 only.
HELD_OUT = ("dr3-falk0", "dr3-madc0", "dr4-falr0", "dr4-maeb0")
NASALS, VOWELS = {"m", "n", "ng", "em", "en", "eng"}, {"aa", "ae", "ah", "ao", "aw", "ax", "ay", "eh", "er", "ey",
                                                      "ih", "ix", "iy", "ow", "oy", "uh", "uw", "ux"}


def word(text, *phones, start=0.0, step=0.05, index=0):
    return [Phone(start + k * step, start + (k + 1) * step, p, text, index) for k, p in enumerate(phones)]


def test_a_boundary_moves_onto_the_change_of_sound():
    rate = 16000
    t = np.arange(int(0.4 * rate)) / rate
    vowel = sum(np.sin(2 * np.pi * 120 * k * t) / k for k in range(1, 30))
    hiss = np.random.default_rng(0).normal(0, 0.3, len(t))
    samples = np.where(t < 0.2, vowel, hiss).astype(np.float32)          # "ah" then "s" at 0.2 s
    for said in (0.19, 0.21):                                             # PocketSphinx's 10 ms off
        phones = word("us", "AH", "S", step=said)[:1] + [Phone(said, 0.4, "S", "us", 0)]
        out = bounds.place_boundaries(phones, samples, rate)
        assert abs(out[0].end - 0.2) <= 0.005
        assert out[1].start == out[0].end and (out[0].start, out[1].end) == (0.0, 0.4)


def test_a_glide_between_a_vowel_and_an_approximant_is_cut_at_its_midway():
    """An "ah" (formant-like peak at 1.2 kHz) gliding over 0.20-0.28 s into a "w" (peak at 400 Hz);
    the boundary given 25 ms off either way moves to the glide's middle, 0.24 s."""
    rate = 16000
    t = np.arange(int(0.5 * rate)) / rate
    f0 = 120.0
    peak = np.interp(t, [0.20, 0.28], [1200.0, 400.0])         # the resonance moves through the glide
    voice = sum(np.sin(2 * np.pi * f0 * k * t) * np.exp(-((f0 * k - peak) / 250.0) ** 2) for k in range(1, 40))
    # a quiet room's floor 50 dB down (without one the bands far from the resonance hold nothing)
    floor = np.random.default_rng(0).normal(0, np.sqrt(np.mean(voice ** 2)) * 10 ** (-50 / 20), len(t))
    samples = (voice + floor).astype(np.float32)
    for said in (0.215, 0.265):
        phones = [Phone(0.0, said, "AA", "aw", 0), Phone(said, 0.5, "W", "aw", 0)]
        out = bounds._midway(phones, samples, rate)
        assert abs(out[0].end - 0.24) <= 0.006, out
        assert out[1].start == out[0].end and (out[0].start, out[1].end) == (0.0, 0.5)
    steady = [Phone(0.0, 0.3, "AA", "a", 0), Phone(0.3, 0.5, "S", "as", 0)]       # not a glide: untouched
    assert bounds._midway(steady, samples, rate) == steady
    twice = [Phone(0.0, 0.215, "AA", "a", 0), Phone(0.215, 0.5, "AA", "ah", 1)]    # one phone said twice
    assert bounds._midway(twice, samples, rate) == twice
    liquids = [Phone(0.0, 0.215, "L", "lw", 0), Phone(0.215, 0.5, "W", "lw", 0)]   # one approximant into another
    assert abs(bounds._midway(liquids, samples, rate)[0].end - 0.24) <= 0.006
    apart = [Phone(0.0, 0.215, "L", "l", 0), Phone(0.215, 0.5, "W", "w", 1)]       # ... of two words: a join
    assert bounds._midway(apart, samples, rate) == apart


def _voice(t, f0, resonances):
    """A harmonic voice whose spectral envelope has peaks at ``resonances`` (Hz, 150 Hz wide)."""
    return sum(np.sin(2 * np.pi * f0 * k * t) * sum(np.exp(-((f0 * k - f) / 150.0) ** 2) for f in resonances)
               for k in range(1, 60))


def test_a_nasal_ends_where_the_vowel_opens_and_begins_where_it_closes():
    """A murmur (one resonance at 250 Hz, as loud as the vowel) to 0.2 s, a vowel (700 and 1200 Hz,
    and a weaker 250 Hz) to 0.4 s, the murmur again: the boundaries given 20 ms off go to 0.2 and 0.4 s
    (within 6 ms), whichever way they are off; a boundary between two vowels is not this step's."""
    rate = 16000
    t = np.arange(int(0.6 * rate)) / rate
    murmur, vowel = _voice(t, 120.0, [250.0]), _voice(t, 120.0, [250.0, 700.0, 1200.0])
    murmur *= np.sqrt(np.mean(vowel ** 2) / np.mean(murmur ** 2))
    samples = np.where((t >= 0.2) & (t < 0.4), vowel, murmur).astype(np.float32)
    for off in (-0.02, 0.02):
        phones = [Phone(0.0, 0.2 + off, "M", "ma", 0), Phone(0.2 + off, 0.4 - off, "AA", "ma", 0),
                  Phone(0.4 - off, 0.6, "N", "man", 1)]
        out = bounds._opened(phones, samples, rate)
        assert abs(out[0].end - 0.2) <= 0.006 and abs(out[1].end - 0.4) <= 0.006, out
        assert [(p.start, p.end) for p in out[:2]] == [(0.0, out[0].end), (out[0].end, out[1].end)]
    vowels = [Phone(0.0, 0.22, "AA", "a", 0), Phone(0.22, 0.6, "IY", "a", 0)]
    assert bounds._opened(vowels, samples, rate) == vowels
    silent = [Phone(0.0, 0.22, "M", "ma", 0), Phone(0.22, 0.6, "AA", "ma", 0)]
    assert bounds._opened(silent, np.zeros_like(samples), rate) == silent      # no sound: nothing moves


def test_pause_edges_stay_and_the_offsets_move_by_manner():
    phones = [Phone(0.0, 0.2, SIL)] + word("me", "M", "IY", start=0.2, step=0.1) + [Phone(0.4, 0.6, SIL)]
    out = bounds.place_boundaries(phones, np.zeros(9600, np.float32), 16000)   # no sound: offsets only
    assert out[1].end == pytest.approx(0.3 - bounds.OFFSETS[("nasal", "vowel")])
    assert out[2].start == out[1].end
    assert (out[1].start, out[2].end) == (0.2, 0.4)          # the edges at the pauses are refine's
    assert [p.phoneme for p in out] == [p.phoneme for p in phones]


def test_no_phone_is_squeezed_below_the_shortest():
    phones = word("no", "N", "OW", step=0.025)
    out = bounds.place_boundaries(phones, np.zeros(800, np.float32), 16000)
    assert out[0].end - out[0].start >= bounds.SHORTEST - 1e-9
    assert out[0].end < phones[0].end                         # moved, as far as it may


def test_a_sound_two_words_share_goes_to_the_first_and_one_said_twice_stays():
    rate = 16000
    hiss = np.random.default_rng(1).normal(0, 0.2, int(0.6 * rate)).astype(np.float32)
    this = word("this", "DH", "IH", "S", step=0.06)                          # its S: 0.12-0.18
    skirt = word("skirt", "S", "K", "ER", "T", start=0.18, step=0.06, index=1)
    out = bounds.place_boundaries(this + skirt, hiss, rate)
    shared = [k for k, p in enumerate(out) if p.word_index == 1][0]
    assert out[shared].phoneme == "S" and out[shared].end - out[shared].start == pytest.approx(bounds.SHORTEST)
    assert out[shared - 1].end == out[shared].start                          # still contiguous
    said_twice = word("this", "DH", "IH", "S", step=0.09) + word("skirt", "S", "K", "ER", "T", start=0.27,
                                                                   step=0.09, index=1)
    out = bounds.place_boundaries(said_twice, hiss, rate)
    assert [p.end for p in out][2] == pytest.approx(0.27)                  # 180 ms of S: two sounds


def _nasal_vowel_errors(alignment, labels) -> list[float]:
    """|aligned - labelled| of every labelled nasal -> vowel boundary with an aligned nasal ->
    vowel boundary within 50 ms."""
    aligned = np.array([a.end for a, b in zip(alignment.phones, alignment.phones[1:], strict=False)
                        if a.phoneme in ("M", "N", "NG") and bounds.MANNER.get(b.phoneme) == "vowel"])
    errors = []
    for (_, end, p), (_, _, q) in zip(labels, labels[1:], strict=False):
        if p in NASALS and q in VOWELS and len(aligned):
            nearest = float(np.min(np.abs(aligned - end)))
            if nearest < 0.05:
                errors.append(nearest)
    return errors


@pytest.mark.slow
@pytest.mark.skipif(not REAL.is_dir(), reason="needs ../shared/real-speech")
def test_nasal_vowel_boundaries_of_held_out_speakers_come_closer_to_the_hand_labels(monkeypatch):
    """Against the same alignment with none of the steps of :mod:`.boundaries` that move them."""
    aligner = Aligner()
    shifted, plain = [], []
    for wav in sorted(p for p in REAL.glob("*.wav") if p.name.startswith(HELD_OUT))[::4]:
        audio = read_audio(wav)
        text = wav.with_suffix(".txt").read_text()
        labels = [(int(a) / 16000, int(b) / 16000, p) for a, b, p in
                  (line.split() for line in wav.with_suffix(".phn").read_text().splitlines() if line.strip())]
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            shifted += _nasal_vowel_errors(aligner.align(audio, text), labels)
            with monkeypatch.context() as m:
                m.setattr(bounds, "OFFSETS", {})
                m.setattr(bounds, "REACH", 0.0)
                m.setattr(bounds, "EDGE_REACH", 0.0)
                plain += _nasal_vowel_errors(aligner.align(audio, text), labels)
    assert len(shifted) >= 10 and len(plain) >= 10
    assert np.mean(shifted) < 0.85 * np.mean(plain)           # at least 15 % closer on average


@pytest.fixture(scope="module")
def held_out_timelines():
    """[(timeline before :mod:`.boundaries`, samples, rate, labelled word ends)] of every held-out
    utterance whose words the labels do not split (hyphenated words are labelled in pieces)."""
    if not REAL.is_dir():
        pytest.skip("needs ../shared/real-speech")
    aligner, out, inputs = Aligner(), [], []
    place = bounds.place_boundaries

    def keep(phones, samples, rate):
        inputs.append((phones, samples, rate))
        return place(phones, samples, rate)

    with pytest.MonkeyPatch.context() as m:
        m.setattr("fdl_addon.engine.lipsync.align.place_boundaries", keep)
        for wav in sorted(p for p in REAL.glob("*.wav") if p.name.startswith(HELD_OUT)):
            ends = [int(line.split()[1]) / 16000 for line in wav.with_suffix(".wrd").read_text().splitlines()
                    if line.strip()]
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                words = aligner.align(read_audio(wav), wav.with_suffix(".txt").read_text()).words()
            if len(words) == len(ends):
                out.append((*inputs[-1], ends))
    return out


def _word_end_errors(timelines) -> np.ndarray:
    """|aligned - labelled| word ends (seconds) after :func:`.place_boundaries`."""
    errors = []
    for phones, samples, rate, ends in timelines:
        words = Alignment(tuple(bounds.place_boundaries(phones, samples, rate)), phones[-1].end).words()
        errors += [abs(e - end) for (_, _, _, e), end in zip(words, ends, strict=True)]
    return np.array(errors)


@pytest.mark.slow
def test_word_ends_in_a_shared_sound_of_held_out_speakers_come_closer_to_the_hand_labels(held_out_timelines,
                                                                                         monkeypatch):
    shared = _word_end_errors(held_out_timelines)
    monkeypatch.setattr(bounds, "SHARED_LONGEST", 0.0)
    apart = _word_end_errors(held_out_timelines)
    moved = np.abs(shared - apart) > 1e-6
    assert moved.sum() >= 3
    assert shared[moved].mean() < 0.6 * apart[moved].mean()


@pytest.mark.slow
def test_word_offsets_leave_fewer_word_ends_of_held_out_speakers_far_from_the_hand_labels(held_out_timelines,
                                                                                          monkeypatch):
    """The word offsets were fitted on regions 1-2: on regions 3-4 at least 15 % fewer word ends are
    more than 40 ms off (23 against 28 since the nasal and glide steps of this version, which leave
    fewer far ends to the offsets; 23 against 30 before), and the ends they move are closer on average."""
    shifted = _word_end_errors(held_out_timelines)
    monkeypatch.setattr(bounds, "WORD_OFFSETS", {})
    plain = _word_end_errors(held_out_timelines)
    assert (shifted > 0.04).sum() <= 0.85 * (plain > 0.04).sum()
    moved = np.abs(shifted - plain) > 1e-6
    assert moved.sum() >= 50 and shifted[moved].mean() < plain[moved].mean()


def test_ah_stress_comes_from_the_dictionary():
    assert ah_stress("enough", ("IH", "N", "AH", "F")) == (True,)
    assert ah_stress("the", ("DH", "AH")) == (False,)          # its first pronunciation, unstressed
    assert ah_stress("Government", ("G", "AH", "V", "ER", "M", "AH", "N", "T")) == (True, False)
    assert ah_stress("sofa", ("S", "OW", "F", "AH")) == (False,)   # no stressed AH in any pronunciation
    assert ah_stress("cut", ("K", "AA", "T")) is None           # not a pronunciation it has
    assert ah_stress("blorptastic", ("B", "L", "AO", "R", "P", "T", "AE", "S", "T", "IH", "K")) is None


def test_a_stressed_ah_opens_the_mouth_and_an_unstressed_one_stays_a_schwa_whatever_their_length():
    cut = word("cut", "K", "AH", "T", step=0.04)
    the = word("the", "DH", "AH", start=0.2, step=0.15, index=1)
    visemes = [s.viseme for s in viseme_segments(cut + the)]
    assert visemes[1] == 10 and visemes[4] == 11
    no_words = [Phone(0, 0.04, "AH"), Phone(0.04, 0.2, "AH")]      # an imported timing: length decides
    assert [s.viseme for s in viseme_segments(no_words)] == [11, 10]


def test_an_unstressed_ah_before_a_final_l_is_a_syllabic_l():
    table = word("table", "T", "EY", "B", "AH", "L")
    visemes = [s.viseme for s in viseme_segments(table)]
    assert visemes[-2] == visemes[-1] == 8
    love = word("love", "L", "AH", "V")                        # stressed, and no final L
    assert [s.viseme for s in viseme_segments(love)][1] == 10


def test_the_levels_percentile_is_numpys():
    rng = np.random.default_rng(3)
    for n in (1, 2, 7, 500):
        values = rng.normal(-40, 12, n)
        for q in (0, 5, 10, 50, 98, 100):
            assert percentile(values, q) == pytest.approx(np.percentile(values, q), abs=1e-12)
