"""Eye Behaviour module: eyelids following vertical gaze, behaviour apertures, blink shape, rate and
gaze-evoked blinks."""

from __future__ import annotations

import math

import numpy as np
import pytest

from fdl_addon.engine.eyes import EyeGenerator, EyeModule
from fdl_addon.engine.storyboard import EyeEntry, parse_eyes

UPPER_L, UPPER_R, LOWER_L, LOWER_R = 18, 19, 20, 21   # 0-based columns of FAPs 19-22
LID_PER_15_DEG = 1024 * math.sin(math.radians(15))    # ~265 IRISD units


def render(raw, fps=25, seed=3, talking=False):
    m = EyeModule(parse_eyes(raw, "test.fdl"), talking=talking)
    return m.render(m.n_frames(fps), fps, seed)


def rising_edges(blink: np.ndarray, level: float = 0.5) -> np.ndarray:
    return np.flatnonzero((blink[1:] >= level) & (blink[:-1] < level)) + 1


@pytest.mark.parametrize("direction, upper, lower", [
    ("down", 1.0 * LID_PER_15_DEG, -0.3 * LID_PER_15_DEG),    # upper lid follows downgaze fully
    ("up", -0.8 * LID_PER_15_DEG, 0.3 * LID_PER_15_DEG),      # and upgaze at 0.8; lower lid at 0.3
    ("left", 0.0, 0.0),
])
def test_lids_follow_vertical_gaze(direction, upper, lower):
    t = render([["lookTo", direction, 15, "no", 50]])
    hold = t.values[5:50]
    for col, want in ((UPPER_L, upper), (UPPER_R, upper), (LOWER_L, lower), (LOWER_R, lower)):
        assert np.abs(hold[:, col] - want).max() < 8, (direction, col)


def test_lids_follow_the_eye_in_the_head_not_the_gaze():
    t = render([["lookTo", "down", 20, "yes", 100]])
    pitch_in_head = t.values[90, 24] * 1e-5                 # radians
    assert t.values[90, 47] > 0                             # the head took part of the shift
    assert abs(t.values[90, UPPER_L] - 1024 * math.sin(pitch_in_head)) < 8


def test_blinks_stay_out_of_the_lid_faps():
    t = render([["lookTo", "left", 10, "no", 1500]])
    shut = t.blink > 0.95
    assert shut.any()
    # lids are still the gaze-following values (~0 for a horizontal gaze) while the blink is shut
    assert np.abs(t.values[shut][:, UPPER_L:LOWER_R + 1]).max() < 8


def test_blink_shape_fast_close_slow_open():
    fps = 1000
    t = render([["lookTo", "center", 0, "no", 20_000]], fps=fps)
    b = t.blink
    starts = np.flatnonzero((b[1:] > 0) & (b[:-1] == 0)) + 1
    assert len(starts) >= 3
    for s in starts[:3]:
        seg = b[s:s + 600]
        peak = int(np.argmax(seg >= 1.0))
        assert seg.max() == 1.0                              # full closure
        close = np.argmax(seg >= 0.9) - np.argmax(seg >= 0.1)
        opened = peak + np.argmax(seg[peak:] <= 0.1)
        reopen = opened - (peak + np.argmax(seg[peak:] < 0.9))
        assert 45 <= close <= 90 and peak <= 95              # ~90 ms down
        assert 150 <= reopen <= 240 and reopen > 2 * close   # ~240 ms up, much slower
        assert seg[400:].max() == 0.0                        # over within 400 ms


@pytest.mark.parametrize("talking, rate", [(False, 17.0), (True, 26.0)])
def test_blink_rate_at_rest_and_in_conversation(talking, rate):
    minutes = 20
    mode = "talking" if talking else "listening"
    p = 0.41 if talking else 0.75
    t = render([["default", mode, p, 25 * 60 * minutes]], fps=25, talking=talking)
    per_min = len(rising_edges(t.blink)) / minutes
    assert abs(per_min - rate) < 0.12 * rate, per_min


def test_large_gaze_shifts_evoke_blinks_small_ones_do_not():
    def evoked_share(magnitude):
        raw = [["lookTo", "left" if i % 2 else "right", magnitude, "no", 100] for i in range(40)]
        b = render(raw, fps=100, seed=9).blink
        onsets = np.arange(40) * 100                         # each shift starts its entry
        return np.mean([b[o:o + 6].max() > 0.05 for o in onsets[1:]])
    # a 40-degree shift (each direction change spans 80) blinks almost always; 3-degree ones rarely
    assert evoked_share(40) > 0.85
    assert evoked_share(1.5) < 0.2


def test_blinks_are_deterministic_and_seed_dependent():
    gen_a, gen_b, gen_c = EyeGenerator(25, 1), EyeGenerator(25, 1), EyeGenerator(25, 2)
    entry = EyeEntry("default", 1500, mode="listening", params=(0.75,))
    a, b, c = gen_a.generate(entry).blink, gen_b.generate(entry).blink, gen_c.generate(entry).blink
    assert np.array_equal(a, b) and not np.array_equal(a, c)
