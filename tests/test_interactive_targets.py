"""Which face the eyes follow (:mod:`~fdl_addon.engine.interactive.targets`): confirmation over
frames, the one-euro filter, and the target policy among several faces, on plain boxes."""

from __future__ import annotations

import numpy as np
import pytest

from fdl_addon.engine.interactive.gaze import Face
from fdl_addon.engine.interactive.targets import OneEuroFilter, TargetTracker

W, H, FPS = 640, 480, 30.0


def box(cx: float, cy: float, size: float) -> Face:
    return Face(cx - size / 2, cy - size / 2, size, size)


def run(tracker: TargetTracker, frames) -> list[Face | None]:
    """``frames``: one list of faces per frame, at 30 frames/s."""
    return [tracker.update(i / FPS, faces, W, H) for i, faces in enumerate(frames)]


def test_a_face_counts_only_after_three_consecutive_frames():
    tracker = TargetTracker()
    out = run(tracker, [[box(100, 100, 60)]] * 2 + [[]] + [[box(100, 100, 60)]] * 4)
    assert out[:5] == [None] * 5                     # two frames, a gap, then two more: not yet
    assert out[5] is not None and out[6] is not None
    assert out[5].centre == pytest.approx((100, 100))


def test_one_and_two_frame_false_detections_never_become_the_target():
    rng = np.random.default_rng(3)
    frames = [[box(320, 240, 50)] for _ in range(120)]
    for start in range(10, 110, 9):                   # a big false box for 1 or 2 frames, anywhere
        flash = box(*rng.uniform(60, 420, 2), 150)
        for i in range(start, start + 1 + start % 2):
            frames[i] = frames[i] + [flash]
    tracker = TargetTracker()
    out = run(tracker, frames)
    assert all(f is not None and f.centre == pytest.approx((320, 240)) for f in out[3:])


def test_the_target_is_kept_until_another_face_is_clearly_larger_for_a_while():
    tracker = TargetTracker(switch_after=0.5)
    left, right = (160, 240), (480, 240)
    frames = [[box(*left, 60)] for _ in range(10)]                               # one person
    frames += [[box(*left, 60 + (i % 3)), box(*right, 62 - (i % 3))] for i in range(60)]   # two equal
    frames += [[box(*left, 60), box(*right, 70)] for _ in range(30)]             # 17 % larger: keep
    frames += [[box(*left, 60), box(*right, 90)] for _ in range(30)]             # 50 % larger
    centres = [f.centre[0] if f else None for f in run(tracker, frames)]
    assert all(c == pytest.approx(left[0], abs=1) for c in centres[3:100])      # no flipping
    switch = next(i for i in range(100, 130) if centres[i] == pytest.approx(right[0], abs=2))
    assert 100 + 0.5 * FPS - 1 <= switch <= 100 + 0.5 * FPS + 2                 # after half a second
    assert all(c == pytest.approx(right[0], abs=2) for c in centres[switch:])


@pytest.mark.parametrize("policy, expected", [("largest", 0), ("nearest", 1), ("central", 2)])
def test_the_policies_pick_the_largest_the_tallest_or_the_most_central_face(policy, expected):
    faces = [Face(40, 60, 140, 100),           # the largest box (wide: a face seen from the front, far)
             Face(500, 40, 90, 130),           # the tallest face: the nearest
             Face(300, 220, 50, 50)]           # the one in the middle of the image
    out = run(TargetTracker(policy), [faces] * 5)
    assert out[-1].centre == pytest.approx(faces[expected].centre, abs=1)


def test_a_lost_target_is_held_alone_and_handed_over_when_someone_else_is_in_view():
    alone = TargetTracker(keep_missing=0.5)
    out = run(alone, [[box(160, 240, 80)]] * 10 + [[]] * 10 + [[box(165, 240, 80)]] * 3)
    assert all(f is None for f in out[10:20])                          # unseen: the eyes hold ...
    assert out[20] is not None and alone.target.ident == 1             # ... and it is the same face
    crowd = TargetTracker(keep_missing=0.5, hand_over=0.1)
    frames = [[box(160, 240, 80), box(480, 240, 50)]] * 10 + [[box(480, 240, 50)]] * 10
    out = run(crowd, frames)
    assert out[9].centre[0] == pytest.approx(160, abs=1)
    assert out[10] is None and out[11] is None                         # a blink of a dropout: held
    assert all(f is not None and f.centre[0] == pytest.approx(480, abs=1) for f in out[13:])


def test_a_fast_face_keeps_its_track():
    # 25 px per frame, faster than the smoothing: matched against where the face is heading
    frames = [[box(60 + 25 * i, 240, 50)] for i in range(20)]
    tracker = TargetTracker()
    out = run(tracker, frames)
    assert all(f is not None for f in out[2:]) and len(tracker.tracks) == 1
    assert out[-1].centre[0] == pytest.approx(60 + 25 * 19, abs=25)   # within a frame's motion


def test_the_one_euro_filter_calms_jitter_and_follows_motion():
    rng = np.random.default_rng(0)
    still = OneEuroFilter(min_cutoff=1.0, beta=5.0)
    noisy = 0.5 + rng.normal(0, 0.01, 300)
    smooth = np.array([still(v, i / FPS) for i, v in enumerate(noisy)])
    assert np.std(smooth[30:]) < 0.4 * np.std(noisy[30:])
    moving = OneEuroFilter(min_cutoff=1.0, beta=5.0)
    ramp = np.linspace(0, 1, 31)                   # one frame width per second
    out = [moving(v, i / FPS) for i, v in enumerate(ramp)]
    assert abs(out[-1] - ramp[-1]) < 0.05          # lags by well under two frames of motion
