"""The real test videos with faces (``tests/data/video/``, see SOURCES.md there) and how a detector
is scored on their hand-checked face boxes. Shared by the tests and ``bench/tracker.py``
(import as ``from footage import ...``).
"""

from __future__ import annotations

import json
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from fdl_addon.engine.faps import AU_RADIANS
from fdl_addon.engine.interactive.gaze import GazePolicy, Observation
from fdl_addon.engine.interactive.session import FollowFaces

VIDEO_DIR = Path(__file__).resolve().parent / "data" / "video"
VIDEOS = ("video_01.mp4", "video_02.mp4")

#: "Small faces": the issue's bar is a face of 4 % of the frame width.
SMALL_SHARE = 0.04

#: FAP units per degree of eye rotation.
DEG = np.pi / 180.0 / AU_RADIANS


def labels() -> dict:
    """``faces.json``: video name -> {"every": N, "frames": {index: {"faces", "ignore"}}}."""
    return json.loads((VIDEO_DIR / "faces.json").read_text())


def read_frames(name: str, limit: int | None = None) -> list:
    """The frames of one test video, in order (BGR arrays)."""
    import cv2

    capture = cv2.VideoCapture(str(VIDEO_DIR / name))
    frames = []
    while limit is None or len(frames) < limit:
        ok, frame = capture.read()
        if not ok:
            break
        frames.append(frame)
    capture.release()
    return frames


def _overlap(a, b) -> float:
    """Intersection over union of two (x, y, w, h) boxes."""
    ix = max(0.0, min(a[0] + a[2], b[0] + b[2]) - max(a[0], b[0]))
    iy = max(0.0, min(a[1] + a[3], b[1] + b[3]) - max(a[1], b[1]))
    inter = ix * iy
    return inter / (a[2] * a[3] + b[2] * b[3] - inter)


def covers(box, truth) -> bool:
    """A found box is on a labelled face: they overlap by a third (boxes of detectors differ in
    how much forehead and chin they take) or the box's centre lies inside the face."""
    cx, cy = box[0] + box[2] / 2, box[1] + box[3] / 2
    inside = truth[0] <= cx <= truth[0] + truth[2] and truth[1] <= cy <= truth[1] + truth[3]
    return inside or _overlap(box, truth) >= 1 / 3


@dataclass
class Score:
    """Faces found / labelled (all, and those of at least ``SMALL_SHARE`` of the width), false boxes."""

    found: int = 0
    faces: int = 0
    found_clear: int = 0
    clear: int = 0
    false: int = 0

    def __str__(self) -> str:
        return (f"{self.found}/{self.faces} faces found ({self.found_clear}/{self.clear} of those at least "
                f"{SMALL_SHARE:.0%} of the width), {self.false} false")


def score_frame(found, entry: dict, width: int, score: Score) -> None:
    """Add one frame's detections (``Face`` objects) against its labels to ``score``."""
    boxes = [(f.x, f.y, f.w, f.h) for f in found]
    for truth in entry["faces"]:
        hit = any(covers(b, truth) for b in boxes)
        clear = truth[2] >= SMALL_SHARE * width
        score.faces += 1
        score.found += hit
        score.clear += clear
        score.found_clear += hit and clear
    for box in boxes:
        if not any(covers(box, t) for t in entry["faces"] + entry["ignore"]):
            score.false += 1


def score_detector(detector, videos=VIDEOS) -> Score:
    """How ``detector`` does on every labelled frame of ``videos``."""
    score, all_labels = Score(), labels()
    for name in videos:
        marked = all_labels[name]["frames"]
        for index, frame in enumerate(read_frames(name)):
            if str(index) in marked:
                score_frame(detector.faces(frame), marked[str(index)], frame.shape[1], score)
    return score


# -- following, measured ---------------------------------------------------------------------------
class RecordingPolicy(GazePolicy):
    """The session's gaze policy, keeping every observation it is given."""

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.seen: list[Observation] = []

    def update(self, obs: Observation):
        self.seen.append(obs)
        return super().update(obs)


def follow(video: str, fps: float = 30.0, **options):
    """Run a recorded session over ``video``: (observations, FAP stream). ``options`` go to
    :class:`FollowFaces` (detector, target)."""
    policy = RecordingPolicy(pursuit_frames=60)             # as FollowFaces makes it at 30 fps
    session = FollowFaces(video, fps, record=True, policy=policy, **options).start()
    while not session.finished:
        session.tick()
        time.sleep(0.005)                 # as pursuit_video does: leave the tracker threads the GIL
    return policy.seen, session.stop()


def followed(seen: list[Observation], name: str, width: int = 640) -> tuple[int, int]:
    """(checks followed, checks): for every labelled frame of ``name`` showing a face of at least
    ``SMALL_SHARE`` of the width, the eyes follow a face 0.2 s later (6 frames at 29.97 fps): one
    was seen in the 0.1 s before (a one-frame dropout in between holds the gaze, as the policy does)."""
    checks = hits = 0
    for index, entry in labels()[name]["frames"].items():
        i = int(index)
        if not any(f[2] >= SMALL_SHARE * width for f in entry["faces"]) or i + 6 >= len(seen):
            continue
        checks += 1
        hits += any(o.face is not None for o in seen[i + 3:i + 7])
    return hits, checks


def sign_agreement(seen: list[Observation], stream) -> tuple[int, int]:
    """(agreeing, checks): for every observation whose target is off centre (|x| ≥ 0.2), the
    eyes' yaw (FAP 23) 0.2 s later points to the same side (raw image: left -> own left)."""
    yaw = stream.column(23)
    agree = total = 0
    for obs in seen:
        frame = round(obs.time * stream.fps) + round(0.2 * stream.fps)
        if obs.gaze is None or frame >= stream.n_frames or abs(obs.gaze.x) < 0.2:
            continue
        total += 1
        agree += np.sign(yaw[frame]) == -np.sign(obs.gaze.x)
    return agree, total
