"""The real test videos with faces (``tests/data/video/``, see SOURCES.md there) and how a detector
is scored on their hand-checked face boxes. Shared by the tests and ``bench/tracker.py``
(import as ``from footage import ...``).
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

VIDEO_DIR = Path(__file__).resolve().parent / "data" / "video"
VIDEOS = ("video_01.mp4", "video_02.mp4")

#: "Small faces": the issue's bar is a face of 4 % of the frame width.
SMALL_SHARE = 0.04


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
