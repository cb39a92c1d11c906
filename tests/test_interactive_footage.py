""""Following Faces" on real footage (``tests/data/video/``, CC BY 2.0, see SOURCES.md there):
detection against hand-checked faces, the eyes following whoever is clearly visible, and false
detections that never move the eyes."""

from __future__ import annotations

import time

import cv2
import numpy as np
import pytest
from footage import SMALL_SHARE, covers, labels, read_frames, score_detector

from fdl_addon.engine.faps import AU_RADIANS
from fdl_addon.engine.interactive import synthetic
from fdl_addon.engine.interactive.detectors import HaarDetector, make_detector
from fdl_addon.engine.interactive.gaze import GazePolicy, Observation
from fdl_addon.engine.interactive.session import FollowFaces
from fdl_addon.engine.interactive.targets import TargetTracker

DEG = np.pi / 180.0 / AU_RADIANS


def test_the_default_detector_finds_more_real_faces_than_viola_jones_and_fewer_false_ones():
    yunet, haar = score_detector(make_detector()), score_detector(HaarDetector())
    assert yunet.found > haar.found and yunet.false <= haar.false, f"yunet: {yunet}; haar: {haar}"
    assert yunet.found_clear >= 0.95 * yunet.clear             # faces of 4 % of the width and more
    assert yunet.found >= 0.8 * yunet.faces and yunet.false <= 1


class RecordingPolicy(GazePolicy):
    """The session's gaze policy, keeping every observation it is given."""

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.seen: list[Observation] = []

    def update(self, obs: Observation):
        self.seen.append(obs)
        return super().update(obs)


def follow(video: str, fps: float = 30.0):
    """Run a recorded session over ``video``: (observations, FAP stream)."""
    policy = RecordingPolicy(pursuit_frames=60, hand_back_frames=24)
    session = FollowFaces(video, fps, record=True, policy=policy).start()
    while not session.finished:
        session.tick()
        time.sleep(0.005)                 # as pursuit_video does: leave the tracker threads the GIL
    return policy.seen, session.stop()


@pytest.fixture(scope="module")
def hikers():
    from footage import VIDEO_DIR

    return follow(str(VIDEO_DIR / "video_02.mp4"))


def test_a_clearly_visible_face_is_followed_within_a_fifth_of_a_second(hikers):
    seen, _ = hikers
    marked = labels()["video_02.mp4"]["frames"]
    checks = followed = 0
    for index, entry in marked.items():
        clear = [f for f in entry["faces"] if f[2] >= SMALL_SHARE * 640]
        if not clear or int(index) + 6 >= len(seen):
            continue
        checks += 1
        # 0.2 s later (6 frames at 29.97 fps) the eyes follow a face: it was seen in the last
        # 0.1 s (a one-frame dropout in between holds the gaze, as the policy does)
        followed += any(o.face is not None for o in seen[int(index) + 3:int(index) + 7])
    assert checks >= 5 and followed >= 0.95 * checks


def test_the_eyes_turn_toward_the_target_once_they_had_a_fifth_of_a_second(hikers):
    seen, stream = hikers
    yaw, pitch = stream.column(23) / DEG, stream.column(25) / DEG
    agree = total = 0
    for obs in seen:
        frame = round(obs.time * stream.fps) + round(0.2 * stream.fps)
        if obs.gaze is None or frame >= stream.n_frames or abs(obs.gaze.x) < 0.2:
            continue
        total += 1
        agree += np.sign(yaw[frame]) == -np.sign(obs.gaze.x)         # raw image: left -> own left
    assert total > 100 and agree >= 0.95 * total
    assert np.abs(pitch).max() < 25 and np.abs(yaw).max() < 25        # the paper's ×20°, no wild turns


def test_one_target_at_a_time_among_several_people():
    frames = read_frames("video_01.mp4")
    detector, tracker = make_detector(), TargetTracker()
    targets, boxes = [], {}
    for i, frame in enumerate(frames):
        face = tracker.update(i / 29.97, detector.faces(frame), 640, 480)
        targets.append(tracker.target.ident if tracker.target else None)
        boxes[i] = face
    assert None not in targets[2:]
    switches = sum(a != b for a, b in zip(targets[2:], targets[3:], strict=False))
    assert switches == 0                                 # five people in view, one steady target
    for index, entry in labels()["video_01.mp4"]["frames"].items():
        if int(index) >= 2:                              # the largest face: the woman on the left
            largest = max(entry["faces"], key=lambda f: f[2] * f[3])
            found = boxes[int(index)]
            assert found is not None and covers((found.x, found.y, found.w, found.h), largest)


def _write(path, frames, fps=29.97) -> str:
    writer = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*"MJPG"), fps, (640, 480))
    for frame in frames:
        writer.write(frame)
    writer.release()
    return str(path)


def test_single_frame_false_faces_never_move_the_eyes(tmp_path):
    # A real face photograph, larger than anyone in the room, flashes up for one or two frames
    # (a poster caught by a moving camera); with the "largest" policy it would win at once.
    frames = read_frames("video_01.mp4")
    poster = synthetic.face_photo(150)
    flashed = [f.copy() for f in frames]
    for start, length in ((20, 1), (45, 2), (70, 1)):
        for i in range(start, start + length):
            flashed[i][300:300 + poster.shape[0], 470:620] = poster
    assert make_detector().faces(flashed[45])                       # the detector does see it
    plain_seen, plain = follow(_write(tmp_path / "plain.avi", frames))
    flash_seen, flash = follow(_write(tmp_path / "flash.avi", flashed))
    assert [o.face for o in flash_seen] == [o.face for o in plain_seen]
    np.testing.assert_array_equal(flash.values, plain.values)
