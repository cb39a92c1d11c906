"""Synthetic "Following Faces" videos: a real face photograph moving over a plain background.

Tests and benchmarks of the tracker need footage whose truth is known. This module pastes the
astronaut portrait that scikit-image ships (Eileen Collins, public domain) onto a grey frame and
moves it along a path of :class:`Stage` segments, each from one normalised image position to
another (or hidden: no face at all). :func:`write_video` stores the frames as an MJPG ``.avi``,
which OpenCV writes without any codec beyond its own.

Needs ``cv2`` and ``skimage`` (test/benchmark dependency), both imported lazily.
"""

from __future__ import annotations

import os
from collections.abc import Iterator
from dataclasses import dataclass

import numpy as np

#: Crop of ``skimage.data.astronaut()`` (rows, columns) centred on the face, which fills ~60 %.
_FACE_CROP = (slice(34, 194), slice(150, 300))


@dataclass(frozen=True)
class Stage:
    """``frames`` frames moving linearly from ``start`` to ``end`` (normalised image coordinates,
    x right, y down, each in [-1, 1]); ``start=None`` hides the face for the whole stage."""

    name: str
    frames: int
    start: tuple[float, float] | None
    end: tuple[float, float] | None = None

    def position(self, i: int) -> tuple[float, float] | None:
        if self.start is None:
            return None
        end = self.end or self.start
        t = i / max(1, self.frames - 1)
        return (self.start[0] + (end[0] - self.start[0]) * t, self.start[1] + (end[1] - self.start[1]) * t)


#: A standard path: every stage lasts long enough for a pursuit to settle at 25 fps.
FOLLOW_PATH: tuple[Stage, ...] = (
    Stage("left", 30, (-0.6, 0.0)),
    Stage("to_up", 8, (-0.6, 0.0), (0.0, -0.55)),
    Stage("up", 25, (0.0, -0.55)),
    Stage("to_downright", 8, (0.0, -0.55), (0.6, 0.5)),
    Stage("downright", 25, (0.6, 0.5)),
    Stage("to_centre", 6, (0.6, 0.5), (0.05, 0.05)),
    Stage("dead_zone", 20, (0.05, -0.05), (-0.05, 0.05)),
    Stage("hidden", 12, None),
    Stage("right", 25, (0.6, 0.0)),
    Stage("gone", 50, None),
)


def face_photo(width: int = 80) -> np.ndarray:
    """The face crop as a BGR image ``width`` pixels wide."""
    import cv2
    import skimage.data

    rgb = skimage.data.astronaut()[_FACE_CROP]
    bgr = cv2.cvtColor(rgb, cv2.COLOR_RGB2BGR)
    height = int(round(bgr.shape[0] * width / bgr.shape[1]))
    return cv2.resize(bgr, (width, height), interpolation=cv2.INTER_AREA)


def compose(position: tuple[float, float] | None, size: tuple[int, int], photo: np.ndarray,
            background: int = 128) -> np.ndarray:
    """One BGR frame of ``size`` (width, height) with ``photo`` centred at ``position``."""
    width, height = size
    frame = np.full((height, width, 3), background, np.uint8)
    if position is None:
        return frame
    ph, pw = photo.shape[:2]
    x0 = int(round((position[0] + 1.0) / 2.0 * width - pw / 2.0))
    y0 = int(round((position[1] + 1.0) / 2.0 * height - ph / 2.0))
    fx0, fy0 = max(0, x0), max(0, y0)
    fx1, fy1 = min(width, x0 + pw), min(height, y0 + ph)
    if fx1 > fx0 and fy1 > fy0:
        frame[fy0:fy1, fx0:fx1] = photo[fy0 - y0:fy1 - y0, fx0 - x0:fx1 - x0]
    return frame


def frames(stages=FOLLOW_PATH, size: tuple[int, int] = (320, 240),
           face_width: int | None = None) -> Iterator[tuple[Stage, np.ndarray]]:
    """Every frame of the path with the stage it belongs to. The face is a quarter of the width
    unless ``face_width`` says otherwise."""
    photo = face_photo(face_width or size[0] // 4)
    for stage in stages:
        for i in range(stage.frames):
            yield stage, compose(stage.position(i), size, photo)


def stage_spans(stages=FOLLOW_PATH) -> dict[str, tuple[int, int]]:
    """Stage name -> (first frame, end frame) in video frames."""
    spans, start = {}, 0
    for stage in stages:
        spans[stage.name] = (start, start + stage.frames)
        start += stage.frames
    return spans


def write_video(path: str | os.PathLike, stages=FOLLOW_PATH, fps: float = 25.0,
                size: tuple[int, int] = (320, 240)) -> str:
    """Write the path as an MJPG ``.avi``; returns the path as a string."""
    import cv2

    path = os.fspath(path)
    writer = cv2.VideoWriter(path, cv2.VideoWriter_fourcc(*"MJPG"), fps, size)
    if not writer.isOpened():
        raise OSError(f"OpenCV cannot write an MJPG video to {path}")
    try:
        for _, frame in frames(stages, size):
            writer.write(frame)
    finally:
        writer.release()
    return path
