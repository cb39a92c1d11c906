"""The FAP table and the FapStream type."""

import numpy as np
import pytest

from fdl_addon.engine.faps import FAPS, NUM_FAPS, fap, numbers
from fdl_addon.engine.stream import FapStream


def test_table_has_68_faps_numbered_in_order():
    assert len(FAPS) == NUM_FAPS == 68
    assert [f.number for f in FAPS] == list(range(1, 69))
    assert len({f.name for f in FAPS}) == 68


def test_units_directions_and_groups_follow_the_standard():
    assert {f.number for f in FAPS if not f.bidirectional and f.unit != "na"} == {3, 14, 41, 42, 47}
    assert fap("open_jaw").unit == "MNS" and fap(3).direction == "down" and fap(3).feature_point == "2.1"
    assert fap("stretch_l_cornerlip_o").unit == "MW" and fap(53).feature_point == "8.3"
    assert {fap(n).unit for n in (23, 24, 25, 26, 48, 49, 50)} == {"AU"}
    assert {fap(n).unit for n in (19, 20, 21, 22)} == {"IRISD"}
    assert numbers(7) == [48, 49, 50]
    assert numbers(8) == list(range(51, 61))
    with pytest.raises(KeyError):
        fap(69)
    with pytest.raises(KeyError):
        fap("no_such_fap")


def _ramp(n=10, fps=10.0):
    values = np.zeros((n, 68))
    values[:, 2] = np.arange(n) * 10.0
    return FapStream.from_values(values, fps)


def test_slicing_and_concatenation_keep_frames_and_rate():
    s = _ramp()
    part = s[2:5]
    assert part.n_frames == 3 and part.fps == 10.0
    assert list(part.column(3)) == [20.0, 30.0, 40.0]
    joined = FapStream.concat([s[:4], s[4:]])
    assert joined.equals(s)
    with pytest.raises(ValueError):
        FapStream.concat([s, _ramp(fps=25.0)])


def test_resampling_keeps_duration_and_interpolates_linearly():
    s = _ramp(10, 10.0)
    up = s.resample(20.0)
    assert up.n_frames == 20 and up.fps == 20.0
    assert up.column(3)[1] == pytest.approx(5.0)
    assert up.column(3)[6] == pytest.approx(30.0)
    down = up.resample(10.0)
    assert np.allclose(down.column(3)[:9], s.column(3)[:9])
    assert up.mask[:, 2].all() and not up.mask[:, 3].any()


def test_from_values_masks_only_used_faps_and_shapes_are_checked():
    s = _ramp()
    assert s.animated() == [3]
    with pytest.raises(ValueError):
        FapStream(np.zeros((3, 67)), np.zeros((3, 67), bool))
    with pytest.raises(ValueError):
        FapStream(np.zeros((3, 68)), np.zeros((3, 68), bool), fps=0)
