"""The face tracker: a face detector and the target tracker on their own threads, over a camera or
a video file.

A :class:`FaceTracker` runs two worker threads. The reader pulls frames from the source (a camera
index or a video file, opened by :func:`open_source` through the same ``cv2.VideoCapture`` path),
decodes them and scales them down for the detector (:meth:`prepare` of a detector from
:mod:`.detectors`), into a one-slot :class:`FrameSlot`; for a live camera a new frame replaces one
the detector has not taken yet, so stale frames are dropped instead of queued. The detector thread
takes the newest frame, finds its faces (a part of a full scan, :meth:`~.detectors.scan_part`,
for new faces, and small patches around the tracked ones, so that no frame costs a whole scan and
a camera can run at 60 frames/s), lets the :class:`~.targets.TargetTracker` pick the target
(confirmed over a few frames, smoothed, kept among several people) and hands an
:class:`~.gaze.Observation` to a callback. Decoding and detection thus run side by side on two
cores. For a video file the reader waits for the detector instead, so every frame is seen and the
result is deterministic.

OpenCV is imported inside functions only: ``import fdl_addon.engine`` never needs ``cv2``.
"""

from __future__ import annotations

import os
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

from ..errors import FDLInputError
from .detectors import HaarDetector, YunetDetector, cv2_module, make_detector, opencv_quiet
from .gaze import Observation, gaze_for_face
from .targets import TargetTracker


@dataclass
class Source:
    """An opened frame source."""

    capture: object            # cv2.VideoCapture
    live: bool                 # a camera (drop stale frames) rather than a file
    fps: float                 # the source's frame rate (a guess for cameras)
    name: str


def _quiet_capture(cv2, what):
    """``cv2.VideoCapture(what)`` without OpenCV's own warnings on stderr (we report failures)."""
    with opencv_quiet():
        return cv2.VideoCapture(what)


def open_source(source: int | str | os.PathLike | Source) -> Source:
    """Open a camera (an int or a string of digits) or a video file; FDLInputError if impossible.
    An already opened :class:`Source` is returned as it is."""
    if isinstance(source, Source):
        return source
    cv2 = cv2_module()
    if isinstance(source, int) or (isinstance(source, str) and source.isdigit()):
        index = int(source)
        capture = _quiet_capture(cv2, index)
        if not capture.isOpened():
            raise FDLInputError(f"cannot open camera {index} "
                                "(is one connected, and may this program use it?)")
        fps = capture.get(cv2.CAP_PROP_FPS) or 30.0
        return Source(capture, True, fps if fps > 0 else 30.0, f"camera {index}")
    path = Path(source)
    if not path.is_file():
        raise FDLInputError("no such video file", path)
    capture = _quiet_capture(cv2, str(path))
    if not capture.isOpened():
        raise FDLInputError("cannot open this file as a video", path)
    fps = capture.get(cv2.CAP_PROP_FPS)
    if not fps or fps <= 0 or fps > 1000:
        capture.release()
        raise FDLInputError("the video has no usable frame rate", path)
    return Source(capture, False, float(fps), str(path))


class FrameSlot:
    """A queue of size one. ``put(item)`` overwrites an item nobody has taken yet (counted in
    ``dropped``); ``put(item, replace=False)`` waits until the slot is free instead. After
    :meth:`close`, ``get`` hands out what is left, then :data:`CLOSED`."""

    CLOSED = object()

    def __init__(self):
        self._cond = threading.Condition()
        self._item = None
        self._full = False
        self._closed = False
        self.dropped = 0

    def put(self, item, replace: bool = True) -> bool:
        """Store ``item``; False (and nothing stored) once the slot is closed."""
        with self._cond:
            if not replace:
                self._cond.wait_for(lambda: not self._full or self._closed)
            if self._closed:
                return False
            if self._full:
                self.dropped += 1
            self._item, self._full = item, True
            self._cond.notify_all()
            return True

    def get(self, timeout: float | None = None):
        """The item; None when ``timeout`` passed first; :data:`CLOSED` when closed and empty."""
        with self._cond:
            if not self._cond.wait_for(lambda: self._full or self._closed, timeout):
                return None
            if not self._full:
                return self.CLOSED
            item, self._item, self._full = self._item, None, False
            self._cond.notify_all()
            return item

    def close(self) -> None:
        with self._cond:
            self._closed = True
            self._cond.notify_all()


class FaceTracker:
    """Reads a source on a worker thread, detects faces on another, calls ``on_observation``.

    ``detector`` defaults to :func:`~.detectors.make_detector` (YuNet), ``targets`` to a
    :class:`~.targets.TargetTracker` following the largest face. ``on_observation(obs)`` runs on
    the detector thread; the callback must be thread-safe (the streaming engine's ``submit`` is).
    Errors on either thread are kept and re-raised by :meth:`stop` / :meth:`join`.
    """

    def __init__(self, source: int | str | os.PathLike | Source,
                 on_observation: Callable[[Observation], None], *, mirrored: bool = False,
                 detector: HaarDetector | YunetDetector | None = None, targets: TargetTracker | None = None,
                 drop_stale: bool | None = None):
        self.source = open_source(source)
        self.detector = detector or make_detector()
        self.targets = targets or TargetTracker()
        self.on_observation = on_observation
        self.mirrored = mirrored
        self.drop_stale = self.source.live if drop_stale is None else drop_stale
        self.slot = FrameSlot()
        self.frames_read = 0
        self.frames_detected = 0
        self._stop = threading.Event()
        self._error: BaseException | None = None
        self._threads: list[threading.Thread] = []

    @property
    def dropped(self) -> int:
        """Frames replaced in the slot before the detector took them."""
        return self.slot.dropped

    def start(self) -> FaceTracker:
        self._threads = [threading.Thread(target=self._guard, args=(self._read,), name="fdl-face-reader",
                                          daemon=True),
                         threading.Thread(target=self._guard, args=(self._detect,), name="fdl-face-detector",
                                          daemon=True)]
        for thread in self._threads:
            thread.start()
        return self

    def _guard(self, work):
        try:
            work()
        except BaseException as exc:   # kept for the caller's thread
            self._error = exc
            self._stop.set()
            self.slot.close()

    def _read(self):
        capture, t0 = self.source.capture, time.perf_counter()
        index = 0
        try:
            while not self._stop.is_set():
                ok, frame = capture.read()
                if not ok:
                    break
                arrival = time.perf_counter()
                # A camera is stamped by the wall clock, a file by its own timeline.
                stamp = arrival - t0 if self.source.live else index / self.source.fps
                item = (index, stamp, arrival, frame.shape[:2], self.detector.prepare(frame))
                if not self.slot.put(item, replace=self.drop_stale):
                    break
                self.frames_read = index = index + 1
        finally:
            self.slot.close()

    def _detect(self):
        while not self._stop.is_set():
            item = self.slot.get(timeout=0.5)
            if item is FrameSlot.CLOSED:
                return
            if item is None:
                continue
            index, stamp, arrival, (height, width), prepared = item
            # A part of the full scan on every frame (new faces), and patches around tracked ones.
            scanned = self.detector.scan_part(prepared, self.frames_detected)
            faces = self.detector.faces_around(prepared, self.targets.expected(stamp, width), scanned)
            face = self.targets.update(stamp, faces, width, height)
            gaze = gaze_for_face(face, width, height, self.mirrored) if face else None
            self.frames_detected += 1
            person = self.targets.target.ident if face is not None else None
            self.on_observation(Observation(stamp, index, face, gaze, arrival, person))

    def join(self, timeout: float | None = None) -> None:
        """Wait for the source to run out (a video file), then release it."""
        for thread in self._threads:
            thread.join(timeout)
        self._finish()

    def stop(self) -> None:
        """Stop reading and detecting; release the source."""
        self._stop.set()
        self.slot.close()
        for thread in self._threads:
            thread.join(2.0)
        self._finish()

    @property
    def running(self) -> bool:
        return any(t.is_alive() for t in self._threads)

    def _finish(self):
        if not self.running:
            self.source.capture.release()
        if self._error is not None:
            error, self._error = self._error, None
            raise error
