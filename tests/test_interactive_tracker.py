"""The "Following Faces" tracker: gaze rules, the one-slot frame queue, and OpenCV detection on a
video of a real face photograph moving along a known path."""

from __future__ import annotations

import threading

import pytest

from fdl_addon.engine.errors import FDLInputError
from fdl_addon.engine.interactive import synthetic
from fdl_addon.engine.interactive.detectors import HaarDetector, YunetDetector
from fdl_addon.engine.interactive.gaze import Face, GazePolicy, Observation, gaze_for, gaze_for_face
from fdl_addon.engine.interactive.tracker import FaceTracker, FrameSlot, Source, open_source


# -- gaze rules (§4 steps 1-4) -------------------------------------------------------------------
@pytest.mark.parametrize("x, y, direction", [
    (-0.5, 0.0, "left"),        # left half of a raw image: the character's own left
    (0.5, 0.0, "right"),
    (0.0, -0.5, "up"),          # upper half (image y grows downward)
    (0.0, 0.5, "down"),
    (-0.5, -0.5, "upleft"),
    (0.5, -0.5, "upright"),
    (-0.5, 0.5, "downleft"),
    (0.5, 0.5, "downright"),
    (0.09, -0.1, None),         # dead zone on both axes
    (0.3, 0.1, "right"),        # dead zone on one axis only
])
def test_direction_of_raw_image_positions(x, y, direction):
    assert gaze_for(x, y).direction == direction


def test_mirrored_sources_flip_only_the_horizontal_side():
    assert gaze_for(-0.5, -0.5, mirrored=True).direction == "upright"
    assert gaze_for(0.5, 0.5, mirrored=True).direction == "downleft"


def test_magnitude_is_distance_times_twenty_degrees():
    assert gaze_for(0.3, -0.4).magnitude == pytest.approx(10.0)
    assert gaze_for(-1.0, 1.0).magnitude == pytest.approx(20.0 * 2 ** 0.5)


def test_face_box_is_normalised_around_the_image_centre():
    gaze = gaze_for_face(Face(0, 0, 80, 60), 320, 240)     # centre (40, 30)
    assert (gaze.x, gaze.y) == pytest.approx((-0.75, -0.75))
    assert gaze.direction == "upleft"


def _obs(t, x=None, y=None):
    gaze = None if x is None else gaze_for(x, y)
    return Observation(t, int(t * 25), None if x is None else Face(0, 0, 1, 1), gaze)


def test_policy_emits_pursuits_holds_in_the_dead_zone_and_returns_to_default():
    policy = GazePolicy(head=True, lost_after=1.0)
    first = policy.update(_obs(0.0, -0.5, 0.0))
    assert [(e.behaviour, e.direction, e.head) for e in first] == [("pursuit", "left", True)]
    assert first[0].magnitude == pytest.approx(10.0)
    assert policy.update(_obs(0.04, -0.52, 0.0)) == []           # under min_change
    assert policy.update(_obs(0.08, 0.02, 0.05)) == []           # dead zone: hold
    assert policy.update(_obs(0.5)) == []                        # lost briefly: hold
    assert policy.update(_obs(1.0)) == []
    back = policy.update(_obs(1.08))                             # 1 s after the last face
    # the hand-back: a glide to the centre (with the head), then the default model
    assert [(e.behaviour, e.direction, e.magnitude, e.head) for e in back] == [
        ("pursuit", "center", 0.0, True), ("default", None, None, False)]
    assert not policy.following
    assert policy.update(_obs(2.0)) == []
    again = policy.update(_obs(2.04, 0.0, 0.6))
    assert [(e.behaviour, e.direction) for e in again] == [("pursuit", "down")]


# -- the one-slot queue --------------------------------------------------------------------------
def test_frame_slot_drops_stale_frames_and_closes():
    slot = FrameSlot()
    for i in range(5):
        assert slot.put(i)
    assert slot.dropped == 4
    assert slot.get(0) == 4
    assert slot.get(0.01) is None
    slot.put(7)
    slot.close()
    assert not slot.put(8)
    assert slot.get(0) == 7 and slot.get(0) is FrameSlot.CLOSED


def test_frame_slot_waits_when_asked_not_to_drop():
    slot = FrameSlot()
    slot.put(1)
    done = threading.Event()

    def producer():
        slot.put(2, replace=False)
        done.set()

    thread = threading.Thread(target=producer)
    thread.start()
    assert not done.wait(0.05)
    assert slot.get(1) == 1
    thread.join(1)
    assert done.is_set() and slot.get(0) == 2 and slot.dropped == 0


# -- detection on video --------------------------------------------------------------------------
@pytest.fixture(scope="module")
def path_video(tmp_path_factory):
    return synthetic.write_video(tmp_path_factory.mktemp("video") / "follow.avi")


def test_tracker_follows_the_known_path(path_video):
    seen: list[Observation] = []
    tracker = FaceTracker(path_video, seen.append).start()
    tracker.join(30)
    spans = synthetic.stage_spans()
    assert len(seen) == spans["gone"][1] and tracker.dropped == 0        # a file: every frame
    assert [o.index for o in seen] == list(range(len(seen)))
    assert seen[1].time == pytest.approx(1 / 25)
    expected = {"left": "left", "up": "up", "downright": "downright", "right": "right"}
    for stage, direction in expected.items():
        start, end = spans[stage]
        found = [o.gaze.direction for o in seen[start:end] if o.gaze]
        assert len(found) >= (end - start) * 0.8, stage
        assert set(found) == {direction}, stage
    start, end = spans["dead_zone"]
    assert all(o.gaze is None or o.gaze.direction is None for o in seen[start:end])
    for stage in ("hidden", "gone"):
        start, end = spans[stage]
        assert all(o.face is None for o in seen[start:end]), stage


@pytest.mark.parametrize("detector", [YunetDetector(detect_width=320), HaarDetector(detect_width=320)],
                         ids=["yunet", "haar"])
def test_detectors_report_full_frame_pixels_after_downscaling(detector):
    photo = synthetic.face_photo(160)
    frame = synthetic.compose((-0.5, 0.4), (640, 480), photo)
    faces = detector.faces(frame)
    assert len(faces) == 1
    cx, cy = faces[0].centre
    assert abs(cx - 160) < 16 and abs(cy - 336) < 16          # (-0.5, 0.4) in a 640×480 frame
    assert 70 < faces[0].w < 220               # the photo is 160 px wide, its face ~60 % of it


def test_unopenable_sources_are_reported(tmp_path):
    with pytest.raises(FDLInputError, match="no such video file") as missing:
        open_source(tmp_path / "nothing.avi")
    assert "nothing.avi" in str(missing.value)
    junk = tmp_path / "junk.avi"
    junk.write_text("this is not a video\n")
    with pytest.raises(FDLInputError, match="junk.avi"):
        open_source(junk)


def test_a_live_source_drops_stale_frames(path_video):
    import cv2

    seen: list[Observation] = []
    source = Source(cv2.VideoCapture(path_video), live=True, fps=25.0, name="fast camera")
    tracker = FaceTracker(source, seen.append).start()       # frames come faster than detection
    tracker.join(30)
    assert tracker.frames_read == synthetic.stage_spans()["gone"][1]
    assert tracker.dropped > 0 and len(seen) + tracker.dropped == tracker.frames_read
    indices = [o.index for o in seen]
    assert indices == sorted(set(indices))                   # the newest frame each time, in order
