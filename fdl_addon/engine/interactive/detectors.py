"""Face detectors for "Following Faces": OpenCV's YuNet (the default) and the paper's Viola–Jones.

Both scale a frame down to ``detect_width`` pixels before looking (detection cost grows with the
pixels, and the tracker needs the face's place, not its detail) and report boxes in full-frame
pixels. The width is chosen so that faces down to about 4 % of the frame width stay findable:

- :class:`YunetDetector` — ``cv2.FaceDetectorYN`` with the YuNet model shipped in
  ``engine/data/yunet/`` (MIT licence, see the SOURCES file there). It finds faces from about
  10 px, turned faces and faces in profile, and scores each one. The default: on the real videos of
  ``tests/data/video/`` it finds more of the faces a person sees with fewer false ones
  (``bench/tracker.py`` prints the count).
- :class:`HaarDetector` — the frontal Haar cascade (Viola–Jones, as in the paper's case study).

:func:`make_detector` builds one by name (``DETECTORS``). OpenCV is imported inside functions only.
"""

from __future__ import annotations

import os
from contextlib import contextmanager
from pathlib import Path

from ..errors import FDLInputError
from .gaze import Face

CASCADE_FILE = "haarcascade_frontalface_default.xml"
YUNET_MODEL = Path(__file__).resolve().parents[1] / "data" / "yunet" / "face_detection_yunet_2023mar.onnx"

#: Detector names for options (``pursuit --detector``, the Blender operator); the first is the default.
DETECTORS = ("yunet", "haar")
DEFAULT_DETECTOR = DETECTORS[0]


def cv2_module():
    """``cv2``, or an FDLInputError saying which package provides it."""
    try:
        import cv2
    except ImportError as exc:      # pragma: no cover - the dependency is declared
        raise FDLInputError("face tracking needs OpenCV (opencv-contrib-python-headless)") from exc
    return cv2


@contextmanager
def opencv_quiet():
    """OpenCV's own log messages silenced (we report failures ourselves). OpenCV 4 has
    ``cv2.setLogLevel``, OpenCV 5 ``cv2.utils.logging.setLogLevel``."""
    cv2 = cv2_module()
    api = cv2 if hasattr(cv2, "setLogLevel") else getattr(getattr(cv2, "utils", None), "logging", None)
    if api is None or not hasattr(api, "getLogLevel"):
        yield
        return
    old = api.getLogLevel()
    api.setLogLevel(0)                  # LOG_LEVEL_SILENT
    try:
        yield
    finally:
        api.setLogLevel(old)


def _scaled(frame, detect_width: int):
    """``frame`` at most ``detect_width`` pixels wide, and the factor back to full-frame pixels."""
    cv2 = cv2_module()
    height, width = frame.shape[:2]
    if not detect_width or width <= detect_width:
        return frame, 1.0
    scale = width / detect_width
    size = (detect_width, max(1, int(round(height / scale))))
    # Bilinear, not INTER_AREA: on a 1080p frame it costs a third (the reader thread decodes too),
    # and a face of 4 % of the width still spans about 26 px once scaled.
    return cv2.resize(frame, size, interpolation=cv2.INTER_LINEAR), scale


#: Side of the square patch a face is looked for in around its tracked place (pixels), and that
#: side in face sizes: the face fills about 38 px of it, well inside what both detectors find.
PATCH = 96
PATCH_FACES = 2.5

#: A full scan spread over this many frames (:meth:`_Detector.scan_part`): every other frame the
#: whole frame at half resolution (faces from about 4 % of the width), in between one of its four
#: quarters at full resolution (the smaller faces). The quarters overlap by ``TILE_OVERLAP``
#: pixels, more than any face the half-resolution scan misses.
SCAN_PARTS = 8
TILE_OVERLAP = 64


class _Detector:
    """What both detectors share: scaling down, full scans and patch searches around known faces.

    A subclass gives ``_convert(image)`` (to the colour format it reads) and ``_find(image)``
    (boxes ``(x, y, w, h)`` in that image's pixels)."""

    name = ""
    detect_width = 640

    def prepare(self, frame):
        """The image this detector looks at (at most ``detect_width`` wide) and its scale back to
        the frame: the part of the work a frame reader can do on its own thread."""
        small, scale = _scaled(frame, self.detect_width)
        return self._convert(small), scale

    def faces(self, frame, prepared=None) -> list[Face]:
        """Every face in a frame, in full-frame pixels (``prepared``: the frame's :meth:`prepare`,
        when it is already done; ``frame`` is not needed then)."""
        small, scale = prepared or self.prepare(frame)
        return [Face(x * scale, y * scale, w * scale, h * scale) for x, y, w, h in self._find(small)]

    def scan_part(self, prepared, part: int) -> list[Face]:
        """Part ``part % SCAN_PARTS`` of a full scan (see :data:`SCAN_PARTS`), in full-frame pixels:
        each costs about a quarter of :meth:`faces`, so a camera frame never waits for a whole scan."""
        cv2 = cv2_module()
        small, scale = prepared
        height, width = small.shape[:2]
        part %= SCAN_PARTS
        if part % 2 == 0:
            half = cv2.resize(small, (max(1, width // 2), max(1, height // 2)), interpolation=cv2.INTER_AREA)
            k = width / half.shape[1] * scale
            return [Face(x * k, y * k, w * k, h * k) for x, y, w, h in self._find(half)]
        quarter = part // 2
        rows, cols = min(height, (height + TILE_OVERLAP) // 2), min(width, (width + TILE_OVERLAP) // 2)
        y0 = 0 if quarter < 2 else height - rows
        x0 = 0 if quarter % 2 == 0 else width - cols
        return [Face((x + x0) * scale, (y + y0) * scale, w * scale, h * scale)
                for x, y, w, h in self._find(small[y0:y0 + rows, x0:x0 + cols])]

    def faces_around(self, prepared, places: list[Face], known: list[Face] = ()) -> list[Face]:
        """``known`` faces and those near ``places`` (boxes in full-frame pixels where faces are
        expected), each looked for in a :data:`PATCH`-pixel square of :data:`PATCH_FACES` face
        sizes around it: a fraction of a full scan's cost, and a small face is enlarged for the
        detector. A place a known face already covers is not searched again, and a face found
        twice (neighbouring places) is kept once."""
        cv2 = cv2_module()
        small, scale = prepared
        found = list(known)
        for place in places:
            if any(_same(place, face) for face in known):
                continue
            cx, cy = place.centre
            side = max(8.0, PATCH_FACES * max(place.w, place.h) / scale)
            patch = cv2.getRectSubPix(small, (int(round(side)), int(round(side))), (cx / scale, cy / scale))
            patch = cv2.resize(patch, (PATCH, PATCH), interpolation=cv2.INTER_LINEAR)
            k = side / PATCH * scale                              # patch pixels -> frame pixels
            x0, y0 = cx - side * scale / 2, cy - side * scale / 2
            for x, y, w, h in self._find(patch):
                face = Face(x0 + x * k, y0 + y * k, w * k, h * k)
                if not any(_same(face, other) for other in found):
                    found.append(face)
        return found


def _same(a: Face, b: Face) -> bool:
    """Two boxes of one face: their centres within a third of the larger box."""
    (ax, ay), (bx, by) = a.centre, b.centre
    return abs(ax - bx) + abs(ay - by) < max(a.w, a.h, b.w, b.h) / 3


class HaarDetector(_Detector):
    """The Haar cascade frontal face detector (Viola–Jones). Its window starts at 24 px, so at
    the default detect width of 640 it keeps faces down to 24/640 ≈ 4 % of the frame width. No
    histogram equalisation: on plain backgrounds it costs more false detections than it gains."""

    name = "haar"

    def __init__(self, scale_factor: float = 1.15, min_neighbors: int = 4, min_size: int = 24,
                 detect_width: int = 640):
        cv2 = cv2_module()
        path = os.path.join(cv2.data.haarcascades, CASCADE_FILE)
        self._cascade = cv2.CascadeClassifier(path)
        if self._cascade.empty():
            raise FDLInputError("cannot load the OpenCV face cascade", path)
        self.scale_factor = scale_factor
        self.min_neighbors = min_neighbors
        self.min_size = min_size
        self.detect_width = detect_width

    def _convert(self, image):
        cv2 = cv2_module()
        return image if image.ndim == 2 else cv2.cvtColor(image, cv2.COLOR_BGR2GRAY)

    def _find(self, image):
        boxes = self._cascade.detectMultiScale(image, scaleFactor=self.scale_factor,
                                               minNeighbors=self.min_neighbors,
                                               minSize=(self.min_size, self.min_size))
        return [tuple(float(v) for v in b) for b in boxes]


class YunetDetector(_Detector):
    """OpenCV's YuNet face detector (``cv2.FaceDetectorYN``). YuNet finds faces from about 10 px,
    so the default detect width of 640 keeps faces down to about 2 % of the frame width (keep it a
    multiple of 32: YuNet pads its input to one, and other widths find fewer faces). ``score`` is
    the confidence a box needs (YuNet's own default, 0.9, misses small and turned faces; at 0.7 the
    test videos show no false box)."""

    name = "yunet"

    def __init__(self, score: float = 0.7, nms: float = 0.3, detect_width: int = 640,
                 model: str | os.PathLike = YUNET_MODEL):
        cv2 = cv2_module()
        if not hasattr(cv2, "FaceDetectorYN"):
            raise FDLInputError(f"this OpenCV ({cv2.__version__}) has no FaceDetectorYN: "
                                "use the haar detector or OpenCV 4.8 or newer")
        if not Path(model).is_file():
            raise FDLInputError("the YuNet face model is missing", model)
        self.score = score
        self.nms = nms
        self.detect_width = detect_width
        self._model = os.fspath(model)
        self._nets: dict[tuple[int, int], object] = {}      # one network per input size

    def _convert(self, image):
        cv2 = cv2_module()
        return cv2.cvtColor(image, cv2.COLOR_GRAY2BGR) if image.ndim == 2 else image

    def _find(self, image):
        cv2 = cv2_module()
        size = (image.shape[1], image.shape[0])
        net = self._nets.get(size)
        if net is None:
            if len(self._nets) >= 8:                # a source changed size: start over
                self._nets.clear()
            # Building a network, OpenCV 5 warns on stderr that its new graph engine ignores the
            # (default) target: nothing to act on, so it is silenced.
            with opencv_quiet():
                try:
                    net = cv2.FaceDetectorYN.create(self._model, "", size, self.score, self.nms, 5000)
                    found = net.detect(image)[1]
                except cv2.error as exc:
                    raise FDLInputError(f"OpenCV cannot run the YuNet face model: {exc}", self._model) from exc
            self._nets[size] = net
        else:
            found = net.detect(image)[1]
        return [] if found is None else [tuple(float(v) for v in row[:4]) for row in found]


def make_detector(name: str = DEFAULT_DETECTOR, **options) -> HaarDetector | YunetDetector:
    """The detector called ``name`` (one of :data:`DETECTORS`)."""
    if name == "yunet":
        return YunetDetector(**options)
    if name == "haar":
        return HaarDetector(**options)
    raise FDLInputError(f"unknown face detector {name!r} (known: {', '.join(DETECTORS)})")
