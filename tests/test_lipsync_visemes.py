"""Phoneme -> viseme mapping, coarticulation (closure, contact, rounding, no flicker) and the viseme
script (exact total, round trip through the FDL loader)."""

import numpy as np
import pytest

from fdl_addon.engine.fdl import run_script
from fdl_addon.engine.lipsync import CoarticulationModule
from fdl_addon.engine.lipsync.coarticulation import CHANNEL_COLUMNS, SHAPE, blend, frame_times
from fdl_addon.engine.lipsync.phonemes import VISEME_OF, Segment, merged, viseme_segments
from fdl_addon.engine.lipsync.pronounce import ARPABET
from fdl_addon.engine.lipsync.script import format_script, n_frames_for, viseme_entries
from fdl_addon.engine.lipsync.timeline import SIL, Phone
from fdl_addon.engine.storyboard import VisemeEntry, parse_visemes
from fdl_addon.engine.visemes import VISEME_NAMES, VisemeModule, viseme_number, viseme_table

TABLE = viseme_table()


def lip_gap(values):
    """Inner-lip opening at mid-lip: FAP 4 lowers the upper lip, FAP 5 raises the lower (<= 0: shut)."""
    return -(values[:, 3] + values[:, 4])


def entries(*pairs):
    return [VisemeEntry(name, viseme_number(name), frames, i) for i, (name, frames) in enumerate(pairs, 1)]


def test_every_arpabet_phoneme_has_a_viseme():
    diphthongs = {"AW", "AY", "EY", "OW", "OY"}
    for p in ARPABET:
        assert p in VISEME_OF or p in diphthongs or p == "HH", p
    assert VISEME_OF[SIL] == 0 and VISEME_OF["M"] == 1 and VISEME_OF["V"] == 2 and VISEME_OF["NG"] == 5


def test_diphthongs_split_60_40_and_hh_takes_the_next_vowel():
    phones = [Phone(0.0, 0.1, "HH", "how", 0), Phone(0.1, 0.3, "AW", "how", 0), Phone(0.3, 0.4, SIL)]
    segs = viseme_segments(phones)
    assert [s.viseme for s in segs] == [10, 10, 14, 0]
    assert segs[1].end == pytest.approx(0.1 + 0.6 * 0.2)
    assert segs[0].strength < 0.1


def test_ah_is_open_when_long_and_reduced_when_short():
    segs = viseme_segments([Phone(0, 0.05, "AH"), Phone(0.05, 0.2, "AH")])
    assert [s.viseme for s in segs] == [11, 10]


def test_single_frame_bilabial_between_open_vowels_closes_the_lips():
    module = CoarticulationModule(entries(("a", 6), ("pbm", 1), ("a", 6)))
    track = module.render(13, 25, 0)
    gap = lip_gap(track.values)
    assert gap[6] <= 0.0                    # the one pbm frame is shut ...
    assert gap[2] > 300 and gap[10] > 300   # ... between open vowels
    linear = VisemeModule(module.entries).render(13, 25, 0)
    assert lip_gap(linear.values)[6] <= 0   # (the paper's blending keys the centre frame too)


def test_short_bilabial_closes_at_any_frame_rate():
    segs = [Segment(0, 0.2, 10), Segment(0.2, 0.23, 1), Segment(0.23, 0.45, 10)]
    for fps in (24, 25, 30, 60):
        times = frame_times(n_frames_for(0.45, fps), fps)
        gap = lip_gap(blend(segs, times, TABLE))
        assert gap.min() <= 0.0, fps
        assert gap[np.argmin(np.abs(times - 0.1))] > 200


def test_fv_brings_the_lower_lip_to_the_teeth():
    track = CoarticulationModule(entries(("a", 5), ("fv", 1), ("a", 5))).render(11, 25, 0)
    assert track.values[5, 4] == pytest.approx(TABLE[2, 4])       # raise_b_midlip at the fv target
    assert track.values[5, 2] == pytest.approx(TABLE[2, 2])       # jaw nearly closed


def test_rounding_starts_before_the_rounded_vowel():
    # "s t u": the lips round (corners pull in) during the consonants ahead of the u
    segs = [Segment(0, 0.3, 0), Segment(0.3, 0.4, 7), Segment(0.4, 0.47, 4), Segment(0.47, 0.7, 14)]
    spread = [Segment(0, 0.3, 0), Segment(0.3, 0.4, 7), Segment(0.4, 0.47, 4), Segment(0.47, 0.7, 12)]
    times = np.array([0.44])
    corner = CHANNEL_COLUMNS[SHAPE][0]                             # stretch_l_cornerlip
    rounded = blend(segs, times, TABLE)[0, corner]
    neutral = blend(spread, times, TABLE)[0, corner]
    assert rounded < 0 < neutral
    assert rounded < 0.3 * TABLE[14, corner]                       # well on the way already


def test_no_flicker_from_a_brief_vowel():
    """A 20 ms vowel between consonants is shown for about 70 ms, not flashed for one frame."""
    segs = [Segment(0, 0.3, 4), Segment(0.3, 0.32, 10), Segment(0.32, 0.6, 4)]
    times = frame_times(n_frames_for(0.6, 100), 100)
    jaw = blend(segs, times, TABLE)[:, 2]
    open_frames = np.flatnonzero(jaw > (TABLE[4, 2] + TABLE[10, 2]) / 2)
    assert len(open_frames) and (open_frames[-1] - open_frames[0] + 1) / 100 >= 0.06
    assert np.all(np.diff(open_frames) == 1)                        # one opening, no flutter


def test_speech_weight_is_one_in_speech_and_zero_in_long_silence():
    module = CoarticulationModule(entries(("silence", 25), ("a", 5), ("silence", 2), ("o", 5),
                                          ("silence", 25)))
    w = module.render(62, 25, 0).weight[:, 2]
    assert w[0] == 0 and w[-1] == 0
    assert np.all(w[25:37] == 1.0)                      # speech and the 80 ms pause inside it
    assert 0 < w[23] < 1                                # eases in
    mouth = module.render(62, 25, 0).weight
    assert np.all(mouth[:, 18:30] == 0)                 # eyelids and friends are not driven


@pytest.mark.parametrize("fps", [24, 25, 30, 60])
def test_script_rounding_keeps_the_total_and_one_frame_each(fps):
    rng = np.random.default_rng(fps)
    ends = np.cumsum(rng.uniform(0.01, 0.2, 40))
    starts = np.concatenate([[0], ends[:-1]])
    visemes = rng.integers(0, 15, 40)
    segs = [Segment(s, e, int(v)) for s, e, v in zip(starts, ends, visemes, strict=True)]
    total = n_frames_for(ends[-1], fps)
    script = viseme_entries(segs, fps, total)
    assert sum(e.frames for e in script) == total
    assert all(e.frames >= 1 for e in script)
    assert all(a.viseme != b.viseme for a, b in zip(script, script[1:], strict=False))
    # boundaries stay near the real ones (one-frame minimums may push a few by up to a frame)
    real = np.array([s.end for s in merged(segs)])
    err = np.abs(np.cumsum([e.frames for e in script]) / fps - real) * fps
    assert err.max() <= 1.5 and err.mean() <= 0.5


def test_script_with_more_visemes_than_frames_merges_the_shortest():
    segs = [Segment(i * 0.01, (i + 1) * 0.01, 10 + i % 3) for i in range(10)]
    script = viseme_entries(segs, 25, 3)
    assert sum(e.frames for e in script) == 3 and len(script) <= 3


def test_script_round_trips_through_the_fdl_loader(tmp_path):
    segs = [Segment(0, 0.44, 0), Segment(0.44, 0.68, 10), Segment(0.68, 0.72, 1), Segment(0.72, 0.9, 14),
            Segment(0.9, 1.0, 2), Segment(1.0, 1.5, 0)]
    script = viseme_entries(segs, 25, n_frames_for(1.5, 25))
    path = tmp_path / "sentence.lua"
    path.write_text(format_script(script, "a test"))
    raw = run_script(path).get("Sentence")
    loaded = parse_visemes(raw, viseme_number, path)
    assert [(e.name, e.viseme, e.frames) for e in loaded] == [(e.name, e.viseme, e.frames) for e in script]
    assert {e.name for e in loaded} <= set(VISEME_NAMES)
